"""Where a region's knots go: median-method refinement, worst-point refinement and knot
removal, each judged by the promises of :class:`.fit_problem._RegionProblem` (the
redistribution after removal, and the placements it tries, are in :mod:`.knot_placement`).

Part of the fitter of :mod:`.fit`."""

from __future__ import annotations


import numpy as np

from . import kernels
from .curve import NurbsCurve
from .smoothing import three_point_radius
from .lsq import SchoenbergWhitneyError, interpolating_spline
from .fit_problem import (BETWEEN_KEEP, DEGREE, PRUNE_KEEP, SPLIT_MIN, _RegionProblem,
                          _fit_with_knots)


CREASE_CURVATURE = 10.0
"""A cutter point is a crease (:func:`crease_points`) when its three-point curvature exceeds
this many times the region's median ..."""
CREASE_CONTRAST = 5.0
"""... and this many times the larger of the three-point curvatures three points before and
after it: a kink one or two points wide, not a fillet (whose neighbours are as curved)."""
SPILL_RATIO = 2.0
"""A violating interval next to a violating crease interval whose excess is more than this many
times its own is not split in that round (:func:`refine_by_median`)."""


def crease_points(points, radius=None) -> np.ndarray:
    """Boolean mask of the creases among ``points``: points whose three-point curvature exceeds
    :data:`CREASE_CURVATURE` times the median over the region and :data:`CREASE_CONTRAST` times
    the larger of the curvatures three points before and after them. A crease is a turn below
    the corner threshold made at one vertex (the abs(sin) ridges of bench_fit's raster: a 43
    degree turn at 0.05 mm steps, 15 /mm against a median of 0.27 /mm); the three-point circle
    sees it at the vertex and at most one neighbour. A fillet or a tight bend sampled by
    several points is curved at its neighbours too, and the rounding noise of densely sampled
    points lifts the median with it, so neither counts. ``radius``: the points'
    :func:`~nurbspost.core.smoothing.three_point_radius`, when the caller has it.

    Examples
    --------
    >>> x = np.linspace(0.0, 4.0, 81)
    >>> np.flatnonzero(crease_points(np.c_[x, np.abs(x - 2.0)]))  # a 90 degree kink at x = 2
    array([40])
    >>> s = np.linspace(0, np.pi / 2, 12)            # a fillet: curved over all its points
    >>> bool(crease_points(np.r_[np.c_[np.linspace(-5, 0, 50), np.zeros(50)][:-1],
    ...                          np.c_[np.sin(s), 1 - np.cos(s)],
    ...                          np.c_[np.ones(50), np.linspace(1, 6, 50)][1:]]).any())
    False
    """
    p = np.asarray(points, dtype=float)
    m = len(p)
    out = np.zeros(m, dtype=bool)
    if m < 7:
        return out
    r = three_point_radius(p) if radius is None else np.asarray(radius, dtype=float)
    kap = np.zeros(m)
    np.divide(1.0, r, out=kap, where=np.isfinite(r) & (r > 0))
    near = np.maximum(np.r_[kap[3:], np.zeros(3)], np.r_[np.zeros(3), kap[:-3]])
    median = float(np.median(kap[1:-1]))
    return (kap > CREASE_CURVATURE * max(median, 1e-12)) & (kap > CREASE_CONTRAST * near)


def refine_by_median(prob: _RegionProblem, features, max_iter: int = 40,
                     spill_ratio: float | None = SPILL_RATIO, radius=None):
    """Fit with knots at ``u[features]``, then add the median cutter point of every feature
    interval that holds a violation (a point farther than ``tol`` from the written curve, a
    chord the curve bows away from by more than ``tol`` plus the chord's sagitta, or a span
    sharper than allowed) as a new feature, and refit, until nothing violates.

    The points are measured first; the bow and curvature guards only where they can decide
    something: not when the points already mark every interval and no crease compares the
    intervals' excesses (a single interval, no crease in the region), which is the rule's
    answer either way (bench_fit's 10^5-line raster: 375 of 3071 violating rounds; qa's
    programs: 1058 of 1286).

    Bisecting the offending interval (the paper's "median method") keeps knot spans balanced
    and ends after about ``log2`` of the longest interval rounds. Intervals of four or more
    segments split with a cutter point strictly inside each half; shorter ones (two or three
    segments) are split only in a round where no long interval violates, and only while the
    Schoenberg-Whitney condition holds.

    Creases wait for nobody, their neighbours wait for them: the least-squares error of a
    crease (:func:`crease_points`, a kink below the corner threshold) spills into the
    intervals beside it, which then violate although their own part of the curve needs no
    knot. So an interval whose neighbour holds a crease and exceeds the tolerance by more than
    ``spill_ratio`` times as much as it does (points and bow/curvature guards) is not split in
    that round; once the crease's interval is split it is judged again. If the refinement
    would end with no interval to split while it deferred some, the neighbours of the
    violating intervals are split (a crease between one-segment intervals needs the knots
    beside it). ``spill_ratio=None``: every violating interval splits (the rule before).
    Measured with bench_fit's rasters (abs(sin) ridges at 0.05 mm steps, 5 um): the
    refinement ended at 28-44 interior knots instead of 46-53 on the 284-point passes, and
    after knot removal and redistribution the 2x10^4-line raster took 1774 control points
    instead of 2211, the 10^5-line raster 9132 instead of 10887 (-16 %); compare_methods'
    golden and synthetic paths, the corpus and qa's s3/s4/s5 programs (no crease-driven
    deferral wins or loses there) kept every curve bit for bit. Without the
    crease condition (any neighbour with twice the excess) smooth paths lost (the 1 um cubic
    30 -> 37 control points); with a curvature threshold alone qa's filleted pockets did
    (49 -> 52: a fillet is not a crease).

    ``radius``: the three-point radii of ``prob.points`` when the caller has them (for
    :func:`crease_points`). Returns ``(written_curve, max_error, features, iterations)`` or
    ``None`` when no fit was found.
    """
    f = np.unique(np.asarray(features, dtype=np.int64))
    m = len(prob.points)
    creases = None  # cumulative count of crease points, computed when first needed
    deferred = False
    try:
        curve = _fit_with_knots(prob, prob.u[f[1:-1]])
    except SchoenbergWhitneyError:
        return None
    refined = prob._refined = set()
    for it in range(1, max_iter + 1):
        written = prob.quantizer.curve(curve) if prob.quantizer else curve
        dist, u_foot = prob.foot_points(written)
        bad_pts = np.flatnonzero(dist > prob.tol)
        # a violating point inside an interval marks it; one that is a feature marks both
        # intervals it bounds; a violating segment marks the interval that holds it
        last = len(f) - 2
        right = np.minimum(np.maximum(np.searchsorted(f, bad_pts, side="right") - 1, 0), last)
        left = np.minimum(np.maximum(np.searchsorted(f, bad_pts, side="left") - 1, 0), last)
        marked = np.zeros(last + 1, dtype=bool)  # the intervals marked, in order
        marked[right] = True
        marked[left] = True
        # the guards decide nothing when the points mark every interval already and no crease
        # compares the intervals' excesses: they are not computed then
        needed = not (bad_pts.size and marked.all())
        if not needed and last > 0 and spill_ratio is not None:
            if creases is None:
                creases = np.concatenate([[0], np.cumsum(crease_points(prob.points, radius))])
            needed = bool(creases[-1])
        bow = prob.guards(written, u_foot) if needed else None
        bad_seg = np.flatnonzero(bow > 0.0) if needed else np.zeros(0, dtype=np.int64)
        guarded = bool(bad_pts.size or bad_seg.size)  # an excess to compare (not the band)
        if not guarded:
            bad_seg = prob.contour_violations(written, u_foot)
            if bad_seg.size == 0:
                return written, float(dist.max(initial=0.0)), f, it
        refined.add(_interior_knots(written).tobytes())  # for remove_knots: violating
        seg = np.minimum(np.maximum(np.searchsorted(f, bad_seg, side="right") - 1, 0), last)
        marked[seg] = True
        violating = np.flatnonzero(marked)
        interval = violating
        if spill_ratio is not None and guarded and violating.size > 1:
            if creases is None:
                creases = np.concatenate([[0], np.cumsum(crease_points(prob.points, radius))])
            if creases[-1]:
                excess = np.zeros(last + 1)
                np.maximum.at(excess, right, dist[bad_pts] - prob.tol)
                np.maximum.at(excess, left, dist[bad_pts] - prob.tol)
                np.maximum.at(excess, seg, bow[bad_seg])
                # a crease interval that can still be split (two segments or more)
                crease = ((creases[f[1:] + 1] - creases[f[:-1]]) > 0) & (np.diff(f) >= 2)
                pull = np.where(crease, excess, 0.0)
                beside = np.zeros_like(pull)
                beside[1:] = pull[:-1]
                np.maximum(beside[:-1], pull[1:], out=beside[:-1])
                interval = violating[spill_ratio * excess[violating] >= beside[violating]]
                deferred = deferred or interval.size < violating.size
        chosen = _median_splits(f, interval)
        if chosen.size == 0 and interval.size < violating.size:
            chosen = _median_splits(f, violating)
        if chosen.size == 0 and deferred:
            beside = np.setdiff1d(np.clip(np.r_[violating - 1, violating + 1], 0, last), violating)
            chosen = _median_splits(f, beside)
        grown = np.sort(np.concatenate([f, chosen]))  # medians lie strictly inside: no repeats
        if chosen.size == 0 or len(grown) + 2 > m - 1:
            return None
        try:
            curve = _fit_with_knots(prob, prob.u[grown[1:-1]])
        except SchoenbergWhitneyError:
            return None
        f = grown
    return None


def _interior_knots(curve: NurbsCurve) -> np.ndarray:
    """The distinct interior knots of ``curve``, sorted (``np.unique`` of them: the knot
    vector is sorted already, so the distinct ones are those that differ from the one before)."""
    k = curve.knots
    p = curve.degree
    inner = k[(k > k[p]) & (k < k[-p - 1])]
    if inner.size > 1:
        first = np.empty(inner.size, dtype=bool)
        first[0] = True
        np.not_equal(inner[1:], inner[:-1], out=first[1:])
        inner = inner[first]
    return inner


def _median_splits(f, interval):
    """The median cutter points of the feature intervals ``interval`` (indices into ``f``):
    of those of :data:`SPLIT_MIN` segments or more, or if none, of those of two or three."""
    lo, hi = f[interval], f[interval + 1]
    mid = (lo + hi) // 2
    # long intervals first: knots one or two cutter points apart while long intervals
    # still violate make the curvature ripple there
    chosen = mid[hi - lo >= SPLIT_MIN]
    if chosen.size == 0:
        chosen = mid[hi - lo >= 2]
    return chosen


def knot_significance(curve: NurbsCurve):
    """``(knots, significance)`` for the distinct interior knots of a cubic: the jump of the
    third derivative across each knot times the cube of the two spans it joins,
    ``|jump(d3C/du3)| (h_l + h_r)^3``. Removing a knot whose cubic pieces nearly continue each
    other (small jump) changes the curve by about this much (up to a constant): the
    candidates of knot removal, least significant first."""
    a, b = curve.domain
    t = _interior_knots(curve)
    if t.size == 0:
        return t, np.zeros(0)
    edges = np.concatenate([[a], t, [b]])
    mids = 0.5 * (edges[:-1] + edges[1:])
    d3 = curve(mids, 3)
    step = d3[1:] - d3[:-1]
    jump = np.sqrt(np.add.reduce(step * step, axis=1))  # np.linalg.norm's operations
    h = edges[1:] - edges[:-1]
    return t, jump * (h[:-1] + h[1:]) ** 3


def _between_reference(prob: _RegionProblem):
    """``(u, points, unit tangents)`` of the cubic interpolating spline through the region's
    cutter points at the quarter and middle parameters between them: the smooth curve the
    points sample, to O(h^4) on smooth data. Knot removal keeps the curve within ``tol`` of it
    there (normal distance), so that the curve stays near the design *between* the points,
    not only at them. None when no interpolant can be built."""
    if prob._between is None:  # computed once per region problem (knot removal, redistribution)
        prob._between = (_between_reference_of(prob),)
    return prob._between[0]


def _between_reference_of(prob: _RegionProblem):
    if kernels.ENABLED and kernels.GBSV:  # interpolant and points in one call, the same floats
        u, q = prob.u, prob.points
        if (u.dtype == np.float64 and u.ndim == 1 and q.dtype == np.float64 and q.ndim == 2
                and q.shape[0] == u.size >= 4 and 2 <= q.shape[1] <= kernels.MAX_DIM):
            ok, us, pts, tangents = kernels.between_reference(
                np.ascontiguousarray(u), np.ascontiguousarray(q), kernels.GBSV)
            if ok:
                return us, pts, tangents
    try:
        ref = interpolating_spline(prob.u, prob.points, DEGREE)
    except (ValueError, np.linalg.LinAlgError):
        return None
    tck = ref.kernel_tck() if kernels.ENABLED else None
    if tck is not None and 2 <= ref.ndim <= kernels.MAX_DIM:  # the same floats, compiled
        return kernels.between_points(tck[0], tck[1], np.ascontiguousarray(prob.u, dtype=np.float64))
    lo, hi = prob.u[:-1], prob.u[1:]
    us = np.concatenate([lo + f * (hi - lo) for f in (0.25, 0.5, 0.75)])
    d0, d1 = ref.derivatives(us, 1)
    speed = np.linalg.norm(d1, axis=1)
    ok = speed > 0
    return us[ok], d0[ok], d1[ok] / speed[ok, None]


REMOVE_SKIPS_REFINED = True
"""Knot removal does not refit a knot vector the median refinement fitted and found violating
(:func:`refine_by_median` records the written interior knots of each of its violating curves,
``_RegionProblem._refined``): removing the knots a later refinement round added gives that
vector back. The refinement fitted it on the unrounded knots and judged the points at ``tol``,
the guards and the band; removal refits on the written (rounded) knots and asks for the same
and for the between reference: a knot rounding (5e-5 of a parameter of millimetres) apart, the
same question, and the same answer wherever it was measured (bench_fit's 10^5-line raster:
220 such removal trials, qa's programs 27, every one rejected; a 94-point ridge whose
refinement went 0 -> 1 -> 2 interior knots takes one refit less)."""


def remove_knots(prob: _RegionProblem, written: NurbsCurve, max_rounds: int = 16,
                 singles: int = 3, keep: float = PRUNE_KEEP, resume: bool = True):
    """Knot removal after the fit (in the spirit of The NURBS Book A5.8, by refitting):
    remove the least significant interior knots (:func:`knot_significance`) in batches,
    refitting the least squares on the remaining knots, and keep a removal only when the refit
    still keeps every promise (points within ``tol``, the bow and curvature guards, the
    contour band). The first round's batch is a quarter of the knots; a batch that fails is
    halved; a round ends with the first batch that passes; when not even the least
    significant knot can go, the next ``singles`` are tried alone, and the removal ends when
    none can (at most ``max_rounds`` rounds of at most ``log2`` of the knot count +
    ``singles`` refits each).

    A round after the first starts at the last batch that was removed (``resume``; at most a
    quarter of the knots; a knot removed alone does not count), not at a quarter again: once a removal has shrunk to a few knots,
    the larger batches of the next round nearly always fail (84 % of the quarter batches
    failed on bench_fit's 2x10^4-line raster, 80 % of the halved ones), each for a refit.
    Measured with the crease rule of :func:`refine_by_median`: knot-removal refits
    2x10^4-line raster 1314 -> 1115, 10^5-line raster 6339 -> 5172, qa's big1e5 3422 -> 2805;
    control points 1774 -> 1778, 9132 -> 9177 (+0.5 %), compare_methods' golden and
    synthetic paths the same, qa's programs -12 in all (dome_spiral +3 of 180, the eleven
    styles of one pocket -1 each). ``resume=False``: every round starts at a quarter (the
    rule before). A removal must keep the points
    within ``keep * tol`` (default :data:`PRUNE_KEEP`) and, since the points are the design's
    samples and a curve that spends the whole tolerance on them can leave the design by more
    than ``tol`` between them, the curve within ``tol`` of the points' interpolating spline
    between them (:func:`_between_reference`). A knot vector the refinement found violating is
    not refitted (:data:`REMOVE_SKIPS_REFINED`). Returns ``(curve, knots_removed)``."""
    removed = 0
    current = written
    keep_tol = keep * prob.tol
    between = _between_reference(prob)
    # knot vectors refitted and rejected: a later round often proposes one again, and the
    # refinement's violating curves are rejected already (REMOVE_SKIPS_REFINED)
    failed = set(prob._refined or ()) if REMOVE_SKIPS_REFINED else set()
    last = None  # the last batch removed
    for _ in range(max_rounds):
        t, sig = knot_significance(current)
        if t.size == 0:
            break
        order = np.argsort(sig, kind="stable")

        def attempt(drop):
            keep_knot = np.ones(t.size, dtype=bool)
            keep_knot[drop] = False
            knots = t[keep_knot]  # t sorted and distinct: so are these
            key = knots.tobytes()  # t: the written knots, exact; one subset, one key
            if key in failed:  # the same refit and verdict as before
                return None
            ok = None
            try:
                trial = _fit_with_knots(prob, knots)
                ok = prob.quantizer.curve(trial) if prob.quantizer else trial
                if not (_within_between(ok, between, prob.tol)  # the cheapest test first
                        and prob.written_passes(ok, keep_tol)):
                    ok = None
            except SchoenbergWhitneyError:
                pass
            if ok is None:
                failed.add(key)
            return ok

        batch = max(1, t.size // 4)
        if resume and last is not None:
            batch = min(batch, last)
        accepted = False
        while batch >= 1 and not accepted:
            ok = attempt(order[:batch])
            if ok is not None:
                current, removed, accepted, last = ok, removed + batch, True, batch
            batch //= 2
        # the least significant knot is not removable: try the next few on their own
        for j in order[1:1 + singles] if not accepted else ():
            ok = attempt([j])
            if ok is not None:
                current, removed, accepted = ok, removed + 1, True
                break
        if not accepted:
            break
    return current, removed


def _within_between(curve: NurbsCurve, between, tol: float) -> bool:
    """The curve within :data:`BETWEEN_KEEP` ``* tol`` (normal distance) of the reference
    between the points (:func:`_between_reference`; True without one)."""
    if between is None:
        return True
    us, ref, tangent = between
    tck = curve.kernel_tck() if kernels.ENABLED else None
    if tck is not None and 2 <= ref.shape[1] <= kernels.MAX_DIM:  # the same test, compiled
        return kernels.within_between(*tck, np.ascontiguousarray(us, dtype=np.float64),
                                      np.ascontiguousarray(ref, dtype=np.float64),
                                      np.ascontiguousarray(tangent, dtype=np.float64),
                                      BETWEEN_KEEP * tol)
    diff = curve(us) - ref
    diff -= np.einsum("ij,ij->i", diff, tangent)[:, None] * tangent
    return bool(np.linalg.norm(diff, axis=1).max(initial=0.0) <= BETWEEN_KEEP * tol)


def _free_gap_knots(u, interior, bad, excess):
    """New knots at the midpoints of data gaps ``(u[g], u[g+1])`` beside the worst violating
    point of each knot span, never in or next to a gap that holds a knot: every knot interval
    keeps data points strictly inside, which the Schoenberg-Whitney condition needs, and the
    solve stays well conditioned."""
    m = len(u)
    t_all = np.concatenate([[u[0]], interior, [u[-1]]])
    span = np.clip(np.searchsorted(t_all, u[bad], side="right") - 1, 0, len(t_all) - 2)
    order = np.lexsort((-excess[bad], span))
    keep = np.ones(len(order), dtype=bool)
    keep[1:] = span[order][1:] != span[order][:-1]
    worst = bad[order[keep]]
    g = np.arange(m - 1)
    occupied = np.searchsorted(interior, u[1:], side="left") > np.searchsorted(interior, u[:-1], side="right")
    # a gap beside an occupied one is not free either: every knot span keeps two or more data
    # points (knots in consecutive gaps make the least squares a local interpolation with
    # knots at the data, whose errors grow by 2 + sqrt(3) per span)
    free = ~(occupied | np.r_[False, occupied[:-1]] | np.r_[occupied[1:], False])
    free[[0, -1]] = False  # a knot in an end gap leaves the clamped end span without data
    # nearest free gap at or after / at or before each gap
    nxt = np.where(free, g, m)
    nxt = np.minimum.accumulate(nxt[::-1])[::-1]
    prv = np.where(free, g, -1)
    prv = np.maximum.accumulate(prv)
    w_hi = np.clip(worst, 0, m - 2)
    w_lo = np.clip(worst - 1, 0, m - 2)
    after, before = nxt[w_hi], prv[w_lo]
    pick = np.where((after < m) & ((before < 0) | (after - w_hi <= w_lo - before)), after, before)
    pick = pick[(pick >= 0) & (pick < m - 1)]
    pick = np.unique(pick)
    return 0.5 * (u[pick] + u[pick + 1])


def refine_by_worst_point(prob: _RegionProblem, n_initial: int, max_iter: int = 40):
    """The first fitter: uniform initial knots (``n_initial`` spans, in point index), then a knot
    at the midpoint parameter between the worst point of every violating span and its neighbour.
    Returns ``(written_curve, max_error, knots_interior_count, iterations)`` or ``None``."""
    m = len(prob.points)
    n_spans = int(np.clip(n_initial, 1, max(1, (m - 1) // 2)))
    idx = np.unique(np.round(np.linspace(0, m - 1, n_spans + 1)).astype(np.int64))
    interior = 0.5 * (prob.u[idx[1:-1]] + prob.u[np.minimum(idx[1:-1] + 1, m - 1)])
    for it in range(1, max_iter + 1):
        try:
            curve = _fit_with_knots(prob, interior)
        except SchoenbergWhitneyError:
            return None
        written, dist, bow, u_foot = prob.measure(curve)
        excess = dist - prob.tol
        seg_excess = np.maximum(bow, 0.0)
        pt_excess = np.maximum(excess, 0.0)
        pt_excess[:-1] = np.maximum(pt_excess[:-1], seg_excess)
        if not np.any(pt_excess > 0):
            band = prob.contour_violations(written, u_foot)
            if band.size == 0:
                return written, float(dist.max(initial=0.0)), len(interior), it
            pt_excess[band] = prob.tol
        new = _free_gap_knots(prob.u, interior, np.flatnonzero(pt_excess > 0), pt_excess)
        if new.size == 0:
            return None
        interior = np.union1d(interior, new)
        if len(interior) + DEGREE + 1 > m:
            return None
    return None
