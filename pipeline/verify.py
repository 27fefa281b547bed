"""Verify orchestration: read two programs and check the fitted one against the original.

Both programs are read as streams (:func:`~nurbspost.gcode.reader.read_items`: runs of plain G1
lines and the bodies of G06.2 curves as arrays) into compact
summaries (:func:`~nurbspost.gcode.verify.summarize`: the sampled feed path and the lines
``missing_lines`` needs; no block is kept) and swept in order
(:func:`~nurbspost.gcode.verify.verify_summaries`). An original that moves rotary axes is read
again as a whole program for :func:`~nurbspost.gcode.rotary.tool_path_check`.
"""

from __future__ import annotations

from ..gcode.reader import file_chunks, read_items, read_program
from ..gcode.verify import Verification, summarize, verify_programs, verify_summaries
from .io import read_text


def _verify_lines(orig_lines, fit_lines, tol, original_name, fitted_name, contour_tol,
                  angle_tol, whole):
    so = summarize(read_items(orig_lines, original_name, curves=True))
    if so.rotary:
        o_text, f_text = whole()
        return verify_programs(read_program(o_text, original_name),
                               read_program(f_text, fitted_name), tol, contour_tol,
                               angle_tol=angle_tol)
    sf = summarize(read_items(fit_lines, fitted_name, curves=True), keep_texts=True)
    return verify_summaries(so, sf, tol, contour_tol, angle_tol=angle_tol)


def verify_texts(original: str, fitted: str, tol: float, original_name: str = "<original>",
                 fitted_name: str = "<fitted>", contour_tol: float | None = None,
                 angle_tol: float = 0.01) -> Verification:
    """:func:`~nurbspost.gcode.verify.verify_programs` of two programs given as text."""
    return _verify_lines([original], [fitted], tol, original_name,
                         fitted_name, contour_tol, angle_tol, lambda: (original, fitted))


def verify_files(original: str, fitted: str, tol: float,
                 contour_tol: float | None = None, angle_tol: float = 0.01) -> Verification:
    """Check ``fitted`` against ``original`` (paths, ``-`` = stdin for one of them): every
    cutting point within ``tol`` of the fitted path, every point of the fitted path within
    ``contour_tol`` (default ``tol + 0.010``) of the original polyline, every rotary axis
    within ``angle_tol`` degrees at the matched points, every non-motion line kept in order.
    Files are read as streams (memory: the sampled paths, not the programs)."""
    if original == "-" or fitted == "-":
        return verify_texts(read_text(original), read_text(fitted), tol, original, fitted,
                            contour_tol, angle_tol)
    return _verify_lines(file_chunks(original), file_chunks(fitted), tol, original, fitted,
                         contour_tol, angle_tol, lambda: (read_text(original), read_text(fitted)))


def failure_message(v: Verification, original: str, fitted: str) -> str:
    """One line saying why ``v`` failed (call only when ``not v.ok``)."""
    if v.point_ok and v.path_ok and not v.angle_ok:
        return (f"{fitted}: a rotary axis of {original} is {v.max_angle_deviation_deg:.5f} deg "
                f"from the fitted path (tolerance {v.angle_tol_deg:g} deg)")
    if not v.point_ok:
        return (f"{fitted}: a cutting point of {original} is {1e3 * v.max_point_deviation_mm:.3f} um "
                f"from the fitted path (tolerance {1e3 * v.tol_mm:.3f} um)")
    if not v.path_ok:
        return (f"{fitted}: the fitted path is {1e3 * v.max_path_deviation_mm:.3f} um from the "
                f"polyline of {original} (contour band {1e3 * v.contour_tol_mm:.3f} um)")
    return f"{fitted}: line {v.missing_lines[0]} of {original} is missing"
