"""Where a given number of knots go, and the fitter's redistribution step: de Boor
equidistribution of ``|C''''|^(1/4)``, curvature placements, anchoring at feature points, and
:func:`redistribute_knots` (after knot removal: fewer knots, placed anew, each trial judged by
the promises of :class:`.fit_problem._RegionProblem`).

Part of the fitter of :mod:`.fit` (split from :mod:`.knots`, which holds the refinement and
knot removal)."""

from __future__ import annotations

import numpy as np

from .curve import NurbsCurve
from .fit_problem import PRUNE_KEEP, _RegionProblem, _fit_with_knots
from .knots import _between_reference, _interior_knots, _within_between
from .lsq import SchoenbergWhitneyError


REDISTRIBUTE_TRIES = 3
"""Equidistributions tried per knot count in :func:`redistribute_knots`."""
REDISTRIBUTE_ITERATE = 2.0
"""An equidistribution is re-estimated from a failed trial (:func:`redistribute_knots`) only
when that trial stayed within this many times the between allowance of the reference."""
REDISTRIBUTE_NEAR = 8.0
"""The free placement of :func:`redistribute_knots` (no knot kept at the feature points) is
tried only when one of the anchored trials at that count stayed within this many times the
between allowance of the reference, and the curvature placements (:data:`CURVATURE_POWERS`)
only when one of the de Boor trials (anchored or free) did: the placements move the same
``k - 1`` knots, which corrects a curve that came near, not a count too small."""
REDISTRIBUTE_MIN_KNOTS = 3
"""Redistribution starts from this many interior knots or more (:func:`redistribute_knots`):
from two to one (and one to none) it is the refinement's and knot removal's own question
again: the refinement failed at the median's one knot, removal at each of the two subsets.
Measured (bench_fit's rasters, compare_methods' paths, the corpus, qa's programs): 277 such
trials (68 from one knot, 209 from two) won twice, one control point on each raster;
the 10^5-line raster's 187 94-point ridge regions (two interior knots) take 5 refits instead
of 10."""
REDISTRIBUTE_TV = 1.2
"""A redistributed curve's total curvature variation may exceed that of the curve knot removal
left by at most this factor (the paper's aim is a smooth curvature, not only few knots)."""


def equidistributed_knots(curve: NurbsCurve, n_interior: int, floor: float = 0.05) -> np.ndarray:
    """``n_interior`` knots on ``curve``'s domain that equidistribute ``|C''''|^(1/4)`` as the
    cubic ``curve`` estimates it (de Boor's NEWNOT, *A Practical Guide to Splines*, ch. XII):
    the fourth derivative at an interior knot is the jump of the third derivative over the mean
    of the two spans, a span takes the mean of its two ends (the one at a domain end), and the
    density is floored at ``floor`` times its mean so that no stretch goes without knots. The
    error of a cubic spline on a span of length ``h`` is about ``h^4 |f''''|``: spans of equal
    ``h |f''''|^(1/4)`` spend it evenly. Empty for ``n_interior <= 0`` and for a curve without
    interior knots (no estimate).

    Examples
    --------
    >>> from nurbspost.core.lsq import interpolating_spline
    >>> s = np.linspace(0.0, 1.0, 41)
    >>> c = interpolating_spline(s, np.c_[s, s ** 6], 3)
    >>> # f'''' = 360 x^2: the integral of x^(1/2) puts the knots at (j / 5)^(2/3)
    >>> k = equidistributed_knots(c, 4)
    >>> bool(np.abs(k - (np.arange(1, 5) / 5) ** (2 / 3)).max() < 0.01)
    True
    """
    a, b = curve.domain
    t = _interior_knots(curve)
    if n_interior <= 0 or t.size == 0:
        return np.zeros(0)
    edges = np.concatenate([[a], t, [b]])
    h = edges[1:] - edges[:-1]
    d3 = curve(0.5 * (edges[:-1] + edges[1:]), 3)
    step = d3[1:] - d3[:-1]
    at_knot = np.sqrt(np.add.reduce(step * step, axis=1)) / (0.5 * (h[:-1] + h[1:]))
    per_span = 0.5 * (np.concatenate([at_knot[:1], at_knot]) + np.concatenate([at_knot, at_knot[-1:]]))
    q = per_span ** 0.25
    q = np.maximum(q, floor * max(float(q.mean()), 1e-300))
    cum = np.concatenate([[0.0], np.cumsum(q * h)])
    return np.interp(np.linspace(0.0, cum[-1], n_interior + 2)[1:-1], cum, edges)


CURVATURE_POWERS = (0.75, 0.8)
"""Exponents ``p`` of the curvature placements :func:`redistribute_knots` tries last
(:func:`curvature_knots`): ``3/4`` is ``|C''''|^(1/4)`` of an arc (``|d^4C/ds^4| = k^3``); the
larger one leans the knots toward the tight bends and leaves longer spans where the curve is
flat, where a least-squares fit otherwise follows the points' rounding (the ellipse's 23
control points need it). ``0.9`` won nowhere on bench/compare_methods.py --quick and the
2x10^4-line raster, for another refit per region."""


def _curvature_samples(curve: NurbsCurve, per_span: int = 20):
    """``(u, k)``: the curvature of ``curve`` at ``per_span`` parameters per knot span (from
    each span's start) and at the domain's end."""
    a, b = curve.domain
    e = np.unique(curve.knots)
    e = e[(e >= a) & (e <= b)]
    steps = np.arange(per_span) / per_span
    u = np.concatenate([(e[:-1, None] + steps * np.diff(e)[:, None]).ravel(), e[-1:]])
    return u, curve.curvature(u)


def curvature_knots(curve: NurbsCurve, n_interior: int, power: float, per_span: int = 20,
                    floor: float = 0.05, samples=None) -> np.ndarray:
    """``n_interior`` knots on ``curve``'s domain that equidistribute ``k^power``, ``k`` the
    curvature of ``curve`` sampled ``per_span`` times per knot span (trapezoidal integral in the
    curve's parameter), floored at ``floor`` times its mean so that no straight stretch goes
    without knots. Unlike :func:`equidistributed_knots`, whose fourth-derivative estimate comes
    from third-derivative jumps at the current knots (and so inherits their irregularity), the
    curvature is a smooth density on any smooth curve: with the chord-length parameter of the
    fitter, ``power = 3/4`` is the arc-length rule ``|d^4C/ds^4|^(1/4) = k^(3/4)`` of a curve of
    slowly varying curvature. Empty for ``n_interior <= 0``. ``samples``: the
    :func:`_curvature_samples` of ``curve`` at ``per_span``, when the caller has them.

    Examples
    --------
    >>> from nurbspost.core.lsq import interpolating_spline
    >>> s = np.linspace(0.0, np.pi, 61)
    >>> circle = interpolating_spline(10 * s, 10 * np.c_[np.cos(s), np.sin(s)], 3)
    >>> k = curvature_knots(circle, 4, 0.75)   # constant curvature: equal spans
    >>> bool(np.abs(np.diff(np.r_[0.0, k, 10 * np.pi]) - 2 * np.pi).max() < 0.05)
    True
    """
    if n_interior <= 0:
        return np.zeros(0)
    u, k = _curvature_samples(curve, per_span) if samples is None else samples
    q = np.maximum(k, 0.0) ** power
    q = np.maximum(q, floor * max(float(q.mean()), 1e-300))
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(u))])
    return np.interp(np.linspace(0.0, cum[-1], n_interior + 2)[1:-1], cum, u)


def curvature_shape(curve: NurbsCurve, per_span: int = 20, ripple: float = 1e-3):
    """``(total variation, extrema)`` of the curvature ``k`` sampled ``per_span`` times per knot
    span: ``sum |dk|`` and the number of interior extrema of ``k`` with a hysteresis of
    ``ripple`` times its maximum (an extremum counts once ``k`` has moved away from it by more:
    the zig-zag rule of bench/compare_methods.py, on the strict extrema of the samples)."""
    e = np.unique(curve.knots)
    e = e[(e >= curve.domain[0]) & (e <= curve.domain[1])]
    steps = np.arange(per_span) / per_span
    u = np.concatenate([(e[:-1, None] + steps * np.diff(e)[:, None]).ravel(), e[-1:]])
    k = curve.curvature(u)
    dk = np.diff(k)
    tv = float(np.abs(dk).sum())
    delta = ripple * float(k.max(initial=0.0))
    moving = np.flatnonzero(dk != 0.0)
    if moving.size < 2:
        return tv, 0
    sign = np.sign(dk[moving])
    turns = moving[1:][sign[1:] != sign[:-1]]          # samples where k turns
    values = np.concatenate([[k[0]], k[turns], [k[-1]]]).tolist()
    count, anchor, cand, direction = 0, values[0], values[0], 0
    for v in values[1:]:                                # few: one per strict extremum
        if direction == 0:
            if abs(v - anchor) > delta:
                direction, cand = (1 if v > anchor else -1), v
        elif (v - cand) * direction > 0:
            cand = v
        elif (cand - v) * direction > delta:
            count, direction, cand = count + 1, -direction, v
    return tv, count


def anchored(knots: np.ndarray, anchors) -> np.ndarray:
    """``knots`` with the knot nearest to each anchor moved onto it (sorted, duplicates
    merged): equidistributed knots that keep a knot at every feature point."""
    t = np.array(knots, dtype=float)
    for a in np.asarray(anchors, dtype=float):
        if t.size:
            t[np.argmin(np.abs(t - a))] = a
    return np.unique(t)


def redistribute_knots(prob: _RegionProblem, written: NurbsCurve, *, anchors=(),
                       keep: float = PRUNE_KEEP, tries: int = REDISTRIBUTE_TRIES,
                       tv_factor: float = REDISTRIBUTE_TV,
                       min_knots: int = REDISTRIBUTE_MIN_KNOTS):
    """After :func:`remove_knots`: fewer knots by *moving* them. Knot removal only deletes
    knots where the fit put them (feature points, medians of violating intervals); once no
    single one can go, the curve may still hold with one knot fewer placed elsewhere. The
    ``k`` interior knots are replaced by ``k - 1`` knots that equidistribute the curve's own
    ``|C''''|^(1/4)`` (:func:`equidistributed_knots`), first with a knot kept at every feature
    point (``anchors``: their parameters, :func:`anchored`; features hold the curvature shape),
    then freely; a refit is kept when it keeps every promise knot removal keeps (points within
    ``keep * tol``, the bow and curvature guards, the contour band, the curve within
    :data:`BETWEEN_KEEP` ``* tol`` of the points' interpolating spline between them) and does
    not trade the curvature shape for it (:func:`curvature_shape` of ``written``): no more
    curvature extrema (hysteresis 1e-3 of the max curvature) and at most ``tv_factor`` times the
    total variation. A refit that fails is the next estimate, up to ``tries`` per placement,
    but only while it stays within :data:`REDISTRIBUTE_ITERATE` times the between allowance
    of the reference: the estimate corrects knots that are nearly right; from a trial that far
    off (its ``k - 1`` knots cannot follow the curve), the next one was never the winner in
    what was measured (2x10^4- and 10^5-line rasters of bench_fit, bench/compare_methods.py
    --quick: the same knots and control points bit for bit, the wins came from trials within
    1.8x of it; of qa's 71 programs one curve of powermill.nc takes other knots for the same
    count), and 28 % of the redistribution refits go.
    When neither wins, the knots are placed by the curve's own curvature instead
    (:func:`curvature_knots` with each of :data:`CURVATURE_POWERS`), judged the same way. The
    next count is tried while one is won.

    Trials that stay far from the reference say the count is out of reach, not the placement:
    the free placement is tried only when an anchored trial stayed within
    :data:`REDISTRIBUTE_NEAR` (8) times the between allowance, the curvature placements only
    when a de Boor trial did (a trial the Schoenberg-Whitney condition refuses is far).
    Measured on the judging set (bench_fit's 2x10^4- and 10^5-line rasters,
    bench/compare_methods.py --quick's golden and synthetic paths, the corpus, qa's s3/s4/s5
    programs): the same knots and control points bit for bit, redistribution refits 10^5-line
    raster 1756 -> 1453, qa's programs 3242 -> 2977. Tighter gates lost curves that won: with
    3 for the free placement (6 for the curvature) a 161-point region of bench_fit's
    10^6-line raster kept 13 control points instead of 12 (its anchored trial 5-8x off, the
    free one nearer, the curvature placement the winner); with 2, one more on qa's
    powermill.nc.

    Measured (bench/compare_methods.py --quick, 5 um, chord-error sampled at 10 um): helix
    0.156 -> 0.134 control points per point, clothoid 0.179 -> 0.139 (FITPACK ``splprep`` tuned
    to the same tolerance: 0.170, 0.219), ellipse 25 -> 23 control points (splprep 23); the
    golden example and the wave cubic keep theirs. On the ellipse the de Boor placements stop
    at 24: at 23 they hold every tolerance (2.7-3.4 um) but ripple the curvature (7 extrema
    instead of the design's 3, ripples of 0.1 % of the max curvature); ``k^0.75`` ripples too,
    ``k^0.8`` keeps 3 extrema at 2.8 um; no placement tried holds 22. Cost: at most
    ``2 tries + len(CURVATURE_POWERS)`` refits per count tried, each a least-squares solve and
    the checks of :func:`_passes` (the curvature placements only at the last count, where the
    others failed); both placements start from the same first estimate (computed once), and
    the curvature shape of ``written`` is computed only once a trial needs it. A curve of
    fewer than ``min_knots`` interior knots (:data:`REDISTRIBUTE_MIN_KNOTS`) is returned as
    it is.
    Returns ``(curve, knots_removed)``."""
    between = _between_reference(prob)
    shape0 = []  # curvature_shape(written), computed when a trial first needs it
    keep_tol = keep * prob.tol
    anchors = np.asarray(anchors, dtype=float)
    current, removed = written, 0
    while True:
        k = int(_interior_knots(current).size)
        if k < max(1, min_knots):
            break
        won = None

        def judge(knots):
            try:
                trial = _fit_with_knots(prob, knots)
            except SchoenbergWhitneyError:
                return None, None, None
            ok = prob.quantizer.curve(trial) if prob.quantizer else trial
            # the cheapest test first (one evaluation); the same verdict as _passes and then it
            if _within_between(ok, between, prob.tol) and prob.written_passes(ok, keep_tol):
                if not shape0:
                    shape0.extend(curvature_shape(written))
                tv, extrema = curvature_shape(ok)
                if tv <= tv_factor * shape0[0] and extrema <= shape0[1]:
                    return trial, ok, ok
            return trial, None, ok

        first = equidistributed_knots(current, k - 1)  # both placements start from it
        near = False  # a de Boor trial came within REDISTRIBUTE_NEAR allowances
        for anchor in ((True, False) if anchors.size else (False,)):
            if not anchor and anchors.size and not near:
                break  # every anchored trial far off: the count, not the placement, is wrong
            source = current
            for i in range(tries):
                knots = first if source is current else equidistributed_knots(source, k - 1)
                trial, won, written_trial = judge(anchored(knots, anchors) if anchor else knots)
                if won is None and written_trial is not None and not near:
                    near = _within_between(written_trial, between, REDISTRIBUTE_NEAR * prob.tol)
                if trial is None or won is not None:
                    break
                # iterate only from a trial that came near: one that leaves the between
                # reference by more than REDISTRIBUTE_ITERATE times its allowance has its k - 1
                # knots misplaced by more than the estimate corrects (never won when measured)
                if i + 1 < tries and not _within_between(written_trial, between,
                                                         REDISTRIBUTE_ITERATE * prob.tol):
                    break
                source = trial
            if won is not None:
                break
        if won is None and near:
            samples = _curvature_samples(current)  # one sampling for every power
            for power in CURVATURE_POWERS:
                _, won, _ = judge(curvature_knots(current, k - 1, power, samples=samples))
                if won is not None:
                    break
        if won is None:
            break
        current, removed = won, removed + 1
    return current, removed
