"""The interpreter's motion helpers: non-modal codes with axis words (G92, G52, G28/G30, G10),
canned cycles, and arcs (G2/G3 with IJK or R), as a mixin of
:class:`~nurbspost.gcode.interpreter._Interpreter` (moved here unchanged to keep one idea per
file)."""

from __future__ import annotations

import math
import struct

from ..core.path import PLANE_AXES
from .elements import _arc
from .model import _frombuffer
from .modal import _ARC_LETTERS, _NAN, _WCS

_pack3 = struct.Struct("3d").pack


class MotionMixin:
    """``_nonmodal``, ``_cycle`` and ``_arc`` of the interpreter (they read and set its
    G92/G52 offsets and cycle state)."""

    # -- non-modal -----------------------------------------------------------------------------
    def _nonmodal(self, code, line_no, ns, new, axes, params, scv):
        cur = new
        if code == "G92":
            for i, v in axes.items():
                val = v * scv[i]
                self.g92[i] += cur[i] - val
                new[i] = val
        elif code in ("G92.1", "G92.2"):
            for i in range(6):
                new[i] = cur[i] + self.g92[i]
            self.g92_saved = self.g92[:] if code == "G92.2" else [0.0] * 6
            self.g92 = [0.0] * 6
        elif code == "G92.3":
            for i in range(6):
                new[i] = cur[i] + self.g92[i] - self.g92_saved[i]
            self.g92 = self.g92_saved[:]
        elif code == "G52":
            for i, v in axes.items():
                val = v * scv[i]
                new[i] = cur[i] + self.local[i] - val
                self.local[i] = val
        elif code in ("G28", "G30"):
            for i in (axes or range(6)):
                new[i] = _NAN
        elif code == "G10":
            lv = params.get("L")
            pv = params.get("P")
            if lv in (2.0, 20.0):
                active = (pv is None or pv == 0
                          or (pv == int(pv) and 1 <= pv <= 9
                              and _WCS[int(pv) - 1] == ns.coord_system))
                if active:
                    for i, v in axes.items():
                        new[i] = v * scv[i] if lv == 20.0 else _NAN
            elif lv in (1.0, 10.0, 11.0) and ns.tool_length != "G49":
                new[2] = _NAN
        # G28.1 / G30.1 store positions: nothing moves

    def _cycle(self, code, line_no, ns, cur, new, axes, params, scv):
        a, b, k = PLANE_AXES[ns.plane]
        if self.cycle_initial is None:
            self.cycle_initial = cur[k]
        r = params.get("R")
        if r is not None:
            self.cycle_r = r * scv[k]
        reps = params.get("L", 1.0)
        if code == "G76" or ns.distance == "G91" or reps != 1.0:
            for i in axes:
                new[i] = _NAN
            new[k] = _NAN
            return
        for i, v in axes.items():
            if i == a or i == b:
                new[i] = v * scv[i]
            elif i != k:
                new[i] = _NAN
        rr = self.cycle_r
        if rr is None:
            new[k] = _NAN
        elif self.retract == "G99":
            new[k] = rr
        else:
            ini = self.cycle_initial
            new[k] = max(ini, rr) if ini == ini else _NAN

    # -- arcs ----------------------------------------------------------------------------------
    def _arc(self, motion, line_no, ns, cur, new, params, scv, geometric, start3, end3):
        """Check an arc block and return its Arc (None if not ``geometric``: an end unknown).

        ``start3``/``end3`` are read-only XYZ views of the start and end positions."""
        a, b, k = PLANE_AXES[ns.plane]
        err = self.error
        la, lb = _ARC_LETTERS[a], _ARC_LETTERS[b]
        r_word = params.get("R")
        has_ijk = la in params or lb in params
        if r_word is None and not has_ijk:
            raise err(line_no, f"{motion} arc without {la}{lb} or R")
        if r_word is not None and has_ijk:
            raise err(line_no, f"{motion} arc with both R and {la}/{lb}")
        turns = 0
        if "P" in params:
            p = params["P"]
            if p != int(p) or p < 1:
                raise err(line_no, f"arc P (turns) must be a positive integer, got {p:g}")
            turns = int(p) - 1
        if not geometric:
            return None
        sa, sb = cur[a], cur[b]
        ea, eb = new[a], new[b]
        cw = motion == "G2"
        if r_word is not None:
            r = r_word * scv[0]
            dx, dy = ea - sa, eb - sb
            d2 = dx * dx + dy * dy
            if d2 == 0.0:
                raise err(line_no, "R arc with end point equal to start point (use I J K for "
                                   "a full circle)")
            if r == 0.0:
                raise err(line_no, "R arc with zero radius")
            h2 = 4.0 * r * r - d2
            if h2 < 0.0:
                half = 0.5 * math.sqrt(d2)
                if half - abs(r) > 0.002 + 1e-4 * abs(r):      # rounding slack
                    raise err(line_no, f"arc radius R{r_word:g} too small for the end point "
                                       f"(chord {2 * half:.4f} mm)")
                h2 = 0.0
            h = -math.sqrt(h2) / math.sqrt(d2)
            if not cw:
                h = -h
            if r < 0:
                h = -h
            ca = sa + 0.5 * (dx - dy * h)
            cb = sb + 0.5 * (dy + dx * h)
        else:
            oa = params.get(la, 0.0) * scv[0]
            ob = params.get(lb, 0.0) * scv[0]
            if ns.arc_distance == "G90.1":
                ca, cb = oa, ob
            else:
                ca, cb = sa + oa, sb + ob
            r0 = math.hypot(sa - ca, sb - cb)
            r1 = math.hypot(ea - ca, eb - cb)
            if r0 == 0.0:
                raise err(line_no, "arc with zero radius (centre at the start point)")
            if abs(r1 - r0) > 0.01 + 1e-3 * r0:
                raise err(line_no, f"arc end radius {r1:.4f} mm differs from start radius "
                                   f"{r0:.4f} mm")
        center = [cur[0], cur[1], cur[2]]
        center[a] = ca
        center[b] = cb
        return _arc(start3, end3, _frombuffer(_pack3(*center)), ns.plane, cw, turns)
