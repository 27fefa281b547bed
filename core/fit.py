"""Fitting cutter-location chains with cubic B-splines within a tolerance.

Two fitters share one engine:

* ``method="lsq"`` (the first fitter): chord-length parameters, a few uniform knots, least
  squares through the end points, then knots inserted at the worst point of every knot span
  whose points are out of tolerance.
* ``method="paper"`` (the default): the method of the curvature-smoothing paper -- segment
  regions (:mod:`.segment`), curvature smoothing preset points (:mod:`.smoothing`), feature
  points (:mod:`.features`), knots at the feature parameters, least squares that passes exactly
  through the preset points, median-method refinement.

Whatever the method, the promise is checked, not assumed: every cutter point lies within
``tol`` of the *written* curve (control points and knots rounded as the writer prints them,
see :class:`Quantizer`), measured as true point-to-curve distance (Newton projection,
:meth:`NurbsCurve.project`). Two guards go with it: between two cutter points the curve may not
bow from their chord by more than ``tol`` plus the chord's sagitta, and it may not turn
sharper than twice the sharpest three-point circle of its points (no hooks). A region whose
smoothed fit fails is fitted without the smoothing step, then by a cubic interpolating spline,
and if even that fails after rounding it stays as G01 lines.

The fitter lives in four modules: :mod:`.fit_problem` (one region's problem and the promises a
candidate is judged by), :mod:`.knots` (where the knots go: refinement, removal,
redistribution), :mod:`.joins` (smooth joins and the chain's never-bigger decision) and this
one (a region and a chain, end to end), which is the fitter's public face.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import replace

import numpy as np

from .features import DEFAULT_RESOLUTION, feature_points
from .vertices import ROUNDING_OFFSET, noise_offset
from .smoothing import min_radius_from_feed, preset_points, three_point_radius
from .lsq import chord_parameters
from .fit_problem import (CONTOUR_ALLOWANCE, ChainFit, DEGREE, FitPiece, Quantizer, _RegionProblem,
                          _fallback)
from .knot_placement import redistribute_knots
from .knots import refine_by_median, refine_by_worst_point, remove_knots
from .joins import _decide_runs, _pay_for_runs, g06_2_line_cost, join_curves, joinable

NOISE_AWARE = True
"""Fit regions whose points zig-zag beyond their rounding a second time, bends and features
judged at the noise the points show (:func:`.vertices.noise_offset`); the fewer control points
win (:func:`fit_region`). The second fit is not run when its attempts (targets, interpolated
points, features) are those the first fit made, up to the one that decided it: it would be the
same fit, and a tie keeps the first (qa's cases: 9 of the 40 regions that reach the test)."""
NOISE_MIN_POINTS = 50
"""... regions of at least this many points: noise makes the knots of densely sampled regions
(qa's dense_noise: 0.01 mm steps, 1000-point regions); short regions have few features anyway,
and on faceted programs (camotics flower_mold, regions of at most 38 points, a high
:func:`.vertices.noise_offset` from the facets) the second fit cost 37 % more CPU for the same
bytes."""

INTERPOLANT_FIRST = 40
"""Regions of at most this many points are first tried as the cubic interpolating spline
through every point (the fitter's last resort, :func:`.fit_problem._fallback`, here without
the curvature guard); one that breaks a promise (points, bow guard, contour band) stays G01
without the median refinement. The refinement's curves approach that interpolant as it splits intervals
down to single segments, so where the interpolant cannot hold the band nothing it reaches
did either: measured on the corpus, qa's s3/s4/s5 programs, bench_fit's rasters and
compare_methods' paths, 564 short regions had a failing interpolant and one of them was
fitted otherwise (a 10-point region of camotics flower_mold, 9 control points, G01 all the
same: 13 lines for 9); camotics flower_mold's 563 faceted regions of 10-38 points cost 3581
refits, 24 % of all refits of the qa set. A short region whose interpolant holds pays one
interpolation more (29 of them)."""

__all__ = ["DEGREE", "CONTOUR_ALLOWANCE", "Quantizer", "FitPiece", "ChainFit", "fit_region",
           "fit_chain", "join_curves", "joinable", "g06_2_line_cost", "sharpest_of_runs",
           "wide_three_point_radius"]


# ---------------------------------------------------------------------------------------------
# a whole chain

def wide_three_point_radius(points) -> np.ndarray:
    """Radius of the circle through ``P[i-2], P[i], P[i+2]`` (0 where that stencil does not fit,
    so that those points are never judged by it)."""
    p = np.asarray(points, dtype=float)
    out = np.zeros(len(p))
    for parity in (0, 1):
        sub = p[parity::2]
        if len(sub) >= 3:
            out[parity::2][1:-1] = three_point_radius(sub)[1:-1]
    return out


def sharpest_of_runs(moved, radius) -> np.ndarray:
    """Of every run of consecutive moved points, the one with the smallest ``radius``.

    These are the preset points the fit interpolates (and takes as features). The paper's
    presets are isolated high-curvature points; where the smoothing moves a whole stretch,
    interpolating every moved point would put knots at consecutive cutter points and make the
    curve follow the (rounded) shifted points one by one. The other moved points stay shifted
    targets of the least squares, so the stretch is still pulled toward larger radii.
    """
    moved = np.asarray(moved, dtype=bool)
    out = np.zeros_like(moved)
    idx = np.flatnonzero(moved)
    if idx.size == 0:
        return out
    run = np.concatenate([[0], np.cumsum(np.diff(idx) > 1)])
    order = np.lexsort((np.asarray(radius)[idx], run))
    first = np.ones(len(order), dtype=bool)
    first[1:] = run[order][1:] != run[order][:-1]
    out[idx[order[first]]] = True
    return out


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else None


def fit_region(points, tol: float, *, method: str = "paper", quantizer: Quantizer | None = None,
               start_direction=None, parameters: str = "chord", feed: float | None = None,
               min_radius: float | None = None, normal_accel: float = 1000.0,
               max_shift: float | None = None, bow_check: bool = True,
               sagitta_cap: float = np.inf, curvature_factor: float | None = 2.0,
               contour_tol: float | None = None, prune: bool = True) -> FitPiece:
    """Fit one region (no corner inside) and return a :class:`FitPiece` with its stats.

    ``start_direction`` (unit vector) imposes tangent continuity with the previous piece.
    Between two cutter points the curve may leave their chord by ``tol`` plus the chord's
    sagitta on the local three-point circle, the latter capped at ``sagitta_cap`` (the chord
    tolerance the input was discretised with: the design curve was no farther than that).
    Nor may the curve turn sharper than ``curvature_factor`` times the sharpest three-point
    circle of the cutter points (at least 1e-3 /mm): a hook at a short end segment passes the
    tolerance yet makes the machine crawl; such spans are refined like a violation.
    The tolerance budget left after rounding (:meth:`Quantizer.bound`) goes to the preset-point
    shift: ``max_shift`` defaults to half of ``tol`` minus that bound.

    Contour band: every point of the written curve lies within ``contour_tol`` (default
    ``tol + CONTOUR_ALLOWANCE``) of the polyline of ``points``; the bow check above uses it as
    a cap, and each candidate that passes everything else is proven against the band by
    :func:`~nurbspost.core.distance.curve_polyline_deviation` (an upper bound, sampling within
    :data:`CONTOUR_RESOLUTION` with its sagitta added); spans that leave it are refined like
    any violation, and a region that cannot be made to hold it stays G01.
    """
    if contour_tol is None:
        contour_tol = tol + CONTOUR_ALLOWANCE
    t0 = time.perf_counter()
    pts = np.asarray(points, dtype=float)
    m, d = pts.shape
    exponent = 0.5 if parameters == "centripetal" else 1.0
    stats = {"cutter_points": m}
    if method not in ("paper", "lsq"):
        raise ValueError(f"method must be 'paper' or 'lsq', got {method!r}")

    radii = {}  # three_point_radius of the points and of the smoothed targets, computed once

    def radius_of(q):
        if id(q) not in radii:
            radii[id(q)] = (q, three_point_radius(q))  # q kept: its id stays its own
        return radii[id(q)][1]

    def problem(targets, interpolate, features, curvature=True):
        u = chord_parameters(targets, features if method == "paper" else None, exponent)
        if quantizer:  # a domain end that the knot rounding keeps
            u = u * (max(quantizer.knots(u[-1]), 10.0 ** -quantizer.knot_decimals) / u[-1])
        start_tangent = None
        if start_direction is not None:
            speed = np.linalg.norm(targets[1] - targets[0]) / (u[1] - u[0])
            start_tangent = np.asarray(start_direction, dtype=float) * speed
        kappa_allow = np.inf
        if curvature and curvature_factor and m >= 3:
            inv_r = 1.0 / radius_of(targets)[1:-1]
            kappa_allow = curvature_factor * max(float(inv_r.max()), 1e-3)
        return _RegionProblem(pts, targets, u, tol, quantizer, interpolate, start_tangent,
                              bow_check=bow_check, sagitta_cap=sagitta_cap,
                              kappa_allow=kappa_allow, contour_tol=contour_tol)

    none = np.zeros(0, dtype=np.int64)

    def paper_attempts(noise):
        """(targets, interpolated indices, features) to try in turn, bends and features judged
        at a coordinate noise of ``noise`` mm (0: the grid's rounding), and their stats."""
        r_c = min_radius
        if r_c is None and feed:
            r_c = min_radius_from_feed(feed, normal_accel)
        shift = max_shift
        if shift is None:
            shift = max(0.0, 0.5 * tol - (quantizer.bound(d) if quantizer else 0.0))
        moved = mask = np.zeros(m, dtype=bool)
        feature_res = max(DEFAULT_RESOLUTION, noise)
        if r_c and shift > 0 and m >= 3:
            resolution = max(quantizer.step_mm if quantizer else 0.001, noise)
            targets, moved = preset_points(pts, r_c, shift, min_sagitta=2.0 * resolution,
                                           radius=radius_of(pts))
            # a bend is real when the wider circle (neighbours two away) is tight too; one made
            # by noise in the points vanishes there (its sagitta does not grow with the chord)
            spurious = moved & ~(wide_three_point_radius(pts) < 2.0 * r_c)
            targets[spurious] = pts[spurious]
            moved = moved & ~spurious
            mask = sharpest_of_runs(moved, radius_of(pts))

        def later():
            # built as they are needed: an attempt's feature points are computed only when the
            # attempts before it failed (the same attempts, in the same order)
            if mask.any():
                yield targets, np.flatnonzero(mask), feature_points(
                    targets, mask, resolution=feature_res, radius=radius_of(targets))
            # without the smoothing step, when the shifted points leave too little of the
            # tolerance
            plain = feature_points(pts, resolution=feature_res,
                                   radius=radius_of(pts) if m >= 2 else None)
            yield pts, none, plain
            if len(plain) > 2:  # from the end points alone, when noise made spurious features
                yield pts, none, np.array([0, m - 1])
        return later(), dict(preset_points=int(mask.sum()), moved_points=int(moved.sum()))

    def run(attempts, st, tried=None):
        """The first attempt that fits: ``(res, prob, written, iters)``; ``st`` gets its stats,
        ``tried`` (a list) the attempts made."""
        res = prob = written = iters = None
        for k, (targets, interpolate, features) in enumerate(attempts):
            if tried is not None:
                tried.append((targets, interpolate, features))
            prob = problem(targets, interpolate, features)
            if method == "paper":
                res = refine_by_median(prob, features,
                                       radius=radius_of(pts) if m >= 7 else None)
                if res is not None:
                    written, _, f_used, iters = res
                    st.update(feature_points=int(len(features)),
                              final_feature_points=int(len(f_used)))
                    if prune:
                        written, removed = remove_knots(prob, written)
                        if removed:
                            st["knots_removed"] = int(removed)
                        written, moved = redistribute_knots(
                            prob, written, anchors=prob.u[np.unique(features)[1:-1]])
                        if moved:
                            st["knots_redistributed"] = int(moved)
            else:
                res = refine_by_worst_point(prob, max(1, m // 32))
                if res is not None:
                    written, _, _, iters = res
            if res is not None:
                if k > 0 and st.get("preset_points"):  # the first attempt was the smoothed one
                    st["smoothing_dropped"] = True
                if k > 0 and len(features) == 2:
                    st["features_dropped"] = True
                break
        return res, prob, written, iters

    if method == "paper" and m <= INTERPOLANT_FIRST:
        # judged without the curvature guard: the refinement's curves only approach the
        # interpolant, and may turn less sharply than it does
        if _fallback(problem(pts, none, np.array([0, m - 1]), curvature=False)) is None:
            stats.update(fit_us=1e6 * (time.perf_counter() - t0), kept_g01=True,
                         interpolant_fails=True)
            return FitPiece(0, m - 1, None, 0.0, stats=stats)
    if method == "paper":
        attempts, st = paper_attempts(0.0)
        st = {**stats, **st}
        tried = []
        res, prob, written, iters = run(attempts, st, tried)
        # noise-aware: points that zig-zag more than their rounding explains are also fitted
        # with their bends and features judged at the grid step that would explain it
        # (noise_offset); the fewer control points win, the grid's fit on a tie
        noise = noise_offset(pts) / ROUNDING_OFFSET if NOISE_AWARE and m >= NOISE_MIN_POINTS else 0.0
        if noise > min(DEFAULT_RESOLUTION, quantizer.step_mm if quantizer else 0.001):
            attempts_n, st_n = paper_attempts(noise)
            st_n = {**stats, **st_n, "noise_um": round(1e3 * noise, 3)}
            # attempts judged at the noise that equal those the grid's fit made, up to the one
            # that decided it, give the same fit: it cannot win (a tie keeps the grid's)
            rest = iter(attempts_n)
            head = list(itertools.islice(rest, len(tried)))
            same = len(head) == len(tried) and all(
                all(np.array_equal(x, y) for x, y in zip(a, b)) for a, b in zip(head, tried))
            if same and res is None:  # the grid's failed them all: no attempt more either
                head += list(itertools.islice(rest, 1))
                same = len(head) == len(tried)
            res_n = None
            if not same:
                res_n, prob_n, written_n, iters_n = run(itertools.chain(head, rest), st_n)
            if res_n is not None and (res is None or written_n.n_control < written.n_control):
                res, prob, written, iters, st = res_n, prob_n, written_n, iters_n, st_n
                st["noise_aware"] = True
        stats = st
    else:
        res, prob, written, iters = run([(pts, none, np.array([0, m - 1]))], stats)
    u = prob.u
    if res is None:
        fb = _fallback(prob)  # interpolation: no tangent constraint
        if fb is None:
            stats.update(fit_us=1e6 * (time.perf_counter() - t0), kept_g01=True)
            return FitPiece(0, m - 1, None, 0.0, stats=stats)
        written, u = fb
        iters = -1
        stats["fallback"] = "interpolation"
    # the refinement proves the tolerance with upper bounds; report the true distance
    err = float(written.project(pts, u0=np.clip(u, *written.domain))[1].max())
    stats.update(knots=int(len(written.knots)), control_points=int(written.n_control),
                 max_error_um=round(1e3 * err, 3), iterations=int(iters),
                 fit_us=round(1e6 * (time.perf_counter() - t0), 1))
    return FitPiece(0, m - 1, written, err, stats=stats)


MAX_COORDINATE = 2.0 ** 36
"""A chain with a coordinate of this or more (69 km in mm: no machine's) stays G01: squared
distances and curvatures of much larger ones overflow (a typo'd ``X1e300``); ``verify``
refuses such programs (:data:`nurbspost.gcode.verify.COORDINATE_LIMIT_MM`, the same value)."""


def fit_chain(points, tol: float, *, method: str = "paper", quantizer: Quantizer | None = None,
              min_points: int = 5, max_region_points: int = 1500, parameters: str = "chord",
              angle_threshold: float | None = None, ratio_threshold: float | None = None,
              feed: float | None = None, min_radius: float | None = None,
              normal_accel: float = 1000.0, max_shift: float | None = None,
              bow_check: bool = True, chord_tol: float | str | None = "auto",
              min_gain_points: int = 10, contour_tol: float | None = None,
              allow_growth: bool = False, line_cost=None, run_lines: int = 1,
              join_smooth: bool = False, on_piece=None) -> ChainFit:
    """Fit a chain of cutter points ``(m, ndim)`` within ``tol`` (same units as the points).

    The chain is split into regions at real corners and length-ratio jumps
    (:func:`nurbspost.core.segment.split_regions`; ``chord_tol="auto"`` judges corners against
    the chord tolerance the CAM system evidently used when that exceeds ``tol``, so smooth
    curves sampled coarser than ``tol`` are not cut at every vertex) and into pieces of at most
    ``max_region_points`` points (bounded solve size; joined tangent-continuously). Regions with
    fewer than ``min_points`` points stay G01, and so do regions of fewer than
    ``min_gain_points`` points whose curve needs a control point per cutter point (an
    interpolation: more blocks than the G01 lines, little smoothing). Every curve also stays
    within ``contour_tol`` (default ``tol + CONTOUR_ALLOWANCE``) of the polyline it replaces
    (:func:`fit_region`).

    Never bigger: unless ``allow_growth``, a curve replaces a region's G01 lines only when it
    takes fewer lines than they do, counted by the writer's ``line_cost(curve)`` (called with
    ``None`` it returns the cost of the smallest curve; regions with no more lines than that
    are not fitted at all; default :func:`g06_2_line_cost`), and every run of consecutive
    curves must also pay for the ``run_lines`` lines the writer adds around a run (the restated
    ``G01`` after it, a ``G90`` before it in an incremental chain): a run that saves no more
    than that goes back to G01. So no region and no chain grows. Each piece's
    ``stats["rule"]`` says which rule decided. With ``allow_growth`` the rule for short
    regions above (``min_gain_points``) applies instead.

    ``join_smooth`` (for writers that take repeated interior knots: G06.2; the pipeline passes
    it there): consecutive curves at a "smooth" join are written as one curve whose join is a
    knot of multiplicity ``degree`` (:func:`join_curves`: the same geometry, one header and one
    set of closing knots fewer), and the never-bigger choice is made over the whole chain
    (:func:`_decide_runs`): a curve that continues its smooth neighbour costs only what joining
    adds, so regions of more than ``degree`` lines beside a smooth join are fitted too, and a
    piece's ``stats["joined_regions"]`` counts the regions of its curve. ``on_piece(n)``, if
    given, is called with the number of points of each piece as it is done (progress). Consecutive pieces share their boundary point,
    which each interpolates, so the path is continuous; pieces after a "smooth" join start with
    the previous piece's end tangent.

    Examples
    --------
    A semicircle in 200 points (chord sagitta 0.8 um) becomes one curve:

    >>> import numpy as np
    >>> s = np.linspace(0, np.pi, 200)
    >>> pts = np.c_[50 * np.cos(s), 50 * np.sin(s), np.zeros_like(s)]
    >>> fit = fit_chain(pts, 0.005)
    >>> fit.max_error <= 0.005 and len(fit.curves) == 1
    True

    In 60 points its chords are 17.7 um off the circle: no curve within 5 um of the points
    also stays in the default contour band (15 um) of their polyline, so it stays G01:

    >>> s = np.linspace(0, np.pi, 60)
    >>> coarse = np.c_[50 * np.cos(s), 50 * np.sin(s), np.zeros_like(s)]
    >>> len(fit_chain(coarse, 0.005).curves), len(fit_chain(coarse, 0.005, contour_tol=0.05).curves)
    (0, 1)
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise ValueError(f"points must have shape (m, ndim) with m >= 2, got {pts.shape}")
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol!r}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite")
    m = len(pts)
    if np.abs(pts).max() >= MAX_COORDINATE:
        if on_piece:
            on_piece(m)
        return ChainFit((FitPiece(0, m - 1, None, 0.0, "start",
                                  {"cutter_points": m, "kept_g01": True,
                                   "rule": "G01: coordinates beyond 2^36 mm"}),))
    moves = np.any(pts[1:] != pts[:-1], axis=1)
    if not moves.all():
        return _fit_without_repeats(pts, moves, tol, on_piece, dict(
            method=method, quantizer=quantizer, min_points=min_points,
            max_region_points=max_region_points, parameters=parameters,
            angle_threshold=angle_threshold, ratio_threshold=ratio_threshold, feed=feed,
            min_radius=min_radius, normal_accel=normal_accel, max_shift=max_shift,
            bow_check=bow_check, chord_tol=chord_tol, min_gain_points=min_gain_points,
            contour_tol=contour_tol, allow_growth=allow_growth, line_cost=line_cost,
            run_lines=run_lines, join_smooth=join_smooth))
    from .segment import estimate_chord_tolerance, split_regions

    if chord_tol == "auto":
        chord_tol = estimate_chord_tolerance(pts) if m >= 3 else 0.0
    regions = split_regions(pts, tol, angle_threshold=angle_threshold,
                            ratio_threshold=ratio_threshold, chord_tol=chord_tol)
    sagitta_cap = max(tol, chord_tol or 0.0)
    bounds = _region_pieces(regions, max_region_points)
    if line_cost is None:
        line_cost = g06_2_line_cost
    min_cost = line_cost(None)  # the cheapest curve the writer can write
    pieces = []
    prev_curve = None
    joining = join_smooth and not allow_growth
    for idx, (a, b, join) in enumerate(bounds):
        n_lines = b - a  # the G01 lines of the region
        short = b - a + 1 < min_points
        # a short region may pay as part of its smooth neighbour's curve: one that continues
        # a fitted curve, or one before a region long enough for a curve of its own
        nxt = bounds[idx + 1] if idx + 1 < len(bounds) else None
        may_join = joining and n_lines > DEGREE and (
            (join == "smooth" and prev_curve is not None)
            or (nxt is not None and nxt[2] == "smooth" and nxt[1] - nxt[0] > min_cost))
        if not allow_growth and n_lines <= min_cost and not may_join:
            short, why = True, f"G01: {n_lines} lines, the smallest curve takes {min_cost}"
        elif short:
            why = f"G01: fewer than {min_points} points"
        if short:
            pieces.append(FitPiece(a, b, None, 0.0, join, {"cutter_points": b - a + 1,
                                                           "kept_g01": True, "rule": why}))
            prev_curve = None
            if on_piece:
                on_piece(b - a + 1)
            continue
        direction = None
        if join == "smooth" and prev_curve is not None:
            direction = _unit(prev_curve(prev_curve.domain[1], 1))
        piece = fit_region(pts[a:b + 1], tol, method=method, quantizer=quantizer,
                           start_direction=direction, parameters=parameters, feed=feed,
                           min_radius=min_radius, normal_accel=normal_accel, max_shift=max_shift,
                           bow_check=bow_check, sagitta_cap=sagitta_cap, contour_tol=contour_tol)
        curve = piece.curve
        n = b - a + 1
        if curve is None:
            piece.stats["rule"] = "G01: no curve holds tol and the contour band"
        elif joining:  # decided over the whole chain (_decide_runs)
            piece.stats["lines_g01"] = int(n_lines)
        elif not allow_growth:
            cost = int(line_cost(curve))
            piece.stats["lines_g01"], piece.stats["lines_curve"] = int(n_lines), int(cost)
            if cost < n_lines:
                piece.stats["rule"] = f"curve: {cost} lines for {n_lines}"
            else:
                curve = None
                piece.stats["kept_g01"] = "more lines"
                piece.stats["rule"] = f"G01: the curve takes {cost} lines for {n_lines}"
        elif n < min_gain_points and curve.n_control >= n:
            # a curve with a control point per cutter point on a short region compresses
            # nothing and smooths little: its G01 lines are kept
            curve = None
            piece.stats["kept_g01"] = "no gain"
            piece.stats["rule"] = "G01: short region, a control point per point (--allow-growth)"
        else:
            piece.stats["rule"] = "curve: --allow-growth"
        pieces.append(FitPiece(a, b, curve, piece.max_error if curve else 0.0, join, piece.stats))
        prev_curve = curve
        if on_piece:
            on_piece(n)
    if joining:
        pieces = _decide_runs(pieces, line_cost, run_lines)
    if not allow_growth:
        pieces = _pay_for_runs(pieces, run_lines)
    return ChainFit(tuple(pieces))


def _region_pieces(regions, max_region_points: int) -> list[tuple[int, int, str]]:
    """``[(a, b, join)]``: the regions of :func:`~nurbspost.core.segment.split_regions` cut
    into pieces of at most ``max_region_points`` points (joined "smooth")."""
    bounds: list[tuple[int, int, str]] = []
    for r, (a, b) in enumerate(np.asarray(regions.bounds)):
        join = "start" if r == 0 else ("corner" if regions.kinds[r - 1] == "corner" else "smooth")
        n = b - a + 1
        k = max(1, int(np.ceil((n - 1) / (max_region_points - 1))))
        cuts = np.round(np.linspace(a, b, k + 1)).astype(int)
        for j in range(k):
            bounds.append((int(cuts[j]), int(cuts[j + 1]), join if j == 0 else "smooth"))
    return bounds


def piece_bounds(points, tol: float, *, chord_tol: float, angle_threshold: float | None = None,
                 ratio_threshold: float | None = None,
                 max_region_points: int = 1500) -> list[tuple[int, int, str]]:
    """``[(a, b, join)]``: the pieces :func:`fit_chain` fits ``points`` in (with the same
    arguments), found without fitting: its regions (corners, length-ratio jumps) and their
    cuts at ``max_region_points``, each ``(first point, last point, join with the piece
    before)``; on a chain with repeated points, those of its distinct points mapped back to the
    first occurrences (as :func:`fit_chain` maps its pieces). The streaming engine cuts a long
    chain into windows at these joins before fitting them.

    Examples
    --------
    >>> pts = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]], dtype=float)
    >>> piece_bounds(pts, 0.005, chord_tol=0.0)
    [(0, 2, 'start'), (2, 4, 'corner')]
    """
    from .segment import split_regions

    pts = np.asarray(points, dtype=float)
    moves = np.any(pts[1:] != pts[:-1], axis=1)
    first = np.flatnonzero(np.r_[True, moves])
    if len(first) < 2:
        return [(0, len(pts) - 1, "start")]
    regions = split_regions(pts[first], tol, angle_threshold=angle_threshold,
                            ratio_threshold=ratio_threshold, chord_tol=chord_tol)
    bounds = _region_pieces(regions, max_region_points)
    return [(int(first[a]), int(first[b]) if i + 1 < len(bounds) else len(pts) - 1, j)
            for i, (a, b, j) in enumerate(bounds)]


def _fit_without_repeats(pts, moves, tol, on_piece, options) -> ChainFit:
    """:func:`fit_chain` of a chain with zero-length steps (a point repeated, as CAM systems
    write at pass ends and tool-path joins): a repeat has no direction and carries no geometry,
    so the chain is fitted on its distinct points and each piece's ends are mapped back to the
    first occurrence of its end points; the repeats then lie inside a piece (a curve passes
    through them, since they coincide with a point it keeps within ``tol``) or between its
    G01 lines, which stay as written. The never-bigger count is the distinct points' (so it
    errs towards G01). A chain with no two distinct points stays G01."""
    m = len(pts)
    first = np.flatnonzero(np.r_[True, moves])  # first occurrence of each distinct point
    if len(first) < 2:
        if on_piece:
            on_piece(m)
        return ChainFit((FitPiece(0, m - 1, None, 0.0, "start",
                                  {"cutter_points": m, "kept_g01": True,
                                   "rule": "G01: the chain does not move"}),))
    sub = fit_chain(pts[first], tol, on_piece=on_piece, **options)
    pieces = [replace(p, start=int(first[p.start]), end=int(first[p.end])) for p in sub.pieces]
    pieces[-1] = replace(pieces[-1], end=m - 1)  # trailing repeats close the last piece
    if on_piece and m > len(first):
        on_piece(m - len(first))
    return ChainFit(tuple(pieces))
