"""Fanuc / ISO G06.2 NURBS block writer.

Format (Fanuc "NURBS interpolation", ISO dialect)::

    G06.2 P4 K0. X.. Y.. Z.. [R..] F..     first control point = current position
    K.. X.. Y.. Z.. [R..]                   one block per further control point
    K..  (x order)                          the last ``order`` knots, K only

Number of knots = control points + order; the first and last ``order`` knots are equal
(clamped). Weights ``R`` are written only when not 1.
"""

from __future__ import annotations

import numpy as np

from ..core.curve import NurbsCurve

MM_PER_INCH = 25.4
ROTARY_LETTERS = "ABC"
ROTARY_DECIMALS = 3
"""Rotary axes are written in degrees with 3 decimals (0.001 deg), whatever the length units."""


def format_number(value: float, decimals: int) -> str:
    """Fixed-point text with at most ``decimals`` decimals, trailing zeros dropped but the
    decimal point kept (``12.``, ``-0.5``): Fanuc reads a number without a point in least input
    increments. Never exponent notation, never ``-0.``.

    >>> format_number(1e-05, 3), format_number(-0.0004, 3), format_number(12.5, 4)
    ('0.', '0.', '12.5')
    """
    text = f"{round(float(value), decimals):.{decimals}f}"
    if "." in text:
        text = text.rstrip("0")
    if text in ("-0.", "-."):
        text = "0."
    if text.startswith("-0.") and set(text[3:]) <= {"0"}:
        text = "0."
    return text


def units_scale(units: str) -> tuple[float, int]:
    """(mm per program unit, coordinate decimals) for ``G20``/``G21``."""
    return (MM_PER_INCH, 4) if units == "G20" else (1.0, 3)


def g06_2_blocks(curve: NurbsCurve, *, units: str = "G21", feed_mm_min: float | None = None,
                 knot_decimals: int = 4, axes: str = "XYZ", decimals: int | None = None,
                 weight_decimals: int = 6, omit: str = "",
                 rotary_decimals: int = ROTARY_DECIMALS) -> list[str]:
    """The G06.2 blocks (without line endings) for a curve given in mm.

    Coordinates are converted to the program's ``units`` and written with its precision
    (3 decimals mm, 4 inch), rotary axes (A B C in ``axes``: Fanuc "NURBS interpolation for
    5-axis machining", which needs tool centre point control G43.4) in degrees with
    :data:`ROTARY_DECIMALS` (``rotary_decimals``: more where the program writes more); knots as given (they are parameters, not lengths) with
    ``knot_decimals``. The caller passes curves whose numbers are already on that grid
    (:class:`nurbspost.core.fit.Quantizer`), so the text is the verified curve. ``decimals``
    overrides the coordinate precision (design data written exactly). Axes in ``omit`` are
    not written: in G06.2 an omitted coordinate repeats the previous control point (the current
    position for the first), so an axis constant along the path -- a Z the program never
    states, say -- is left where the machine has it instead of being commanded to a value.
    """
    unit, dec = units_scale(units)
    dec = dec if decimals is None else decimals
    p = np.array(curve.control_points, dtype=float)
    linear = [j for j, a in enumerate(axes) if a not in ROTARY_LETTERS]
    p[:, linear] /= unit                # rotary axes (A B C) are degrees in any units
    if p.shape[1] != len(axes):
        raise ValueError(f"curve has {p.shape[1]} coordinates, axes {axes!r} has {len(axes)}")
    t = curve.knots
    w = curve.weights
    order = curve.order
    n = curve.n_control
    lines = []
    for i in range(n):
        words = []
        if i == 0:
            words += ["G06.2", f"P{order}"]
        words.append("K" + format_number(t[i], knot_decimals))
        words += [a + format_number(v, rotary_decimals if a in ROTARY_LETTERS else dec)
                  for a, v in zip(axes, p[i]) if a not in omit]
        if w[i] != 1.0:
            words.append("R" + format_number(w[i], weight_decimals))
        if i == 0 and feed_mm_min is not None:
            words.append("F" + format_number(feed_mm_min / unit, units_scale(units)[1]))
        lines.append(" ".join(words))
    for j in range(n, n + order):
        lines.append("K" + format_number(t[j], knot_decimals))
    return lines


def line_cost(curve: NurbsCurve | None = None) -> int:
    """Lines of one curve written by :func:`g06_2_blocks`: one block per control point and
    ``order`` knot-only blocks. ``None``: the smallest curve (cubic, 4 control points). This
    is what the fitter's never-bigger rule compares with the G01 lines a curve would replace
    (:func:`nurbspost.core.fit.fit_chain`)."""
    return 8 if curve is None else curve.n_control + curve.order


def run_lines(incremental: bool = False) -> int:
    """Lines :func:`nurbspost.gcode.program.output_lines` adds around a run of consecutive
    curves: the ``G01`` restated after it and, in an incremental (G91) chain, ``G90`` before."""
    return 2 if incremental else 1


EXACT_DECIMALS = 10
"""Decimals for design data written without refitting (DXF splines): enough that reading the
program back gives the drawing's knots, control points and weights to 1e-9."""


def path_program(paths, *, units: str = "G21", feed_mm_min: float = 1000.0, source: str = "",
                 safe_z: float | None = None, decimals: int | None = None,
                 curve_decimals=None) -> list[str]:
    """A program (lines without endings) that runs the drawing's paths as they are: NURBS as
    G06.2, lines as G01, XY-plane arcs as G02/G03 (I J incremental), each path reached by a
    G00. Coordinates with ``decimals`` (None: exact numbers, :data:`EXACT_DECIMALS`, for a
    reference); ``curve_decimals`` maps ``id(curve)`` to the ``(decimals, knot_decimals,
    weight_decimals)`` its numbers were rounded to (default: ``decimals``, 4, 4)."""
    from ..core.path import Arc, Line

    unit, dec = units_scale(units)
    exact = decimals is None
    places = EXACT_DECIMALS if exact else decimals
    curve_decimals = curve_decimals or {}

    def xyz(p, d=places):
        return " ".join(a + format_number(v, d) for a, v in zip("XYZ", np.asarray(p)[:3] / unit))

    out = ["%", "O0001", f"({source})" if source else "(nurbspost)", f"{units} G90 G17 G94"]
    feed = "F" + format_number(feed_mm_min / unit, dec)
    for path in paths:
        start = path[0].start
        if safe_z is not None:
            out.append("G00 Z" + format_number(safe_z / unit, dec))
        out.append("G00 " + xyz(start))
        first = True
        for el in path:
            f = (" " + feed) if first else ""
            if isinstance(el, NurbsCurve):
                cd, kd, wd = ((EXACT_DECIMALS,) * 3 if exact
                              else curve_decimals.get(id(el), (places, 4, 4)))
                lines = g06_2_blocks(el, units=units, decimals=cd, knot_decimals=kd,
                                     weight_decimals=wd)
                out.append(lines[0] + f)
                out.extend(lines[1:])
                out.append("G01")
            elif isinstance(el, Line):
                out.append("G01 " + xyz(el.end) + f)
            elif isinstance(el, Arc) and el.plane == "G17" and el.turns == 0:
                ij = (el.center[:2] - el.start[:2]) / unit
                out.append(("G02 " if el.clockwise else "G03 ") + xyz(el.end)
                           + f" I{format_number(ij[0], places)} J{format_number(ij[1], places)}"
                           + f)
            else:
                raise ValueError(f"cannot write {type(el).__name__} in plane {getattr(el, 'plane', '?')}")
            first = False
    out += ["M30", "%"]
    return out
