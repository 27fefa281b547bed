"""G06.2 read-back: the blocks of a Fanuc/ISO NURBS curve -> one :class:`NurbsCurve`.

``G06.2 [P<order>] K X Y Z [R] [F]`` then one ``K X Y Z [R]`` block per control point, then
``order`` blocks with K only; omitted coordinates repeat the previous control point (the
current position for the first). All blocks of the curve have motion ``"G6.2"``; the last one
carries the curve (mm) as ``element`` and ends at the last control point.

Rotary words A B C in the blocks (Fanuc "NURBS interpolation for 5-axis machining", under tool
centre point control G43.4/G43.5) are read in degrees in any units; a curve whose rotary axes
move gets a :class:`~nurbspost.core.rotary.ToolPathCurve` (the tool-tip NURBS in XYZ plus the
rotary control points on the same knots and weights) and ends at its last control point,
rotary axes included.

:data:`CURVE_READERS` maps a motion code to the class that reads a curve opened by it. Other
dialects (LinuxCNC G5.2, Siemens BSPLINE) plug in there: a class with ``start`` (a classmethod)
and ``block`` as :class:`G062Curve` has, registered with :func:`register_curve_reader`.
"""

from __future__ import annotations

import re

import numpy as np

from ..core.curve import NurbsCurve
from ..core.rotary import ToolPathCurve
from .model import Block, _frozen6
from .modal import _GROUP
from .tokens import _canon, _lazy_findall, _words_of


_PLAIN_OPENING = re.compile(r"[ \t]*(?:[Nn][ \t]*[0-9]+[ \t]*)?[Gg][ \t]*0*6\.2[ \t]*"
                            r"(?:[PpKkXxYyZzRrFf][ \t]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[ \t]*)*"
                            r"\r?\n?")
"""An opening block whose words are all of the letters G N P K X Y Z R F (a fitted program's
``G06.2 P4 K0. X1.5 Z.2 F1500.``): its Words need not be built to check them."""


class G062Curve:
    """A Fanuc/ISO ``G06.2`` NURBS curve being read (one instance per curve).

    The interpreter's seam for multi-block curves (see :data:`CURVE_READERS`): ``start`` reads
    the opening block and sets ``it.curve`` to the new instance; while ``it.curve`` is set every
    block goes to its ``block`` method, which returns ``(Block, cur, known)`` like the
    interpreter and clears ``it.curve`` when the curve is complete (the last block carries the
    :class:`~nurbspost.core.curve.NurbsCurve`). ``name`` and ``line_no`` name an unterminated
    curve in the error message.
    """

    name = "G06.2 NURBS curve"

    __slots__ = ("order", "knots", "points", "weights", "closing", "line_no", "origin")

    def __init__(self, order, line_no, start):
        self.order = order
        self.knots = []
        self.points = []
        self.weights = []
        self.closing = 0
        self.line_no = line_no
        self.origin = start

    @classmethod
    def start(cls, it, idx, line_no, text_i, words, comments, ns, tk, cur, known, new, f_word):
        """Read the block that opens a curve (``G06.2 P.. K.. X..``); sets ``it.curve``."""
        err = it.error
        params = tk.params or {}
        axes = tk.axes or {}
        if ns.distance == "G91":
            raise err(line_no, "G06.2 under G91 (incremental) is not supported")
        if words is None and _PLAIN_OPENING.fullmatch(text_i):
            bad = []                  # every word's letter is one of G N P K X Y Z R F
        else:                         # (its words are built when the block is asked)
            if words is None:
                words = _words_of(_lazy_findall(text_i))
            bad = [w.letter for w in words if w.letter not in "GNPKXYZABCRF"]
        if bad or any(g != "G6.2" and _GROUP.get(g) not in ("units", "feed_mode", "plane")
                      for g in (tk.gcodes or ())):
            raise err(line_no, "unexpected word in G06.2 block: "
                      + (bad[0] if bad else next(g for g in tk.gcodes if g != "G6.2")))
        if "K" not in params:
            raise err(line_no, "G06.2 block without a knot K")
        order = params.get("P", 4.0)
        if order != int(order) or order < 2:
            raise err(line_no, f"G06.2 order P must be an integer >= 2, got {order:g}")
        base = new
        if not (base[0] == base[0] and base[1] == base[1] and base[2] == base[2]):
            if any(i not in axes for i in range(3)):
                raise err(line_no, "G06.2 start point unknown (give X, Y and Z)")
        c = cls(int(order), line_no, ns.position)
        it.curve = c
        c._control_point(it, line_no, ns, params, axes, base)
        pos = ns.position
        if new is not cur:
            pos = _frozen6(new)
            ns.position = pos
        return (Block(idx, line_no, text_i, words, comments, ns, ns.position, ns.position, "G6.2",
                      None, False, f_word), new, new[0] == new[0] and new[1] == new[1]
                and new[2] == new[2])

    def _control_point(self, it, line_no, ns, params, axes, prev):
        c = self
        err = it.error
        sc = 25.4 if ns.units == "G20" else 1.0
        k = params["K"]
        if c.knots and k < c.knots[-1]:
            raise err(line_no, f"G06.2 knots must be non-decreasing: K{k:g} after "
                               f"K{c.knots[-1]:g}")
        p = list(c.points[-1]) if c.points else list(prev[:6])
        for i, v in axes.items():
            p[i] = v * sc if i < 3 else v      # rotary axes: degrees in any units
        w = params.get("R", 1.0)
        if not w > 0:
            raise err(line_no, f"G06.2 weight R must be > 0, got {w:g}")
        c.knots.append(k)
        c.points.append(p)
        c.weights.append(w)

    def block(self, it, idx, line_no, text_i, words, comments, ns, tk, cur, known):
        """Read one block while the curve is open (control points, then closing knots)."""
        c = self
        err = it.error
        pos = ns.position
        if not words:
            return (Block(idx, line_no, text_i, words, comments, ns, pos, pos, None, None, False,
                          None), cur, known)
        bad = [w for w in words if w.letter not in "NKXYZABCR"]
        if bad:
            w = bad[0]
            what = _canon(w.letter, w.value) if w.letter in "GM" and w.text else w.letter
            raise err(line_no, f"{what} inside a G06.2 NURBS curve (expected K X Y Z R; "
                               f"curve started at line {c.line_no}, {len(c.points)} control "
                               f"points, {c.closing} of {c.order} closing knots)")
        return self.read(it, idx, line_no, text_i, words, comments, ns, tk.params or {},
                         tk.axes or {}, cur, known)

    def read(self, it, idx, line_no, text_i, words, comments, ns, params, axes, cur, known):
        """:meth:`block` once its words are known to be K X Y Z A B C R N only (the
        interpreter calls it directly for such lines, ``words`` None: built lazily)."""
        c = self
        err = it.error
        pos = ns.position
        if "K" not in params:
            raise err(line_no, "G06.2 control point without a knot K")
        if not axes and "R" not in params:
            k = params["K"]
            if k < c.knots[-1]:
                raise err(line_no, f"G06.2 knots must be non-decreasing: K{k:g} after "
                                   f"K{c.knots[-1]:g}")
            c.knots.append(k)
            c.closing += 1
            if c.closing < c.order:
                return (Block(idx, line_no, text_i, words, comments, ns, pos, pos, "G6.2", None,
                              False, None), cur, known)
            return self._finish(it, idx, line_no, text_i, words, comments, ns, cur)
        if c.closing:
            raise err(line_no, "G06.2 control point after the closing knots")
        self._control_point(it, line_no, ns, params, axes, None)
        return (Block(idx, line_no, text_i, words, comments, ns, pos, pos, "G6.2", None, False,
                      None), cur, known)

    def _finish(self, it, idx, line_no, text_i, words, comments, ns, cur):
        c = self
        it.curve = None
        n = len(c.points)
        if n < c.order:
            raise it.error(line_no, f"G06.2 curve of order {c.order} needs at least {c.order} "
                                      f"control points, got {n}")
        pts = np.asarray(c.points, dtype=float)
        moving = [j for j in range(3, 6) if np.ptp(pts[:, j]) > 0]
        try:
            if moving:   # tool tip and rotary axes on one parameter (five-axis NURBS)
                curve = ToolPathCurve(c.order - 1, c.knots, pts[:, :3], c.weights,
                                      axes="".join("XYZABC"[j] for j in moving),
                                      rotary_points=pts[:, moving])
            else:
                curve = NurbsCurve(c.order - 1, c.knots, pts[:, :3], c.weights)
        except ValueError as exc:
            raise it.error(line_no, f"invalid G06.2 curve (started at line {c.line_no}): "
                                      f"{exc}") from None
        new = cur[:]
        new[:6] = c.points[-1]
        end = _frozen6(new)
        start = ns.position
        ns.position = end
        return (Block(idx, line_no, text_i, words, comments, ns, start, end, "G6.2", curve, False,
                      None), new, True)


CURVE_READERS: dict = {"G6.2": G062Curve}
"""Motion code -> class reading the multi-block curve it opens (see :class:`G062Curve`)."""


def register_curve_reader(code: str, reader) -> None:
    """Let motion code ``code`` (canonical, e.g. ``"G5.2"``) open curves read by ``reader``.

    The code must also be a motion-group code in :data:`nurbspost.gcode.modal._GROUP`."""
    _GROUP[code] = "motion"
    CURVE_READERS[code] = reader
