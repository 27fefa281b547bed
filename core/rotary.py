"""Tool tip and tool orientation fitted in sync: chains with rotary axes (issue 10).

A chain of ``m`` cutter locations with ``r`` rotary axes is an ``(m, 3 + r)`` array: X Y Z of
the tool tip in mm, then the rotary axes (A, B, C: one or two of them) in degrees, exactly as
the program writes them. It is fitted as *one* NURBS over all these coordinates: one knot
vector, one parameter, so that the rotary values at a curve parameter belong to the tool tip at
the same parameter (the tip curve and the orientation curve share their parameter, the paper's
reference [9]).

How (rules chosen here, where the paper is silent)
--------------------------------------------------
*The tip leads.* The tool tip is fitted by :func:`nurbspost.core.fit.fit_chain` exactly as a
three-axis chain (the paper's segmentation, presets, features, least squares and median
refinement, tolerance ``tol``). The rotary axes are then carried by the *same* B-spline basis
(:func:`carry_rotary`): least squares at the tip's foot parameters, through both end values;
where a rotary promise fails, the median method adds a knot in the offending span, inserted
into the tip curve too (Boehm insertion: the tip keeps its shape), until both hold.

*Corners.* A corner is a corner in position *or* in orientation: ``fit_chain`` cuts the tip at
its own corners; before that the chain is cut where the orientation turns sharply against the
tip motion (:func:`orientation_corners`: corners of the graph of each rotary axis, scaled by
``tol / angle_tol`` mm per degree, over the tip's arc length).

*Wraps and standing tips.* A block whose rotary step exceeds 180 degrees (``C359 -> C1`` as
written, or the 358 degree move it literally is) stays a G01 block between two regions: its
meaning is the controller's rotary mode, which a curve through both numbers would replace by
one interpretation. Rotary values are never unwrapped. A block where the tip does not move
(the tool only turns) ends the tip's corner test there (it needs distinct tip points) and
is a region boundary.

*The promises* (checked on the written, rounded curve; :func:`check_piece` measures them):

1. every input point: at the foot parameter ``u`` of its tip on the tip curve, the tip is
   within ``tol`` and every rotary axis within ``angle_tol`` of the input's values;
2. between two consecutive input points (curve parameters between their foot parameters,
   sampled at 1/8 .. 7/8), every rotary axis stays within the range the input's linear
   interpolation spans between the two, widened by ``angle_tol``.

A piece that cannot keep them stays G01. Rotary numbers are written with
``rotary_decimals`` (3: 0.001 degree) whatever the program's length units; the end control
points are the input's own values. At a tangent-continuous ("smooth") join of two tip pieces
the rotary axes are continuous in value, not necessarily in rate.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .curve import NurbsCurve
from .fit import ChainFit, FitPiece, Quantizer, fit_chain
from .segment import split_regions

ROTARY_AXES = "ABC"
WRAP_STEP_DEG = 180.0
"""A rotary step larger than this (in degrees, as written) is a wrap: kept as its G01 block."""
STANDING_TIP_MM = 1e-9
BAND_SAMPLES = (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)


@dataclass(frozen=True, eq=False)
class ToolPathCurve(NurbsCurve):
    """A five-axis NURBS as a program states it: the tool-tip curve (this :class:`NurbsCurve`,
    XYZ in mm, so every three-axis consumer sees the tip path) and the rotary axes ``axes``
    (e.g. ``"AC"``) with control points ``rotary_points`` ``(n, r)`` in degrees on the same
    knots and weights (one parameter for tip and orientation)."""

    axes: str = ""
    rotary_points: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        r = np.array(self.rotary_points, dtype=float).reshape(self.n_control, len(self.axes))
        r.setflags(write=False)
        object.__setattr__(self, "rotary_points", r)

    def full(self) -> NurbsCurve:
        """The curve over all its axes, ``(n, 3 + r)``: tip then rotary."""
        return NurbsCurve(self.degree, self.knots, np.hstack([self.control_points,
                                                              self.rotary_points]), self.weights)


@dataclass(frozen=True)
class PieceCheck:
    tip_mm: float           # largest tip distance at the matching parameters
    angle_deg: float        # largest rotary difference at the matching parameters
    band_deg: float         # largest excursion beyond the linear-interpolation band (<= 0 ok)

    def ok(self, tol: float, angle_tol: float) -> bool:
        return self.tip_mm <= tol and self.angle_deg <= angle_tol and self.band_deg <= 0.0


def check_piece(curve: NurbsCurve, points, angle_tol: float, tol: float) -> PieceCheck:
    """Measure the promises of ``curve`` (3 + r coordinates, mm and degrees) on ``points``
    ``(m, 3 + r)``: the matching parameter of a point is the foot point of its tip on the tip
    curve; the band is sampled between consecutive foot parameters."""
    pts = np.asarray(points, dtype=float)
    tipc = NurbsCurve(curve.degree, curve.knots, curve.control_points[:, :3], curve.weights)
    u = _foot_parameters(tipc, pts[:, :3])
    tip = float(np.linalg.norm(tipc(u) - pts[:, :3], axis=1).max(initial=0.0))
    err, band = _rotary_check(curve, pts, u, angle_tol)
    return PieceCheck(tip, float(err.max(initial=0.0)), float(band.max(initial=-np.inf)))


def kept_steps(points) -> np.ndarray:
    """Indices ``k`` of the steps ``k -> k + 1`` that stay G01 blocks: rotary wraps (a step of
    more than :data:`WRAP_STEP_DEG` on some rotary axis) and standing tips (the tool only
    turns; no tip corner test can be made across it)."""
    p = np.asarray(points, dtype=float)
    step_rot = np.abs(np.diff(p[:, 3:], axis=0)).max(axis=1, initial=0.0)
    step_tip = np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1)
    return np.flatnonzero((step_rot > WRAP_STEP_DEG) | (step_tip <= STANDING_TIP_MM))


def orientation_corners(points, tol: float, angle_tol: float, isolation: float = 3.0) -> np.ndarray:
    """Indices where the orientation turns sharply against the tip motion.

    Rule: a vertex ``i`` is an orientation corner when, for some rotary axis, (a) it is a
    ``"corner"`` of the graph ``(sigma, s * q)`` over the tip's arc length ``sigma`` (``s = tol /
    angle_tol`` mm per degree; :func:`nurbspost.core.segment.split_regions` with the graph's
    own chord tolerance) *and* (b) the jump of the rate ``dq / dsigma`` there exceeds
    ``isolation`` times the jumps at both neighbouring vertices. (b) is needed because the
    tip, not the orientation, set the sampling: a smooth tilt over a long tip step has a large
    graph sagitta, but its rate changes about as much at the neighbours; a real corner is one
    isolated jump. The tip must move on every step (no standing tip)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 3:
        return np.zeros(0, dtype=np.int64)
    dsig = np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1)
    sigma = np.concatenate([[0.0], np.cumsum(dsig)])
    s = tol / angle_tol
    cuts = set()
    for j in range(3, p.shape[1]):
        rate = np.diff(p[:, j]) / dsig
        jump = np.abs(np.diff(rate))                     # at vertices 1 .. m-2
        nb = np.maximum(np.r_[0.0, jump[:-1]], np.r_[jump[1:], 0.0])
        graph = np.c_[sigma, s * p[:, j]]
        regs = split_regions(graph, tol, chord_tol="auto")
        for i, kind in enumerate(regs.kinds):
            v = int(regs.bounds[i + 1, 0])
            if kind == "corner" and jump[v - 1] > isolation * nb[v - 1]:
                cuts.add(v)
    return np.array(sorted(cuts), dtype=np.int64)


def _foot_parameters(tip_curve: NurbsCurve, tip) -> np.ndarray:
    from .lsq import chord_parameters

    a, b = tip_curve.domain
    c = chord_parameters(tip)
    u, _ = tip_curve.project(tip, u0=a + (b - a) * c / c[-1])
    u[0], u[-1] = a, b
    return np.maximum.accumulate(u)


def _rotary_check(full: NurbsCurve, pts, u, angle_tol: float):
    """(per-point rotary error, per-step band excess) of ``full`` at the tip parameters ``u``."""
    at = full(u)[:, 3:]
    err = np.abs(at - pts[:, 3:]).max(axis=1)
    lo_q = np.minimum(pts[:-1, 3:], pts[1:, 3:]) - angle_tol
    hi_q = np.maximum(pts[:-1, 3:], pts[1:, 3:]) + angle_tol
    band = np.full(len(pts) - 1, -np.inf)
    for f in BAND_SAMPLES:
        q = full(u[:-1] + f * (u[1:] - u[:-1]))[:, 3:]
        band = np.maximum(band, np.max(np.maximum(lo_q - q, q - hi_q), axis=1))
    return err, band


def median_knots(u, t, bad_u, quantizer: Quantizer) -> list:
    """A new knot at the median cutter parameter of each knot span of ``t`` that holds one of
    the parameters ``bad_u`` (a violation), rounded as written; spans with fewer than two
    cutter points inside, or whose rounded median is not strictly inside, get none."""
    inner = np.unique(t)
    span = np.clip(np.searchsorted(inner, bad_u, side="right") - 1, 0, len(inner) - 2)
    new = []
    for sp in np.unique(span):
        idx = np.flatnonzero((u > inner[sp]) & (u < inner[sp + 1]))
        if idx.size < 2:
            continue
        knot = float(quantizer.knots(u[idx[len(idx) // 2]]))
        if inner[sp] < knot < inner[sp + 1]:
            new.append(knot)
    return new


def carry_rotary(tip_curve: NurbsCurve, points, tol: float, angle_tol: float,
                 quantizer: Quantizer, rotary_decimals: int = 3, max_rounds: int = 16):
    """Carry the rotary columns of ``points`` ``(n, 3 + r)`` by the basis of the fitted (and
    written) ``tip_curve``: least squares at the tip's foot parameters through both end values,
    then the paper's median method on the knot spans that violate a rotary promise (a knot at
    the parameter of the median cutter point of the span, inserted into the tip curve exactly
    by Boehm's algorithm, so the tip keeps its shape up to the rounding of its new control
    points, which is measured again). Returns ``(curve (3 + r coordinates) or None, stats)``."""
    from scipy.interpolate import BSpline

    from .lsq import SchoenbergWhitneyError, lsq_spline

    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if tip_curve.is_rational:
        return None, {"kept_g01": "rational tip curve"}
    k = tip_curve.degree
    tip = pts[:, :3]
    u = _foot_parameters(tip_curve, tip)
    curve = tip_curve
    for rnd in range(max_rounds + 1):
        t = curve.knots
        try:
            rot = lsq_spline(u, pts[:, 3:], t, k, interpolate=np.array([0, n - 1]))
        except (SchoenbergWhitneyError, ValueError, np.linalg.LinAlgError):
            return None, {"kept_g01": "rotary least squares singular"}
        rc = np.round(np.asarray(rot.control_points, dtype=float), rotary_decimals)
        full = NurbsCurve(k, t, np.hstack([curve.control_points, rc]))
        err, band = _rotary_check(full, pts, u, angle_tol)
        stats = {"max_angle_error_deg": round(float(err.max(initial=0.0)), 5),
                 "rotary_knots_added": rnd}
        bad_pts = np.flatnonzero(err > angle_tol)
        bad_seg = np.flatnonzero(band > 0.0)
        if bad_pts.size == 0 and bad_seg.size == 0:
            tip_err = float(tip_curve.project(tip, u0=u)[1].max()) if rnd == 0 else tip_dist
            stats["max_tip_error_um"] = round(1e3 * tip_err, 3)
            return full, stats
        new = median_knots(u, t, np.concatenate([u[bad_pts], u[bad_seg], u[bad_seg + 1]]),
                           quantizer)
        if not new:
            return None, {"kept_g01": "rotary promise needs knots the data cannot carry",
                          **stats}
        spl = BSpline(t, np.asarray(curve.control_points, dtype=float), k)
        for knot in new:
            spl = spl.insert_knot(knot)
        curve = NurbsCurve(k, spl.t, quantizer.coords(spl.c))
        tip_dist = float(curve.project(tip, u0=u)[1].max())
        if tip_dist > tol:
            return None, {"kept_g01": "tip out of tolerance after rotary knots", **stats}
    return None, {"kept_g01": "rotary needs too many knots", **stats}


def fit_tool_chain(points, tol: float, angle_tol: float, *, quantizer: Quantizer | None = None,
                   rotary_decimals: int = 3, method: str = "paper", parameters: str = "chord",
                   feed: float | None = None, min_radius: float | None = None,
                   normal_accel: float = 1000.0, max_shift: float | None = None,
                   min_points: int = 5, contour_tol: float | None = None,
                   on_piece=None, static_only: bool = False) -> ChainFit:
    """Fit tool tip and rotary axes of a chain ``(m, 3 + r)`` (mm, degrees) with one NURBS per
    piece, all coordinates on one knot vector and parameter (see the module docstring).

    The tip is fitted by :func:`nurbspost.core.fit.fit_chain` (the paper's method, its
    corners, its tolerance ``tol``); the rotary axes by :func:`carry_rotary` on each tip curve.
    Returns a :class:`ChainFit` whose curves have ``3 + r`` coordinates (mm, degrees) as
    written; ``piece.stats`` says why a piece stayed G01. ``join`` is ``"corner"`` at tip and
    orientation corners, wraps and standing tips.

    ``static_only`` (no tool centre point control: only three-axis curves may be written):
    every step where a rotary axis moves stays a G01 block, and each run between such steps,
    where the rotary axes stand still, is fitted as a three-axis chain; its curves carry the
    run's constant rotary values as their rotary control points. Nothing is fitted that could
    not be written, so the moving parts cost nothing.

    Examples
    --------
    >>> import numpy as np
    >>> s = np.linspace(0, 1, 80)
    >>> pts = np.round(np.c_[40 * s, 10 * np.sin(3 * s), np.zeros_like(s), 20 * s,
    ...                      30 * s ** 2], 3)
    >>> fit = fit_tool_chain(pts, 0.005, 0.01)
    >>> [c.ndim for c in fit.curves]
    [5]
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (4, 5) or pts.shape[0] < 2:
        raise ValueError(f"points must have shape (m, 4) or (m, 5), got {pts.shape}")
    if not (tol > 0 and angle_tol > 0):
        raise ValueError("tol and angle_tol must be positive")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite")
    m = len(pts)
    q = quantizer or Quantizer()
    if static_only:
        return _fit_static_runs(pts, tol, q, min_points, on_piece,
                                dict(method=method, parameters=parameters, feed=feed,
                                     min_radius=min_radius, normal_accel=normal_accel,
                                     max_shift=max_shift, min_points=min_points,
                                     **({} if contour_tol is None
                                        else {"contour_tol": contour_tol})))
    kept = kept_steps(pts)
    work: list[tuple[int, int, str]] = []     # (a, b, "fit" | why it stays G01)
    a = 0
    for kk in list(kept) + [m - 1]:
        kk = int(kk)
        if kk > a:
            cuts = a + orientation_corners(pts[a:kk + 1], tol, angle_tol)
            edges = [a] + cuts.tolist() + [kk]
            work.extend((e0, e1, "fit") for e0, e1 in zip(edges[:-1], edges[1:]))
        if kk < m - 1:
            big = np.abs(pts[kk + 1, 3:] - pts[kk, 3:]).max() > WRAP_STEP_DEG
            work.append((kk, kk + 1, "rotary wrap step (> 180 deg)" if big
                         else "tool turns at a standing tip"))
        a = kk + 1
    def fit_range(a, b):
        return fit_chain(pts[a:b + 1, :3], tol, method=method, quantizer=q,
                         parameters=parameters, feed=feed, min_radius=min_radius,
                         normal_accel=normal_accel, max_shift=max_shift, min_points=min_points,
                         **({} if contour_tol is None else {"contour_tol": contour_tol}))

    def carry(p, a):
        curve, more = carry_rotary(p.curve, pts[a + p.start:a + p.end + 1], tol, angle_tol, q,
                                   rotary_decimals)
        err = 0.0
        if curve is not None:
            err = p.max_error if not more.get("rotary_knots_added") else \
                1e-3 * more["max_tip_error_um"]
        return curve, err, more

    return fit_work(work, fit_range, carry, min_points, on_piece)


def fit_work(work, fit_range, carry, min_points: int, on_piece=None) -> ChainFit:
    """The pieces of a chain cut into ``work`` items ``(a, b, what)`` (inclusive point
    indices): an item ``what == "fit"`` of at least ``min_points`` points is fitted by
    ``fit_range(a, b)`` (the tip's :class:`ChainFit`), and each of its curves is completed by
    ``carry(piece, a) -> (curve or None, max_error, stats)`` (the rotary axes, or the tool
    axis of :mod:`.orient`); any other item stays G01 with ``what`` as the reason. The first
    piece of an item joins its predecessor at a corner."""
    pieces: list[FitPiece] = []
    for a, b, what in work:
        join = "start" if a == 0 else "corner"
        if what != "fit" or b - a + 1 < min_points:
            pieces.append(FitPiece(a, b, None, 0.0, join,
                                   {"cutter_points": b - a + 1,
                                    "kept_g01": True if what == "fit" else what}))
            if on_piece:
                on_piece(b - a + 1)
            continue
        fit = fit_range(a, b)
        for p in fit.pieces:
            stats = dict(p.stats)
            curve, err = None, 0.0
            if p.curve is not None:
                curve, err, more = carry(p, a)
                stats.update(more)
                if curve is None:
                    err = 0.0
            pieces.append(replace(p, start=a + p.start, end=a + p.end, curve=curve,
                                  max_error=err, join=p.join if p.start > 0 else join,
                                  stats=stats))
            if on_piece:
                on_piece(p.end - p.start + 1)
    return ChainFit(tuple(pieces))


STATIC_KEPT = "rotary axes move without TCP (G43.4)"


def _fit_static_runs(pts, tol, q, min_points, on_piece, fit_kw) -> ChainFit:
    """:func:`fit_tool_chain` with ``static_only``: runs of constant rotary values fitted as
    three-axis chains, the steps that turn a rotary axis kept as G01 (one piece each)."""
    m = len(pts)
    moving = np.flatnonzero(np.any(pts[1:, 3:] != pts[:-1, 3:], axis=1))
    pieces: list[FitPiece] = []

    def kept(a, b, why):
        pieces.append(FitPiece(a, b, None, 0.0, "start" if a == 0 else "corner",
                               {"cutter_points": b - a + 1, "kept_g01": why}))
        if on_piece:
            on_piece(b - a + 1)

    a = 0
    for kk in list(moving) + [m - 1]:
        kk = int(kk)
        if kk > a:
            if kk - a + 1 < min_points:
                kept(a, kk, True)
            else:
                fit = fit_chain(pts[a:kk + 1, :3], tol, quantizer=q, **fit_kw)
                rot = pts[a, 3:]
                for p in fit.pieces:
                    curve = p.curve
                    if curve is not None:
                        curve = NurbsCurve(curve.degree, curve.knots,
                                           np.hstack([curve.control_points,
                                                      np.tile(rot, (curve.n_control, 1))]),
                                           curve.weights)
                    pieces.append(replace(p, start=a + p.start, end=a + p.end, curve=curve,
                                          join=p.join if p.start > 0 else
                                          ("start" if a == 0 else "corner")))
                    if on_piece:
                        on_piece(p.end - p.start + 1)
        if kk < m - 1:
            kept(kk, kk + 1, STATIC_KEPT)
        a = kk + 1
    return ChainFit(tuple(pieces))
