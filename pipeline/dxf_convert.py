"""DXF conversions of ``nurbspost fit``: a fitted program as a DXF drawing (:func:`fitted_dxf`)
and a DXF drawing as a G-code program written as drawn (:func:`dxf_program`). Moved unchanged
from :mod:`nurbspost.pipeline.fit` (which re-exports them)."""

from __future__ import annotations

import io

from ..gcode.reader import read_program
from ..gcode.verify import feed_elements
from .report import REPORT_SCHEMA


def fitted_dxf(text: str, units: str) -> str:
    """The fitted program ``text`` as a DXF drawing (SPLINEs, LINEs, ARCs of its feed moves)."""
    from ..dxf.writer import write_dxf

    fitted = read_program(text, "<fitted output>")
    buf = io.StringIO()
    write_dxf(feed_elements(fitted), buf, units="inch" if units == "G20" else "mm")
    return buf.getvalue()


DXF_DECIMALS = ((0, 4, 4), (1, 4, 6), (2, 4, 6))
"""Extra coordinate decimals, knot and weight decimals tried in turn for a drawing's spline
until the written curve is within half the tolerance of the drawn one (a Fanuc word holds 8
digits: knots stay at 4 decimals of a parameter of the curve's length)."""


def dxf_program(path: str, feed: float = 1000.0, tol: float = 0.005) -> tuple[str, dict]:
    """A DXF drawing as a G-code program, written as drawn (no refitting): its splines as
    G06.2 with the drawing's own knots (mapped onto the curve's length), control points and
    weights, lines G01, arcs G02/G03, every number at the controller's precision (3 decimals
    mm, 4 inch; a spline takes up to 2 more coordinate decimals and 6 weight decimals where its
    rounding would move it more than ``tol / 2``: :data:`DXF_DECIMALS`).

    Checked before it is returned: the written program against the drawing written with exact
    numbers, both ways (:func:`~nurbspost.pipeline.verify.verify_texts`, contour band = point
    tolerance = ``tol``). Returns ``(text, summary)``; the summary has the keys of a fit report
    that apply, ``max_deviation_mm`` the measured deviation."""
    from ..core.curve import NurbsCurve
    from ..core.errors import FitCheckError
    from ..core.written import curve_deviation, written_curve
    from ..dxf.reader import read_dxf
    from ..gcode.fanuc import path_program, units_scale
    from .verify import verify_texts

    drawing = read_dxf(path)
    units = "G20" if drawing.units == "inch" else "G21"
    unit, dec = units_scale(units)
    paths, places = [], {}
    for p in drawing.paths:
        new_path = []
        for el in p:
            if isinstance(el, NurbsCurve):
                for extra, kd, wd in DXF_DECIMALS:
                    try:
                        w = written_curve(el, unit_mm=unit, decimals=dec + extra,
                                          knot_decimals=kd, weight_decimals=wd)
                    except ValueError:   # its knots collapse on the grid (a tiny curve)
                        continue
                    if curve_deviation(el, w, resolution=min(1e-4, tol / 20)) <= tol / 2:
                        break
                else:
                    raise FitCheckError(f"{path}: a spline cannot be written within {tol:g} mm "
                                        f"at {dec + extra} decimals; nothing written")
                places[id(w)] = (dec + extra, kd, wd)
                el = w
            new_path.append(el)
        paths.append(new_path)
    lines = path_program(paths, units=units, feed_mm_min=feed, source=path, decimals=dec,
                         curve_decimals=places)
    text = "\n".join(lines) + "\n"
    exact = "\n".join(path_program(drawing.paths, units=units, feed_mm_min=feed,
                                    source=path)) + "\n"
    check = verify_texts(exact, text, tol, path, "<written program>", contour_tol=tol)
    if not check.ok:
        worst = max(check.max_point_deviation_mm, check.max_path_deviation_mm)
        raise FitCheckError(f"{path}: the written program is {worst * 1000:.3f} "
                            f"um from the drawing (tolerance {tol * 1000:g} um); nothing written")
    curves = [e for p in paths for e in p if isinstance(e, NurbsCurve)]
    summary = {"schema": REPORT_SCHEMA, "status": "drawn", "input": path, "output_lines": len(lines), "paths": len(drawing.paths),
               "elements": len(drawing.elements), "nurbs_curves": len(curves),
               "control_points": int(sum(c.n_control for c in curves)),
               "nurbs_blocks": int(sum(c.n_control + c.order for c in curves)),
               "max_deviation_mm": float(max(check.max_point_deviation_mm,
                                             check.max_path_deviation_mm)),
               "refitted": False, "units": units}
    return text, summary
