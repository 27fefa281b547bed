"""One region's fitting problem: the writer's rounding (:class:`Quantizer`), the pieces a
fit returns (:class:`FitPiece`, :class:`ChainFit`), and the promises a candidate curve is
judged by (:class:`_RegionProblem`: points within ``tol``, bow, curvature, contour band).

Part of the fitter of :mod:`.fit`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kernels, lsq
from .curve import NurbsCurve, curvature_of
from .smoothing import three_point_radius
from .distance import (BAND_SAGITTA, Segments, curve_polyline_deviation, segment_band_bounds,
                       segment_distances)
from .lsq import chord_parameters, clamped_knots, interpolating_spline, lsq_spline, segment_lengths


DEGREE = 3
CONTOUR_ALLOWANCE = 0.010
"""Default contour band beyond ``tol`` (mm): ``contour_tol = tol + CONTOUR_ALLOWANCE``, the
allowance for the chord error the CAM system already put into its polyline."""
PRUNE_KEEP = 1.0
"""Knot removal keeps the cutter points within this fraction of ``tol`` (:func:`remove_knots`)."""
BETWEEN_KEEP = 0.9
"""... and the curve between them within this fraction of ``tol`` of the points' interpolating
spline (normal distance): on the golden example 0.9 keeps the design within 3.3 um (1.0: 5.07 um,
more than the tolerance, for one control point fewer)."""
CONTOUR_RESOLUTION = 5e-4
"""Chord tolerance (mm) of the curve sampling that proves the contour band in the fitter."""
SPLIT_MIN = 4
"""Feature intervals of this many segments or more always split with a cutter point strictly
inside each half; shorter ones split only while the Schoenberg-Whitney condition holds."""


@dataclass(frozen=True)
class Quantizer:
    """How the writer rounds numbers: coordinates to ``decimals`` in units of ``unit_mm`` mm
    (1 for mm programs, 25.4 for inch), knots to ``knot_decimals``.

    The fitter measures its error on the rounded curve, so what is verified is what is written.
    """

    decimals: int = 3
    unit_mm: float = 1.0
    knot_decimals: int = 4

    @property
    def step_mm(self) -> float:
        return 10.0 ** -self.decimals * self.unit_mm

    def coords(self, mm) -> np.ndarray:
        return np.round(np.asarray(mm, dtype=float) / self.unit_mm, self.decimals) * self.unit_mm

    def knots(self, t) -> np.ndarray:
        return np.round(np.asarray(t, dtype=float), self.knot_decimals)

    def curve(self, c: NurbsCurve) -> NurbsCurve:
        rounded = c.__dict__.get("_rounded")  # computed with the refit (_fit_compiled)
        if rounded is not None and (rounded[0] is self or rounded[0] == self):
            return rounded[1]
        if not c.is_rational:  # rounding keeps the knots in order (the constructor checks the domain)
            return NurbsCurve._plain(c.degree, self.knots(c.knots), self.coords(c.control_points))
        return NurbsCurve(c.degree, self.knots(c.knots), self.coords(c.control_points), c.weights)

    def bound(self, ndim: int) -> float:
        """Largest distance rounding can move a point of the curve (partition of unity)."""
        return 0.5 * self.step_mm * np.sqrt(ndim)


@dataclass(frozen=True)
class FitPiece:
    """Points ``start..end`` (inclusive indices into the chain's points) and their curve.

    ``curve`` is ``None`` when the piece stays as the original G01 lines. ``join`` tells how the
    piece meets the previous one: "start" (first piece), "corner" (position only), "smooth"
    (tangent continuous: a length-ratio or size split).
    """

    start: int
    end: int
    curve: NurbsCurve | None
    max_error: float
    join: str = "start"
    stats: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class ChainFit:
    pieces: tuple[FitPiece, ...]

    @property
    def curves(self) -> list[NurbsCurve]:
        return [p.curve for p in self.pieces if p.curve is not None]

    @property
    def max_error(self) -> float:
        return max((p.max_error for p in self.pieces), default=0.0)


# ---------------------------------------------------------------------------------------------
# measurements

def chord_bow_excess(curve: NurbsCurve, points, u_foot, allowance) -> np.ndarray:
    """How far the curve between consecutive cutter points leaves their chord, minus
    ``allowance`` (per segment). The curve is sampled at 1/4, 1/2, 3/4 of the parameter gap."""
    p = np.asarray(points, dtype=float)
    lo, hi = u_foot[:-1], u_foot[1:]
    worst = np.maximum.reduce([segment_distances(curve(lo + f * (hi - lo)), p[:-1], p[1:])
                               for f in (0.25, 0.5, 0.75)])
    return worst - allowance


def _sagitta_allowance(points) -> np.ndarray:
    """Sagitta ``L^2 / (8 R)`` of each chord on the sharper of the two three-point circles
    through it, 0 where the points are collinear."""
    p = np.asarray(points, dtype=float)
    inv_r = 1.0 / three_point_radius(p)
    return segment_lengths(p) ** 2 * np.maximum(inv_r[:-1], inv_r[1:]) / 8.0


# ---------------------------------------------------------------------------------------------
# one region

@dataclass
class _RegionProblem:
    points: np.ndarray            # original cutter points (the promise is about these)
    targets: np.ndarray           # points the least squares sees (preset points moved)
    u: np.ndarray                 # data parameters
    tol: float
    quantizer: Quantizer | None
    interpolate: np.ndarray       # indices the curve passes through exactly
    start_tangent: np.ndarray | None = None
    bow_check: bool = True
    sagitta_cap: float = np.inf
    kappa_allow: float = np.inf   # curvature the curve may reach (hooks beyond it violate)
    contour_tol: float = np.inf   # every curve point within this of the points' polyline
    _allowance: np.ndarray | None = None   # per-segment bow allowance (depends on points only)
    _segments: Segments | None = None
    _chords: tuple | None = None           # chord ends, tiled for the three bow samples
    _between: tuple | None = None          # (_between_reference,) once computed
    _lsq: tuple | None = None              # (fields, _refit_setup) once computed
    _refits: dict | None = None            # compiled refits by knot vector (_fit_compiled)
    _verdicts: dict | None = None          # written_passes by (curve, tol)
    _refined: set | None = None            # written interior knots the refinement found violating

    def _kernel_points(self) -> bool:
        """Whether the compiled kernels take this region's points (float64, 2-7 columns)."""
        p = self.points
        return (p.dtype == np.float64 and p.flags.c_contiguous and p.ndim == 2
                and 2 <= p.shape[1] <= kernels.MAX_DIM and self.u.dtype == np.float64)

    def contour_violations(self, written: NurbsCurve, u_foot) -> np.ndarray:
        """Segments ``i`` (between points ``i`` and ``i + 1``) where part of the written curve
        between the two foot parameters is farther than ``contour_tol`` from the region's
        polyline (an upper bound: the correspondence bound
        :func:`~nurbspost.core.distance.segment_band_bounds` where it proves the band, else
        :func:`curve_polyline_deviation`)."""
        if not np.isfinite(self.contour_tol) or len(self.points) < 2:
            return np.zeros(0, dtype=np.int64)
        # the bound from the points' correspondence (linear, a few evaluations) proves most
        # candidates; only where it does not is the exact bound computed. With the kernels
        # one call decides that bound's verdict (certified bounds, samples where they do
        # not decide) or leaves it to the bound itself
        verdict = kernels.BAND_NUMPY
        if kernels.ENABLED and written.kernel_tck() is not None and self._kernel_points():
            t, cc, p = written.kernel_tck()
            verdict = kernels.band_verdict(t, cc, p, self.points,
                                           np.ascontiguousarray(u_foot, dtype=np.float64),
                                           BAND_SAGITTA, float(self.contour_tol))
            if verdict == kernels.BAND_PASS:
                return np.zeros(0, dtype=np.int64)
        if verdict == kernels.BAND_NUMPY and np.all(
                segment_band_bounds(written, self.points, u_foot) <= self.contour_tol):
            return np.zeros(0, dtype=np.int64)
        if self._segments is None:
            self._segments = Segments([self.points])
        brk = np.maximum.accumulate(np.asarray(u_foot, dtype=float))
        dev = curve_polyline_deviation(written, self._segments, brk,
                                       resolution=CONTOUR_RESOLUTION, floor=self.contour_tol)
        return np.flatnonzero(~(dev <= self.contour_tol))

    def measure(self, curve: NurbsCurve, u=None):
        """(written curve, per-point distance, per-segment bow excess, foot parameters);
        ``u``: the points' parameters on ``curve`` (default: the region's)."""
        written = self.quantizer.curve(curve) if self.quantizer else curve
        dist, u_foot = self.foot_points(written, u)
        return written, dist, self.guards(written, u_foot), u_foot

    def foot_points(self, written: NurbsCurve, u=None):
        """(per-point distance, foot parameters) of the points on the written curve."""
        if kernels.ENABLED and written.kernel_tck() is not None and self._kernel_points():
            t, cc, p = written.kernel_tck()
            return kernels.foot_points(t, cc, p, self.points, self.u if u is None else u,
                                       float(self.tol), 12)
        u_foot = np.clip(self.u if u is None else u, *written.domain)
        dist = np.linalg.norm(written(u_foot) - self.points, axis=1)
        # the distance at the parameter bounds the true distance: points within the tolerance
        # there are proven; the others get Newton's foot point and their true distance
        near = np.flatnonzero(dist > self.tol)
        if near.size:
            u_foot[near], dist[near] = written.project(self.points[near], u0=u_foot[near])
        # a wild trial curve may overflow: whatever is not a finite number is a violation
        return np.where(np.isfinite(dist), dist, np.inf), u_foot

    def guards(self, written: NurbsCurve, u_foot) -> np.ndarray:
        """Per-segment excess of the bow and curvature guards: > 0 a violation (the sampled
        excess, or 1e-12 for a curvature beyond ``kappa_allow``); <= 0 within. Callers read
        a value only where it is positive: with the kernels a segment that certified bounds
        prove within (:mod:`~nurbspost.core.kernels_guards`) gets a value <= 0 other than
        its sampled one, every positive value is the same float."""
        m = len(self.points)
        bow_check = self.bow_check and m > 1
        kappa_check = np.isfinite(self.kappa_allow) and m > 1
        if bow_check and self._allowance is None:
            self._allowance = np.minimum(
                self.tol + np.minimum(_sagitta_allowance(self.points), self.sagitta_cap),
                self.contour_tol)
        if kernels.ENABLED and written.kernel_tck() is not None and self._kernel_points():
            t, cc, p = written.kernel_tck()
            allowance = self._allowance if bow_check else np.zeros(max(0, m - 1))
            u_foot = np.ascontiguousarray(u_foot, dtype=np.float64)
            if m > 1:  # one call: bounds, and sampling where the verdicts need no numpy power
                out, sure, _ = kernels.guards_bound(t, cc, p, self.points, u_foot, bool(bow_check),
                                                    bool(kappa_check), allowance,
                                                    float(self.kappa_allow))
                if sure:
                    return out
            bow, s1, cross2 = kernels.guards_raw(t, cc, p, self.points, u_foot,
                                                 bool(bow_check), bool(kappa_check), allowance)
            with np.errstate(over="ignore", invalid="ignore"):
                s1_15 = s1 ** 1.5  # numpy's power, as curvature_of takes it
            return kernels.guards_finish(bow, s1, cross2, s1_15, bool(kappa_check),
                                         float(self.kappa_allow))
        if bow_check or kappa_check:
            # the bow at 1/4, 1/2, 3/4 of every parameter gap (positions only)
            # (chord_bow_excess), the curvature at its ends and middle (derivatives only)
            lo, hi = u_foot[:-1], u_foot[1:]
            h = hi - lo
            at = {f: lo + f * h for f in ((0.25, 0.5, 0.75, 0.0, 1.0) if kappa_check
                                          else (0.25, 0.5, 0.75))}
            if bow_check:
                c = written(np.concatenate([at[0.25], at[0.5], at[0.75]]))
            if kappa_check:
                uk = np.concatenate([at[0.0], at[0.5], at[1.0]])
                d1, d2 = written(uk, 1), written(uk, 2)
        if bow_check:
            if self._chords is None:
                self._chords = (np.tile(self.points[:-1], (3, 1)), np.tile(self.points[1:], (3, 1)))
            a, b = self._chords
            bow = segment_distances(c[:3 * (m - 1)], a, b).reshape(3, m - 1).max(axis=0) \
                - self._allowance
        else:
            bow = np.zeros(max(0, m - 1))
        if kappa_check:
            kap = curvature_of(d1, d2).reshape(3, m - 1).max(axis=0)  # ends and middle
            bow = np.where(~(kap <= self.kappa_allow), np.maximum(bow, 1e-12), bow)
        return np.where(np.isnan(bow), np.inf, bow)

    def written_passes(self, written: NurbsCurve, tol: float) -> bool:
        """Whether the written curve keeps every promise of the region with the points within
        ``tol``: the checks of :meth:`measure` and :meth:`contour_violations`, cheapest
        verdict first (the same answer as running them all). A curve judged before at the
        same ``tol`` (knot removal and redistribution meet some knot vectors twice, and the
        refits of one knot vector are one object) gets its verdict again."""
        memo = self._verdicts
        if memo is None:
            memo = self._verdicts = {}
        key = (id(written), tol, self.tol, self.bow_check, self.sagitta_cap, self.kappa_allow,
               self.contour_tol, id(self.points))
        seen = memo.get(key)
        if seen is not None and seen[0] is written:
            return seen[1]
        verdict = self._written_passes(written, tol)
        if len(memo) >= _MEMO_SIZE:
            memo.clear()
        memo[key] = (written, verdict)  # the curve kept alive: its id stays its own
        return verdict

    def _written_passes(self, written: NurbsCurve, tol: float) -> bool:
        dist, u_foot = self.foot_points(written)
        if not dist.max(initial=0.0) <= tol:
            return False
        if not self.guards(written, u_foot).max(initial=-1.0) <= 0.0:
            return False
        return self.contour_violations(written, u_foot).size == 0



def _fit_with_knots(prob: _RegionProblem, interior_knots):
    """The least-squares curve of the region on the interior knots (rounded as the writer
    rounds them where the region has a quantizer), by :func:`~nurbspost.core.lsq.lsq_spline`;
    raises :class:`~nurbspost.core.lsq.SchoenbergWhitneyError` where the knots do not fit the
    data. With the kernels, :func:`_fit_compiled` (the same floats)."""
    if kernels.ENABLED and prob.quantizer:
        fit = _fit_compiled(prob, interior_knots)
        if fit is not None:
            return fit
    a, b = prob.u[0], prob.u[-1]
    interior = np.asarray(interior_knots, dtype=float)
    if prob.quantizer:  # the written knots are the fitted knots (domain ends are pre-rounded)
        interior = np.unique(prob.quantizer.knots(interior))
        interior = interior[(interior > a) & (interior < b)]
    t = clamped_knots(interior, a, b, DEGREE)
    return lsq_spline(prob.u, prob.targets, t, DEGREE, interpolate=prob.interpolate,
                      start_tangent=prob.start_tangent)


def _refit_setup(prob: _RegionProblem):
    """What the compiled refits of the region need, once: None where they do not apply,
    else ``(interpolated rows, 10^knot decimals, 10^decimals, unit, start tangent or zeros,
    has a start tangent)``. The kernels take float64 C-contiguous targets of 2 to
    :data:`~nurbspost.core.kernels.MAX_DIM` coordinates on finite, strictly increasing
    parameters, where :func:`~nurbspost.core.lsq.lsq_spline` takes its dense path
    (``lsq._data_matrix``) and rounds by decimals the kernels mirror."""
    q, u, qz, st = prob.targets, prob.u, prob.quantizer, prob.start_tangent
    fields = (id(q), id(u), id(qz), id(st), id(prob.interpolate))
    if prob._lsq is None or prob._lsq[0] != fields:  # (again where a field was replaced)
        prob._refits = None
        m = len(u)
        ok = (isinstance(q, np.ndarray) and q.dtype == np.float64 and q.ndim == 2
              and q.flags.c_contiguous and 2 <= q.shape[1] <= kernels.MAX_DIM and m >= 2
              and q.shape[0] == m and isinstance(u, np.ndarray) and u.dtype == np.float64
              and u.ndim == 1 and u.flags.c_contiguous and bool(np.all(np.isfinite(u)))
              and bool(np.all(np.diff(u) > 0)) and lsq._data_matrix is not None
              and type(qz.decimals) is int and type(qz.knot_decimals) is int
              and 0 <= qz.decimals <= 15 and 0 <= qz.knot_decimals <= 15
              and (st is None or np.asarray(st, dtype=float).size == q.shape[1]))
        idx = np.unique(np.concatenate([[0, m - 1], np.asarray(
            prob.interpolate if prob.interpolate is not None else [], dtype=int)]))
        ok = ok and idx.ndim == 1 and bool(np.all((idx >= 0) & (idx < m)))
        if ok:
            d = q.shape[1]
            tangent = np.zeros(d) if st is None else np.array(st, dtype=np.float64).reshape(d)
            prob._lsq = (fields, (np.ascontiguousarray(idx, dtype=np.int64),
                                  float(10 ** qz.knot_decimals), float(10 ** qz.decimals),
                                  float(qz.unit_mm), tangent, st is not None))
        else:
            prob._lsq = (fields, None)
    return prob._lsq[1]


def _fit_compiled(prob: _RegionProblem, interior_knots) -> NurbsCurve | None:
    """:func:`_fit_with_knots` by the kernels, the same floats: the knot rounding, the KKT
    system (:func:`~nurbspost.core.kernels_lsq.refit_system`), numpy's LAPACK solve as
    ``np.linalg.solve`` calls it, the residual test, end points and the writer's rounding
    (:func:`~nurbspost.core.kernels_lsq.refit_finish`), which is kept with the curve for
    :meth:`Quantizer.curve`. None where the numpy code must decide (refinement, errors)."""
    setup = _refit_setup(prob)
    if setup is None:
        return None
    idx, kf, cf, unit, tangent, has_start = setup
    interior = np.ascontiguousarray(interior_knots, dtype=np.float64)
    if interior.ndim != 1:
        return None
    verdict, t, K, rhs = kernels.refit_system(prob.u, prob.targets, interior, kf, idx,
                                              tangent, has_start, lsq.DENSE_LIMIT)
    if verdict:  # kernels.REFIT_NUMPY
        return None
    memo = prob._refits
    if memo is None:
        memo = prob._refits = {}
    key = t.tobytes()  # the rounded knot vector decides the refit (the region is fixed)
    curve = memo.get(key)
    if curve is not None:
        return curve
    if kernels.GESV:  # numpy's own dgesv from the kernel, then the finish: one call
        verdict, V, H, tq, Vq, Hq, writable = kernels.refit_solve_finish(
            K, rhs, prob.u, prob.targets, t, kf, cf, unit, kernels.GESV)
    else:
        try:
            with np.errstate(invalid="raise", over="ignore", divide="ignore", under="ignore"):
                sol = _solve_gufunc(K, rhs, signature="dd->d")  # np.linalg.solve's call
        except FloatingPointError:  # np.linalg.solve's LinAlgError (a singular matrix)
            raise lsq.SchoenbergWhitneyError(-1, t[0], t[-1]) from None
        verdict, V, H, tq, Vq, Hq, writable = kernels.refit_finish(
            K, rhs, sol, prob.u, prob.targets, t, kf, cf, unit)
    if verdict:
        if verdict == kernels.REFIT_SINGULAR:
            raise lsq.SchoenbergWhitneyError(-1, t[0], t[-1])
        return None
    curve = NurbsCurve._trusted(DEGREE, t, V, H)
    if writable:
        curve.__dict__["_rounded"] = (prob.quantizer, NurbsCurve._trusted(DEGREE, tq, Vq, Hq))
    if len(memo) >= _MEMO_SIZE:
        memo.clear()
    memo[key] = curve
    return curve


_MEMO_SIZE = 256
"""Refits and verdicts a region problem keeps (knot removal and redistribution meet a few
knot vectors twice: 156 of 2687 refits on the 2x10^4-line raster)."""


try:  # the gufunc behind np.linalg.solve (numpy 1.x and 2.x)
    from numpy.linalg import _umath_linalg
    _solve_gufunc = _umath_linalg.solve
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    def _solve_gufunc(K, rhs, signature=None):
        try:
            return np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            raise FloatingPointError("singular") from None


def _fallback(prob: _RegionProblem):
    """Interpolating cubic through every cutter point; None if even that breaks the promise.
    Returns ``(written_curve, parameters)``."""
    u = chord_parameters(prob.points)  # the region's own may be centripetal and uneven
    try:
        curve = interpolating_spline(u, prob.points, DEGREE)
    except (ValueError, np.linalg.LinAlgError):
        return None
    written, dist, bow, u_foot = prob.measure(curve, u)
    if (dist.max(initial=0.0) <= prob.tol and (bow.max(initial=-1.0) <= 0.0)
            and prob.contour_violations(written, u_foot).size == 0):
        return written, u
    return None


def _passes(prob: _RegionProblem, curve: NurbsCurve, tol: float | None = None) -> NurbsCurve | None:
    """The written curve when ``curve`` keeps every promise of the region (points within
    ``tol``, default the region's), else None."""
    written = prob.quantizer.curve(curve) if prob.quantizer else curve
    return written if prob.written_passes(written, prob.tol if tol is None else tol) else None
