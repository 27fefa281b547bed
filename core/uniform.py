"""Refitting a piece on uniform knots, for LinuxCNC's ``G5.2`` (which builds its own uniform
clamped knot vector, see :mod:`.lcnc`).

The fitted pieces of :func:`nurbspost.core.fit.fit_chain` have knots at feature points and
median refinements: not uniform, so ``G5.2`` would run a different curve. :func:`uniform_refit`
fits the piece's cutter points again with ``S`` equal knot spans (chord-length parameters,
least squares through both end points, with the end tangents of the original piece where a
neighbour joins it smoothly), rounds the control points as the writer prints them, and accepts
the first ``S`` (from the original span count upwards, growing by a quarter) for which

* every cutter point lies within ``tol`` of the path LinuxCNC executes for the rounded curve
  (its biarcs, :func:`nurbspost.core.lcnc.executed_path`), and no biarc step fails;
* between two cutter points the rounded curve leaves their chord by at most ``tol`` plus the
  chord's sagitta on the local three-point circle, capped at ``sagitta_cap`` (the fitter's bow
  rule, :func:`nurbspost.core.fit.chord_bow_excess`);
* the executed path stays within ``contour_tol`` of the points' polyline (the contour band).

The fitter's curvature guard (no hooks sharper than twice the points' sharpest circle) is not
repeated here.

It gives up (returns None: the caller writes ``G5``) when ``S`` would exceed
``max_spans`` (by default four times the original span count plus 4) or when the control
points would outnumber the cutter points. (Parameter correction -- projecting the points and
refitting -- was tried: on a 3/4 ellipse it lowers the error of a given ``S`` by 10-40 %,
not enough to be worth its cost here.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .curve import NurbsCurve
from .distance import Segments, path_polylines, points_to_polylines, polyline_deviation
from .fit_problem import Quantizer, chord_bow_excess
from .lcnc import ExecutedPath, executed_path
from .lsq import SchoenbergWhitneyError, chord_parameters, clamped_knots, lsq_spline, segment_lengths
from .smoothing import three_point_radius

__all__ = ["UniformFit", "uniform_refit", "executed_deviation"]

ORDER = 4


@dataclass(frozen=True)
class UniformFit:
    curve: NurbsCurve          # rounded control points on LinuxCNC's knots (mm, XYZ)
    path: ExecutedPath         # what LinuxCNC plans for it
    max_error: float           # largest cutter-point distance to ``path``
    spans: int
    trials: int


def executed_deviation(points, path, resolution: float = 1e-5) -> np.ndarray:
    """Distance of each point to an executed path (exact to ``resolution``)."""
    polys = path_polylines([path], resolution)
    return points_to_polylines(np.asarray(points, dtype=float)[:, :3], polys)


def _allowance(points, tol, sagitta_cap):
    p = np.asarray(points, dtype=float)
    if len(p) < 3:
        return np.full(max(0, len(p) - 1), tol)
    inv_r = 1.0 / three_point_radius(p)
    sag = segment_lengths(p) ** 2 * np.maximum(inv_r[:-1], inv_r[1:]) / 8.0
    return tol + np.minimum(sag, sagitta_cap)


def uniform_refit(points, tol: float, *, quantizer: Quantizer, original: NurbsCurve | None = None,
                  start_tangent: bool = False, end_tangent: bool = False,
                  sagitta_cap: float = np.inf, contour_tol: float = np.inf,
                  max_spans: int | None = None) -> UniformFit | None:
    """Fit ``points`` (m, 3), constant Z, on uniform knots within ``tol`` (see the module).
    Consecutive repeated points are fitted and measured once (they are the same point).

    ``original`` is the piece's fitted curve: its span count is where the search starts and,
    with ``start_tangent``/``end_tangent``, its end directions are imposed. ``contour_tol``:
    the executed path must also stay within it of the points' polyline (the contour band).
    """
    pts = np.asarray(points, dtype=float)
    if len(pts) >= 2:
        # repeated points (zero-length moves) carry no geometry: fitted and measured once
        pts = pts[np.r_[True, np.any(pts[1:] != pts[:-1], axis=1)]]
    m = len(pts)
    if m < 2 or np.ptp(pts[:, 2]) != 0:
        return None
    z = float(pts[0, 2])
    xy = pts[:, :2]
    u = chord_parameters(xy)
    length = u[-1]
    k0 = 1
    if original is not None:
        t = np.asarray(original.knots)
        k0 = max(1, len(np.unique(t[(t > t[0]) & (t < t[-1])])) + 1)
    if max_spans is None:
        max_spans = 4 * k0 + 4 if original is not None else m
    max_spans = min(max_spans, m - ORDER + 1)
    tangents = {}
    if original is not None:
        a, b = original.domain
        for key, flag, at in (("start_tangent", start_tangent, a), ("end_tangent", end_tangent, b)):
            if flag:
                d = np.asarray(original(at, 1), dtype=float)[:2]
                nd = np.linalg.norm(d)
                if nd > 0:
                    tangents[key] = d / nd   # chord-length parameters: unit speed
    allow = _allowance(pts, tol, sagitta_cap)
    s = k0
    trials = 0
    while s <= max_spans:
        trials += 1
        knots = clamped_knots(np.linspace(0.0, length, s + 1)[1:-1], 0.0, length, ORDER - 1)
        try:
            fit = lsq_spline(u, xy, knots, ORDER - 1, **tangents)
        except (SchoenbergWhitneyError, ValueError, np.linalg.LinAlgError):
            s = s + max(1, s // 4)
            continue
        cp = quantizer.coords(np.c_[fit.control_points, np.full(fit.n_control, z)])
        cp[0], cp[-1] = pts[0], pts[-1]          # the end points are on the grid already
        path = executed_path(cp, np.ones(len(cp)), ORDER, z, quantizer.unit_mm)
        if path.failed == 0:
            dist = executed_deviation(pts, path)
            if dist.max() <= tol and (not np.isfinite(contour_tol) or polyline_deviation(
                    path_polylines([path], 1e-5), Segments([pts])) <= contour_tol):
                rounded = NurbsCurve(ORDER - 1, knots, cp)
                u_foot, _ = rounded.project(pts, u0=u)
                if np.all(chord_bow_excess(rounded, pts, u_foot, allow) <= 0):
                    return UniformFit(path.curve, path, float(dist.max()), s, trials)
        s = s + max(1, s // 4)
    return None
