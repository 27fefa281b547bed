"""Reading LinuxCNC ``G5``/``G5.2``/``G5.3`` and Sinumerik ``BSPLINE`` blocks back.

The interpreter (:mod:`nurbspost.gcode.reader`) resolves a block's axis words to positions
(mm, G90/G91, G20/G21) as for any move and hands the dialect blocks to :class:`DialectReader`,
which keeps the multi-block state and returns the path elements:

``G5 X Y [I J] P Q`` (LinuxCNC cubic Bezier)
    element: :class:`nurbspost.core.lcnc.ExecutedPath`, the biarcs LinuxCNC 2.9 plans for the
    Bezier (its ``curve`` is the Bezier itself). As LinuxCNC: ``P Q`` required, ``I J`` both or
    neither (neither: minus the previous ``G5``'s ``P Q``; an error here when there was none),
    XY plane only, no Z/A/B/C word, G5 is modal.
``G5.2 X Y P<w> [L<order>]`` ... ``G5.3`` (LinuxCNC NURBS)
    the current point is the first control point; each block ``X Y P`` adds one (``P > 0``
    required; LinuxCNC's own knots; ``L`` honoured only above 3, default 3); the position does
    not move while the points are collected (LinuxCNC reads incremental points relative to the
    curve's start); ``G5.3`` carries the element (ExecutedPath) and ends at the last point,
    with no motion mode active afterwards.
``BSPLINE [SD=d] [PL=dt] X Y Z [A B C] [PW=w]`` ... (Sinumerik B spline)
    modal; every block with axis words is a control point (omitted axes repeat the previous
    one, G91 relative to it), the current point is the first; rotary axes written in the
    spline (degrees) are carried on the same knots (the element is then a
    :class:`~nurbspost.core.rotary.ToolPathCurve`); ``PL`` on the first ``n - SD``
    control-point blocks gives the knot intervals (the reading of
    :mod:`nurbspost.gcode.siemens`), ``PW`` the weight (default 1). The next block with a G
    motion code (``G1`` alone: it may not move in the same block) ends the spline and carries
    the :class:`~nurbspost.core.curve.NurbsCurve` as element, from the spline's start to its
    last control point (blocks are never changed after they are read, so streamed reading
    works); its motion is ``"BSPLINE"``, the modal motion after it that G code.
    The block that ends the spline may move on in a line itself (``G1 X.. Y..`` as in the
    Sinumerik manual's examples; ``G0`` too): its element is then the spline and that line as
    one NURBS (:func:`spline_and_line`). Without any ``PL`` the manual says the control
    computes the knot distances itself; the reader takes uniform ones (PL = 1: the 5-axis
    manual calls PL the knot vector's "non-uniformity"), an assumption for analysis and
    verification only (such a spline is never refitted: its lines pass through as written).
    ``PL`` beyond the first ``n - SD`` blocks is ignored (CAM systems that write it on every
    block).
"""

from __future__ import annotations

import re

import numpy as np

from ..core.curve import NurbsCurve
from ..core.errors import InputError
from ..core.lcnc import ExecutedPath, executed_path

__all__ = ["DialectReader", "siemens_words", "SIEMENS_HINT", "read_g5", "G52Curve",
           "read_siemens_line", "register"]

_NUM = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)"
_SIEMENS_TOKEN = re.compile(
    r"(BSPLINE)\b|(SD|PL|PW|XH|YH|ZH)\s*=\s*(" + _NUM + r")|([A-Z])\s*=?\s*(" + _NUM + r")"
    r"|\(([^)]*)\)|;(.*)|(\S)", re.IGNORECASE)
SIEMENS_HINT = re.compile(r"BSPLINE|\b(?:SD|PL|PW)\s*=", re.IGNORECASE)
"""A line the Siemens reading applies to (outside a spline)."""


def siemens_words(raw: str):
    """``(keyword, params, letters, comments)`` of a Sinumerik spline line, or None when it has
    anything else (then the ordinary tokenizer reports it). ``params``: SD/PL/PW values,
    ``letters``: list of ``(letter, value)`` of ordinary address words."""
    keyword = False
    params = {}
    letters = []
    comments = []
    for m in _SIEMENS_TOKEN.finditer(raw):
        if m.group(1):
            keyword = True
        elif m.group(2):
            key = m.group(2).upper()
            if key in params:
                return None
            params[key] = float(m.group(3))
        elif m.group(4):
            letters.append((m.group(4).upper(), float(m.group(5))))
        elif m.group(6) is not None:
            comments.append(m.group(6).strip())
        elif m.group(7) is not None:
            if m.group(7).strip():
                comments.append(m.group(7).strip())
        else:
            return None
    return keyword, params, letters, comments


class DialectReader:
    """The dialect state of one program being read (see the module documentation)."""

    def __init__(self, filename: str):
        self.filename = filename
        self.g5_ij = None          # LinuxCNC cycle_i/j after a G5 (program units)
        self.nurbs = None          # G5.2 being collected
        self.bspline = None        # BSPLINE being collected

    def error(self, line_no, msg):
        return InputError(self.filename, line_no, msg)

    # -- LinuxCNC G5 --------------------------------------------------------------------------
    def g5(self, line_no: int, plane: str, start, end, params: dict, axes: set,
           unit_mm: float) -> ExecutedPath:
        """The element of a ``G5`` block from ``start`` to ``end`` (mm, XYZ...)."""
        if plane != "G17":
            raise self.error(line_no, "G5 spline outside the XY plane (LinuxCNC: splines must "
                                      "be in the XY plane)")
        if axes & {2, 3, 4, 5}:
            raise self.error(line_no, "G5 spline with Z, A, B or C (LinuxCNC: splines may not "
                                      "have motion in Z, A, B, or C)")
        if "P" not in params or "Q" not in params:
            raise self.error(line_no, "G5 needs both P and Q")
        if ("I" in params) != ("J" in params):
            raise self.error(line_no, "G5 needs both I and J, or neither")
        if "I" in params:
            ij = (params["I"], params["J"])
        elif self.g5_ij is None:
            raise self.error(line_no, "G5 without I J and no previous G5 to continue")
        else:
            ij = self.g5_ij
        s = np.asarray(start, dtype=float)[:3]
        e = np.asarray(end, dtype=float)[:3]
        cp = np.array([s[:2], s[:2] + np.multiply(ij, unit_mm),
                       e[:2] + np.multiply((params["P"], params["Q"]), unit_mm), e[:2]])
        self.g5_ij = (-params["P"], -params["Q"])
        return executed_path(cp, np.ones(4), 4, float(s[2]), unit_mm)

    # -- LinuxCNC G5.2 / G5.3 -----------------------------------------------------------------
    def g5_2(self, line_no: int, plane: str, start, point, params: dict, has_xy: bool,
             first: bool):
        """One ``G5.2`` block: ``first`` when it opens the curve (a G5.2 word after another
        motion); ``point`` the control point (mm) when X and Y are given."""
        if plane != "G17":
            raise self.error(line_no, "G5.2 NURBS outside the XY plane")
        w = params.get("P")
        if first or self.nurbs is None:
            z = float(np.asarray(start)[2])
            w0 = 1.0
            if not has_xy and w is not None and w > 0:
                w0 = w
            self.nurbs = {"points": [np.asarray(start, dtype=float)[:2]], "weights": [w0],
                          "order": 3, "line": line_no, "z": z}
        c = self.nurbs
        if not has_xy and w is not None and len(c["points"]) > 1:
            raise self.error(line_no, "G5.2: P without X and Y only for the first control point")
        lv = params.get("L")
        if lv is not None and lv > 3:
            if lv != int(lv):
                raise self.error(line_no, f"G5.2 order L must be an integer, got {lv:g}")
            c["order"] = int(lv)
        if has_xy:
            if w is None or not w > 0:
                raise self.error(line_no, "G5.2: every control point needs a positive weight P")
            c["points"].append(np.asarray(point, dtype=float)[:2])
            c["weights"].append(w)

    def g5_3(self, line_no: int, unit_mm: float) -> ExecutedPath:
        """``G5.3``: the curve's element."""
        c = self.nurbs
        if c is None:
            raise self.error(line_no, "G5.3 without G5.2 first")
        self.nurbs = None
        if len(c["points"]) < c["order"]:
            raise self.error(line_no, f"G5.2 curve of order {c['order']} needs at least "
                                      f"{c['order']} control points, got {len(c['points'])}")
        return executed_path(np.array(c["points"]), np.array(c["weights"]), c["order"],
                             c["z"], unit_mm)

    # -- Sinumerik BSPLINE --------------------------------------------------------------------
    def bspline_start(self, line_no: int, start, sd: float | None, start_position=None):
        """Open a spline at ``start`` (mm); ``start_position`` is handed back by
        :meth:`bspline_finish` (the interpreter's position array there)."""
        degree = 3 if sd is None else sd
        if degree not in (1.0, 2.0, 3.0):
            raise self.error(line_no, f"BSPLINE SD must be 1, 2 or 3, got {degree:g}")
        self.bspline = {"points": [np.asarray(start, dtype=float)[:6]], "weights": [1.0],
                        "rotary": set(),
                        "pl": [], "pl_closed": False, "degree": int(degree), "line": line_no,
                        "last_block": None, "start": start_position}

    def bspline_point(self, line_no: int, point, params: dict, block_index: int,
                      second=None):
        c = self.bspline
        if second is not None:          # XH YH ZH: ORICURVE's second curve (mm, absolute)
            c["second"] = c.get("second") or {}
            c["second"][len(c["points"])] = second
        if "SD" in params and len(c["points"]) > 1:
            raise self.error(line_no, "BSPLINE SD inside a spline")
        pw = params.get("PW", 1.0)
        if not 0 < pw <= 3:
            raise self.error(line_no, f"BSPLINE PW must be in (0, 3], got {pw:g}")
        if "PL" in params:
            if c["pl_closed"]:
                raise self.error(line_no, "BSPLINE PL after a control point without PL (PL "
                                          "is read on the first n - SD points)")
            if not params["PL"] > 0:
                raise self.error(line_no, f"BSPLINE PL must be > 0, got {params['PL']:g}")
            c["pl"].append(params["PL"])
        else:
            c["pl_closed"] = True
        c["points"].append(np.asarray(point, dtype=float)[:6])
        c["weights"].append(pw)
        c["last_block"] = block_index

    def _dual(self, c, p, knots, pts):
        """The :class:`~nurbspost.core.orient.DualCurve` of an ORICURVE spline: the second
        curve's first control point is the current tip plus
        :data:`~nurbspost.core.orient.AXIS_DISTANCE_MM` along the orientation in force (the
        writer's convention); an omitted XH/YH/ZH repeats the previous control point's."""
        from ..core.orient import AXIS_DISTANCE_MM, DualCurve

        if c["rotary"]:
            raise self.error(c["line"], "BSPLINE with both XH/YH/ZH and rotary axes")
        if c.get("orientation") is None:
            raise self.error(c["line"], "BSPLINE with XH/YH/ZH but no known orientation "
                                        "(A3= B3= C3= before it)")
        h = [pts[0, :3] + AXIS_DISTANCE_MM * np.asarray(c["orientation"])]
        for i in range(1, len(pts)):
            given = c["second"].get(i, {})
            h.append(np.array([given.get(a, h[-1][j]) for j, a in enumerate("XYZ")]))
        return DualCurve(p, knots, pts[:, :3], np.array(c["weights"]), axis_points=np.array(h))

    def bspline_rotary(self, letters) -> None:
        """Rotary axes (A B C) written in the spline: the curve carries them."""
        self.bspline["rotary"].update(letters)

    def bspline_finish(self, line_no: int):
        """End the spline: ``(curve, index of its last control-point block, start_position)``
        or None when no control point was given."""
        c = self.bspline
        self.bspline = None
        if c["last_block"] is None:
            return None
        n = len(c["points"])
        p = c["degree"]
        if n < p + 1:
            raise self.error(c["line"], f"BSPLINE of degree {p} needs at least {p + 1} points "
                                        f"(with the start point), got {n}")
        pl = c["pl"] or [1.0] * (n - p)          # no PL: uniform knots (see the module text)
        if len(pl) < n - p:
            raise self.error(c["line"], f"BSPLINE with {n} points of degree {p} needs PL on the "
                                        f"first {n - p} points, got {len(pl)}")
        inner = np.concatenate([[0.0], np.cumsum(pl[:n - p])])
        knots = np.concatenate([np.zeros(p), inner, np.full(p, inner[-1])])
        pts = np.array(c["points"])
        try:
            if c.get("second"):
                curve = self._dual(c, p, knots, pts)
            elif c["rotary"]:
                from ..core.rotary import ToolPathCurve

                axes = "".join(a for a in "ABC" if a in c["rotary"])
                idx = [3 + "ABC".index(a) for a in axes]
                if not np.all(np.isfinite(pts[:, idx])):
                    raise self.error(c["line"], "BSPLINE with a rotary axis from an unknown "
                                                "position")
                curve = ToolPathCurve(p, knots, pts[:, :3], np.array(c["weights"]), axes=axes,
                                      rotary_points=pts[:, idx])
            else:
                curve = NurbsCurve(p, knots, pts[:, :3], np.array(c["weights"]))
        except ValueError as exc:
            raise self.error(c["line"], f"invalid BSPLINE: {exc}") from None
        return curve, c["last_block"], c["start"]


# ---------------------------------------------------------------------------------------------
# the interpreter's seams (gcode/interpreter.py MOTION_READERS, LINE_READERS; nurbs_read)
# ---------------------------------------------------------------------------------------------
def _state(it) -> DialectReader:
    d = getattr(it, "dialect", None)
    if d is None:
        d = it.dialect = DialectReader(it.filename)
    return d


def _known(v) -> bool:
    return v[0] == v[0] and v[1] == v[1] and v[2] == v[2]


def read_g5(it, motion, line_no, ns, cur, new, params, scv, geometric):
    """``MOTION_READERS["G5"]``: a G5 block's :class:`ExecutedPath` (None off known points).
    A Z, A, B or C that changes counts as the forbidden word (the seam gives positions, not
    words; a Z word repeating the current height is not detected)."""
    if not geometric:
        return None
    moved = {i for i in range(2, 6) if new[i] != cur[i] and not (new[i] != new[i] and cur[i] != cur[i])}
    return _state(it).g5(line_no, ns.plane, cur, new, params, moved, scv[0])


class G52Curve:
    """LinuxCNC ``G5.2`` ... ``G5.3`` being read (the :data:`CURVE_READERS` seam)."""

    name = "G5.2 NURBS curve (no G5.3)"

    def __init__(self, line_no):
        self.line_no = line_no

    @classmethod
    def start(cls, it, idx, line_no, text_i, words, comments, ns, tk, cur, known, new, f_word):
        from .model import Block

        if not _known(cur):
            raise it.error(line_no, "G5.2 from an unknown position")
        c = cls(line_no)
        it.curve = c
        c._point(it, line_no, ns, tk, cur, first=True)
        return (Block(idx, line_no, text_i, words, comments, ns, ns.position, ns.position,
                      "G5.2", None, False, f_word), cur, known)

    def _point(self, it, line_no, ns, tk, cur, first=False):
        from .interpreter import apply_axes

        axes = tk.axes or {}
        params = tk.params or {}
        bad = [k for k in params if k not in "PLNF"]
        if bad:
            raise it.error(line_no, f"{bad[0]} in a G5.2 block (X Y P L only)")
        if any(i >= 2 for i in axes):
            raise it.error(line_no, "G5.2 control points are XY only (LinuxCNC ignores Z)")
        has_x, has_y = 0 in axes, 1 in axes
        if has_x != has_y:
            raise it.error(line_no, "G5.2 control point needs both X and Y")
        point = list(cur)
        sc = 25.4 if ns.units == "G20" else 1.0
        apply_axes(point, axes, ns.distance, (sc,) * 6)
        _state(it).g5_2(line_no, ns.plane, cur, point, params, has_x, first)

    def block(self, it, idx, line_no, text_i, words, comments, ns, tk, cur, known):
        from .model import Block, _frozen6

        pos = ns.position
        gcodes = [g for g in (tk.gcodes or ()) if g not in ("G5.2",)]
        if tk.mcodes or any(g != "G5.3" for g in gcodes):
            what = (tk.mcodes or gcodes)[0]
            raise it.error(line_no, f"{what} inside a G5.2 NURBS curve (started at line "
                                    f"{self.line_no}; end it with G5.3)")
        if "G5.3" in gcodes:
            if tk.axes:
                raise it.error(line_no, "axis words with G5.3")
            it.curve = None
            element = _state(it).g5_3(line_no, 25.4 if ns.units == "G20" else 1.0)
            new = list(cur)
            new[0], new[1] = element.curve.control_points[-1][:2]
            end = _frozen6(new)
            ns.position = end
            ns.motion = None            # LinuxCNC: no motion mode after G5.3
            return (Block(idx, line_no, text_i, words, comments, ns, pos, end, "G5.2", element,
                          False, None), new, True)
        if not tk.axes and not tk.params:
            return (Block(idx, line_no, text_i, words, comments, ns, pos, pos, None, None,
                          False, None), cur, known)
        self._point(it, line_no, ns, tk, cur)
        return (Block(idx, line_no, text_i, words, comments, ns, pos, pos, "G5.2", None, False,
                      None), cur, known)


def read_siemens_line(it, idx, line_no, text_i, raw, state, cur, known):
    """``LINE_READERS``: a Sinumerik BSPLINE line, any line inside a spline, or None."""
    from .model import Block, _frozen6
    from .tokens import _word

    d = _state(it)
    if d.bspline is None and "=" not in raw and "SPLINE" not in raw.upper():
        return None
    if d.bspline is None and not SIEMENS_HINT.search(raw):
        return None
    parsed = siemens_words(raw)
    if parsed is None:
        if d.bspline is None:
            return None
        raise it.error(line_no, "unexpected text inside a BSPLINE spline")
    keyword, params, letters, comments = parsed
    ns = state.copy()
    sc = 25.4 if ns.units == "G20" else 1.0
    words = tuple(_word(c, format(v, "g"), v) for c, v in letters)
    pos = state.position
    codes = [(c, v) for c, v in letters if c in "GM"]
    axes = {}
    f_word = None
    for c, v in letters:
        if c == "F":
            if v < 0:
                raise it.error(line_no, "negative feed")
            f_word = ns.feed = v * sc
        elif c in "XYZABC":
            if c in axes:
                raise it.error(line_no, f"{c} twice in one block")
            axes[c] = v
        elif c not in "GMN":
            raise it.error(line_no, f"{c} in a BSPLINE block (X Y Z A B C F N SD PL PW only)")
    if d.bspline is not None and not keyword and codes:
        # the spline ends here: this block carries it (and a G0/G1 move of its own after it)
        if params:
            raise it.error(line_no, "the block ending a BSPLINE may not carry SD/PL/PW")
        # G0..G3 end the spline; G90/G91 may ride along (the restated "G91 G01" that
        # returns an incremental chain to G91 after its curves)
        # (and G93/G94: the restated "G93 G01" after a G93 chain written in G94)
        gs = [v for c, v in codes if c == "G"]
        motions = [v for v in gs if v in (0.0, 1.0, 2.0, 3.0)]
        distance = [v for v in gs if v in (90.0, 91.0)]
        feed_mode = [v for v in gs if v in (93.0, 94.0)]
        if (len(motions) + len(distance) + len(feed_mode) != len(gs) or len(distance) > 1
                or len(feed_mode) > 1):
            raise it.error(line_no, "only G0..G3 (with G90 or G91, G93 or G94) end a BSPLINE "
                                    "spline")
        got = d.bspline_finish(line_no)
        if got is None:
            return None                 # no control point: read the line as usual
        curve, _, start = got
        if getattr(curve, "axis_points", None) is not None:
            it.orientation = curve.orientation(curve.domain[1])[0]
        if not motions:
            raise it.error(line_no, "a BSPLINE spline must be ended by G0..G3")
        ns.motion = "G" + format(motions[-1], "g")
        if distance:
            ns.distance = "G" + format(distance[0], "g")
        if feed_mode:
            ns.feed_mode = "G" + format(feed_mode[0], "g")
        new = list(cur)
        new[:3] = curve.control_points[-1]
        if getattr(curve, "axes", ""):
            for a, v in zip(curve.axes, curve.rotary_points[-1]):
                new[3 + "ABC".index(a)] = v
        if axes:
            # G1 X.. Y.. after the spline (the Sinumerik manual's own example): the block ends
            # the spline and then moves in a line; the element is both, joined at the spline's
            # end (the line as a degree-p segment behind a p-fold knot: exact)
            if ns.motion not in ("G0", "G1") or getattr(curve, "axes", "") \
                    or getattr(curve, "axis_points", None) is not None:
                raise it.error(line_no, "a BSPLINE may be ended by a moving G0 or G1 of a "
                                        "three-axis spline only (end it with G1 alone)")
            spline_end = list(new)
            for c, v in axes.items():
                i = "XYZABC".index(c)
                k = sc if i < 3 else 1.0
                new[i] = v * k if ns.distance == "G90" else spline_end[i] + v * k
            if any(new[i] != spline_end[i] for i in range(3, 6)):
                raise it.error(line_no, "a BSPLINE may not be ended by a move of a rotary axis")
            curve = spline_and_line(curve, np.asarray(new[:3], dtype=float))
        end = _frozen6(new)
        ns.position = end
        return (Block(idx, line_no, text_i, words, tuple(comments), ns, start, end, "BSPLINE",
                      curve, False, f_word), new, True)
    if codes:
        raise it.error(line_no, f"{codes[0][0]}{codes[0][1]:g} in a BSPLINE spline block")
    if not _known(cur):
        raise it.error(line_no, "BSPLINE from an unknown position")
    if keyword:
        if d.bspline is not None:
            raise it.error(line_no, "BSPLINE inside a BSPLINE spline (end it with G1 first)")
        d.bspline_start(line_no, cur[:6], params.get("SD"), state.position)
        d.bspline["orientation"] = getattr(it, "orientation", None)
    elif d.bspline is None:
        raise it.error(line_no, "SD/PL/PW outside a BSPLINE spline")
    ns.motion = "BSPLINE"
    if not axes:
        if "PL" in params or "PW" in params:
            raise it.error(line_no, "PL/PW without a control point")
        return (Block(idx, line_no, text_i, words, tuple(comments), ns, pos, pos, None, None,
                      False, f_word), cur, known)
    prev = d.bspline["points"][-1]
    point = list(prev)
    for c, v in axes.items():
        i = "XYZABC".index(c)
        s = sc if i < 3 else 1.0            # rotary axes in degrees in any units
        point[i] = v * s if ns.distance == "G90" else prev[i] + v * s
    second = {k[0]: v * sc for k, v in params.items() if k in ("XH", "YH", "ZH")}
    if second and ns.distance != "G90":
        raise it.error(line_no, "XH/YH/ZH in G91 (written absolute only)")
    d.bspline_point(line_no, point, params, idx, second or None)
    rot = [c for c in axes if c in "ABC"]
    if rot:
        d.bspline_rotary(rot)
    new = list(cur)
    new[:6] = point
    end = _frozen6(new)
    ns.position = end
    return (Block(idx, line_no, text_i, words, tuple(comments), ns, pos, end, "BSPLINE", None,
                  False, f_word), new, True)


def spline_and_line(curve: NurbsCurve, point) -> NurbsCurve:
    """``curve`` followed by the line from its end to ``point`` as one NURBS: the line is a
    degree-``p`` segment (control points at ``k / p`` of it, weights 1 after the shared end
    point, so a rational curve's last weight stays and the segment is still the straight line)
    behind a ``p``-fold knot, its parameter span the line's length."""
    p = curve.degree
    a = np.asarray(curve.control_points[-1], dtype=float)
    b = np.asarray(point, dtype=float)
    length = float(np.linalg.norm(b - a))
    if length == 0.0:
        return curve
    t = np.asarray(curve.knots, dtype=float)
    end = t[-1]
    knots = np.concatenate([t[:-1], np.full(p + 1, end + length)])   # the joint p-fold
    line = a + (b - a) * (np.arange(1, p + 1)[:, None] / p)
    pts = np.vstack([curve.control_points, line])
    w = np.concatenate([curve.weights, np.ones(p)])
    return NurbsCurve(p, knots, pts, w)


def register() -> None:
    """Plug the readers into the interpreter (done once, on import of this module)."""
    from .interpreter import LINE_READERS, MOTION_READERS
    from .nurbs_read import register_curve_reader

    MOTION_READERS["G5"] = read_g5
    register_curve_reader("G5.2", G52Curve)
    if read_siemens_line not in LINE_READERS:
        LINE_READERS.append(read_siemens_line)


register()
