"""Immutable NURBS curve objects.

A :class:`NurbsCurve` holds degree, knots, control points ``(n, ndim)`` and weights ``(n,)``.
Evaluation goes through :class:`scipy.interpolate.BSpline` on homogeneous coordinates, so the
rational case costs one extra division.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline

from . import kernels

try:  # the routine behind BSpline.__call__, without its per-call wrapping (same numbers)
    from scipy.interpolate import _dierckx
    _evaluate_spline = _dierckx.evaluate_spline
except (ImportError, AttributeError):  # pragma: no cover - other scipy layouts
    _evaluate_spline = None


def curvature_of(d1, d2) -> np.ndarray:
    """Curvature ``|C' x C''| / |C'|^3`` from first and second derivatives ``(..., ndim)``
    (any dimension, via the Gram form); 0 where ``C' = 0``."""
    s1 = np.einsum("...i,...i->...", d1, d1)
    s2 = np.einsum("...i,...i->...", d2, d2)
    s12 = np.einsum("...i,...i->...", d1, d2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # a wild trial curve can overflow here; its nan/inf curvature then fails the checks
        cross2 = np.maximum(s1 * s2 - s12 * s12, 0.0)
        k = np.sqrt(cross2) / s1 ** 1.5
    return np.where(s1 > 0, k, 0.0)


_UNIT_WEIGHTS: dict = {}


def _frozen(a, dtype=float):
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


def _span_steps(t: np.ndarray, need: np.ndarray) -> np.ndarray:
    """``np.concatenate([np.linspace(t[i], t[i + 1], need[i] + 1)[:-1] for i ...])`` without
    the loop: the same floats (``j * step + t[i]``, ``step = (t[i + 1] - t[i]) / need[i]``, as
    linspace computes them)."""
    lo = t[:-1]
    step = (t[1:] - lo) / need
    if np.any(step == 0):                  # linspace's special case for denormal steps
        return np.concatenate([np.linspace(t[i], t[i + 1], need[i] + 1)[:-1]
                               for i in range(len(need))])
    span = np.repeat(np.arange(len(need)), need)
    first = np.cumsum(need) - need
    j = (np.arange(len(span)) - first[span]).astype(float)
    return j * step[span] + lo[span]


@dataclass(frozen=True, eq=False)
class NurbsCurve:
    """A NURBS curve ``C(u) = sum w_i N_i(u) P_i / sum w_i N_i(u)``.

    Parameters
    ----------
    degree : int
        Polynomial degree ``p`` (order ``p + 1``).
    knots : array_like, shape (n + p + 1,)
        Non-decreasing knot vector.
    control_points : array_like, shape (n, ndim)
        Control points.
    weights : array_like, shape (n,), optional
        Positive weights; all ones (a plain B-spline) when omitted.

    Examples
    --------
    >>> import numpy as np
    >>> c = NurbsCurve(1, [0, 0, 1, 1], [[0.0, 0.0], [2.0, 0.0]])
    >>> c(0.5)
    array([1., 0.])
    """

    degree: int
    knots: np.ndarray
    control_points: np.ndarray
    weights: np.ndarray = None
    _spline: BSpline = field(init=False, repr=False, compare=False)
    _rational: bool = field(init=False, repr=False, compare=False)
    _tck: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        p = int(self.degree)
        t = _frozen(self.knots)
        c = _frozen(self.control_points)
        if c.ndim == 1:
            c = _frozen(c[:, None])
        n = c.shape[0]
        plain = self.weights is None  # a plain B-spline: unit weights, nothing to check
        w = np.ones(n) if plain else _frozen(self.weights)
        if plain:
            w.setflags(write=False)
        if p < 1:
            raise ValueError(f"degree must be >= 1, got {p}")
        if t.ndim != 1 or t.size != n + p + 1:
            raise ValueError(
                f"need n + p + 1 = {n + p + 1} knots for {n} control points of degree {p}, "
                f"got {t.size}")
        if np.any(np.diff(t) < 0):
            i = int(np.argmax(np.diff(t) < 0))
            raise ValueError(f"knots must be non-decreasing: knot[{i}]={t[i]} > knot[{i+1}]={t[i+1]}")
        if not t[p] < t[n]:
            raise ValueError(f"empty domain: knot[{p}]={t[p]} == knot[{n}]={t[n]}")
        if not plain and w.shape != (n,):
            raise ValueError(f"weights must have shape ({n},), got {w.shape}")
        if not plain and np.any(~(w > 0)):
            i = int(np.argmax(~(w > 0)))
            raise ValueError(f"weights must be positive: weight[{i}]={w[i]}")
        if not np.all(np.isfinite(c)) or not np.all(np.isfinite(t)):
            raise ValueError("knots and control points must be finite")
        object.__setattr__(self, "degree", p)
        object.__setattr__(self, "knots", t)
        object.__setattr__(self, "control_points", c)
        object.__setattr__(self, "weights", w)
        homogeneous = np.empty((n, c.shape[1] + 1))
        homogeneous[:, :-1] = c if plain else c * w[:, None]
        homogeneous[:, -1] = w
        object.__setattr__(self, "_spline", None)  # built on first use (fallback path only)
        object.__setattr__(self, "_tck", (np.ascontiguousarray(t, dtype=np.float64), homogeneous, p))
        object.__setattr__(self, "_rational", False if plain else bool(np.any(w != 1.0)))

    @classmethod
    def _plain(cls, degree: int, knots: np.ndarray, control_points: np.ndarray) -> "NurbsCurve":
        """A plain B-spline from arrays already known valid (a clamped non-decreasing knot
        vector of the right length, finite ``(n, ndim)`` control points): the fitter's
        least-squares results, without the checks of the constructor. Same object."""
        self = object.__new__(cls)
        t = np.array(knots, dtype=np.float64)
        c = np.array(control_points, dtype=np.float64)
        n = c.shape[0]
        if t.size != n + degree + 1 or np.any(t[1:] < t[:-1]) or not t[degree] < t[n]:
            return cls(degree, t, c)  # not what was promised: the constructor says why
        w = np.ones(n)
        homogeneous = np.empty((n, c.shape[1] + 1))
        homogeneous[:, :-1] = c
        homogeneous[:, -1] = 1.0
        for a in (t, c, w):
            a.setflags(write=False)
        for name, value in (("degree", int(degree)), ("knots", t), ("control_points", c),
                            ("weights", w), ("_spline", None), ("_tck", (t, homogeneous, int(degree))),
                            ("_rational", False)):
            object.__setattr__(self, name, value)
        return self

    @classmethod
    def _trusted(cls, degree: int, knots: np.ndarray, control_points: np.ndarray,
                 homogeneous: np.ndarray) -> "NurbsCurve":
        """A plain B-spline from fresh arrays the caller built and owns (the compiled
        refits of :mod:`.fit_problem`): float64 knots, clamped, non-decreasing, of the right
        length, with a domain; finite ``(n, ndim)`` control points and ``homogeneous`` their
        ``[V | 1]``. Nothing is checked or copied (:meth:`_plain` checks); the arrays are
        made read-only. Same object as the constructor's."""
        self = object.__new__(cls)
        n = control_points.shape[0]
        w = _UNIT_WEIGHTS.get(n)
        if w is None:  # read-only unit weights, shared by the curves of n control points
            w = np.ones(n)
            w.setflags(write=False)
            if n <= 4096:
                _UNIT_WEIGHTS[n] = w
        knots.setflags(write=False)
        control_points.setflags(write=False)
        self.__dict__.update(degree=int(degree), knots=knots, control_points=control_points,
                             weights=w, _spline=None, _tck=(knots, homogeneous, int(degree)),
                             _rational=False)
        return self

    # -- basic properties -------------------------------------------------------------------
    @property
    def ndim(self) -> int:
        return self.control_points.shape[1]

    @property
    def order(self) -> int:
        return self.degree + 1

    @property
    def n_control(self) -> int:
        return self.control_points.shape[0]

    @property
    def domain(self) -> tuple[float, float]:
        p = self.degree
        return float(self.knots[p]), float(self.knots[-p - 1])

    @property
    def is_rational(self) -> bool:
        return self._rational

    @property
    def start(self) -> np.ndarray:
        return self(self.domain[0])

    @property
    def end(self) -> np.ndarray:
        return self(self.domain[1])

    def kernel_tck(self):
        """``(knots, homogeneous coefficients (n, ndim + 1), degree)`` of a plain cubic for the
        compiled kernels (:mod:`.kernels`: cubic, non-rational), else None."""
        return None if self._rational or self.degree != 3 else self._tck

    # -- evaluation ---------------------------------------------------------------------------
    def _clip(self, u):
        p = self.degree
        t = self.knots
        return np.minimum(np.maximum(np.asarray(u, dtype=float), t[p]), t[-p - 1])

    def derivatives(self, u, order: int = 2) -> list[np.ndarray]:
        """Return ``[C(u), C'(u), ..., C^(order)(u)]``, each shaped ``u.shape + (ndim,)``.

        Parameters outside the domain are clamped to it.
        """
        u = self._clip(u)
        d = self.ndim
        if _evaluate_spline is not None:
            t, cc, p = self._tck
            x = np.ascontiguousarray(u.ravel(), dtype=np.float64)
            shape = u.shape + (cc.shape[1],)
            h = [_evaluate_spline(t, cc, p, x, k, False).reshape(shape) for k in range(order + 1)]
        else:
            if self._spline is None:
                t, cc, p = self._tck
                object.__setattr__(self, "_spline", BSpline(t, cc, p, extrapolate=False))
            h = [self._spline(u, nu=k) for k in range(order + 1)]
        if not self.is_rational:
            return [hk[..., :d] for hk in h]
        # Leibniz rule on A(u) = w(u) C(u): C^(k) = (A^(k) - sum_{j=1..k} binom(k,j) w^(j) C^(k-j)) / w
        from math import comb

        w = [hk[..., d:] for hk in h]
        out = []
        for k in range(order + 1):
            v = h[k][..., :d].copy()
            for j in range(1, k + 1):
                v -= comb(k, j) * w[j] * out[k - j]
            out.append(v / w[0])
        return out

    def _derivatives012(self, u):
        """``C, C', C''`` at parameters ``u`` (1-D, within the domain), each ``(m, ndim)``."""
        if _evaluate_spline is None or self._rational:
            return self.derivatives(u, 2)
        t, cc, p = self._tck
        x = np.ascontiguousarray(u, dtype=np.float64)
        d = cc.shape[1] - 1
        return [_evaluate_spline(t, cc, p, x, k, False)[:, :d] for k in range(3)]

    def __call__(self, u, nu: int = 0) -> np.ndarray:
        if _evaluate_spline is not None and not self._rational:  # only the derivative asked for
            u = self._clip(u)
            t, cc, p = self._tck
            x = np.ascontiguousarray(u.ravel(), dtype=np.float64)
            return _evaluate_spline(t, cc, p, x, nu, False)[:, :-1].reshape(u.shape + (cc.shape[1] - 1,))
        return self.derivatives(u, nu)[nu]

    def curvature(self, u) -> np.ndarray:
        """Curvature ``|C' x C''| / |C'|^3`` at ``u`` (any dimension, via the Gram form)."""
        tck = self.kernel_tck() if kernels.ENABLED else None
        if tck is not None and 2 <= self.ndim <= kernels.MAX_DIM:
            # the Gram parts from C', C'' in one compiled pass, then curvature_of's power
            u = np.asarray(u, dtype=float)
            t, cc, _ = tck
            s1, cross2 = kernels.curvature_parts(t, cc, np.ascontiguousarray(u.ravel()),
                                                 self.ndim)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                k = np.sqrt(cross2) / s1 ** 1.5
            return np.where(s1 > 0, k, 0.0).reshape(u.shape)
        _, d1, d2 = self.derivatives(u, 2)
        return curvature_of(d1, d2)

    def sample(self, n: int) -> np.ndarray:
        """``n`` points at equal parameter steps over the domain."""
        a, b = self.domain
        return self(np.linspace(a, b, int(n)))

    def sample_by_chord(self, chord_tol: float, max_points: int = 1_000_000) -> tuple[np.ndarray, np.ndarray]:
        """Parameters and points of a polyline within about ``chord_tol`` of the curve.

        Each knot span is cut into as many equal parameter steps as its sagitta bound
        ``L^2 kappa_max / 8 <= chord_tol`` requires, estimated on a pilot sampling.
        Returns ``(u, points)``.
        """
        a, b = self.domain
        t = np.unique(self.knots[(self.knots >= a) & (self.knots <= b)])
        pilot = 16
        uu = (t[:-1, None] + (t[1:] - t[:-1])[:, None] * np.linspace(0, 1, pilot + 1)[None, :])
        pts = self(uu)
        seg = np.linalg.norm(np.diff(pts, axis=1), axis=2).sum(axis=1)  # span length
        kap = self.curvature(uu).max(axis=1)
        # steps per span so that (seg / k)^2 * kappa / 8 <= tol
        need = np.ceil(seg * np.sqrt(np.maximum(kap, 1e-300) / (8.0 * chord_tol))).astype(np.int64)
        need = np.clip(need, 1, max(1, max_points // max(1, len(seg))))
        u = np.concatenate([_span_steps(t, need), np.array([b])])
        return u, self(u)

    def length(self, n: int | None = None) -> float:
        """Arc length by Gauss-Legendre quadrature, 8 nodes per knot span."""
        a, b = self.domain
        t = np.unique(self.knots[(self.knots >= a) & (self.knots <= b)])
        x, w = np.polynomial.legendre.leggauss(8 if n is None else n)
        lo, hi = t[:-1, None], t[1:, None]
        u = 0.5 * (hi - lo) * x[None, :] + 0.5 * (hi + lo)
        speed = np.linalg.norm(self(u, 1), axis=-1)
        return float((0.5 * (hi - lo) * w[None, :] * speed).sum())

    # -- distance -----------------------------------------------------------------------------
    def project(self, points, u0=None, iterations: int = 12) -> tuple[np.ndarray, np.ndarray]:
        """Foot points of ``points`` on the curve by Newton iterations.

        Minimises ``|C(u) - P|`` from the start parameters ``u0`` (by default from each of the
        four nearest samples of a dense sampling, keeping the best), with Newton steps on ``f(u) = C'(u).(C(u) - P)`` clamped to the
        domain and damped so the distance never grows. The result is a local minimum, so the
        distance returned is an upper bound of the true distance and never understates it.

        Returns
        -------
        u : ndarray, shape (m,)
        distance : ndarray, shape (m,)
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        a, b = self.domain
        if u0 is None:  # several seeds per point: keep the nearest foot point found
            seeds = self._seed(pts)
            best_u, best_d = self.project(pts, seeds[:, 0], iterations)
            for j in range(1, seeds.shape[1]):
                uj, dj = self.project(pts, seeds[:, j], iterations)
                closer = dj < best_d
                best_u[closer], best_d[closer] = uj[closer], dj[closer]
            return best_u, best_d
        u = self._clip(np.broadcast_to(np.asarray(u0, dtype=float), pts.shape[:1]).copy())
        if (kernels.ENABLED and self.kernel_tck() is not None and pts.size
                and 2 <= pts.shape[1] <= kernels.MAX_DIM):  # the same steps, compiled
            t, cc, p = self._tck
            u, dist2 = kernels.newton(t, cc, p, np.ascontiguousarray(pts, dtype=np.float64),
                                      u, int(iterations))
            return u, np.sqrt(dist2)
        return self._project_numpy(pts, u, iterations)

    def _project_numpy(self, pts, u, iterations):
        """:meth:`project` from clipped start parameters ``u``, vectorised (without numba)."""
        a, b = self.domain
        c, d1, d2 = self._derivatives012(u)
        r = c - pts
        dist2 = np.einsum("ij,ij->i", r, r)
        eps = 1e-12 * max(1.0, b - a)
        # the points still moving, in compact arrays (global indices ``act``)
        act = np.arange(len(u))
        ua, pa, ra, d1a, d2a, da = u.copy(), pts, r, d1, d2, dist2.copy()
        for _ in range(iterations):
            f = np.einsum("ij,ij->i", d1a, ra)
            speed2 = np.einsum("ij,ij->i", d1a, d1a)
            fp = np.einsum("ij,ij->i", d2a, ra) + speed2
            fp = np.where(fp > 1e-300, fp, speed2 + 1e-300)  # Gauss-Newton where not convex
            step = f / fp
            moving = np.abs(step) > eps
            if not moving.all():
                act, step = act[moving], step[moving]
                ua, pa, ra, d1a, d2a, da = (ua[moving], pa[moving], ra[moving], d1a[moving],
                                            d2a[moving], da[moving])
            if act.size == 0:
                break
            pending, pstep = np.arange(act.size), step
            done = np.zeros(act.size, dtype=bool)
            # the full step for every point; where it does not bring the point closer, the
            # half and the quarter step in one evaluation (the first that does is taken)
            un = np.clip(ua - pstep, a, b)
            cn, d1n, d2n = self._derivatives012(un)
            rn = cn - pa
            dn = np.einsum("ij,ij->i", rn, rn)
            ok = dn <= da
            # a step the domain clips to nothing leaves the point where it is: no later
            # iteration would move it either (same state, same step), so it is done
            done |= ok & (un == ua)
            if ok.all():
                ua, ra, d1a, d2a, da = un, rn, d1n, d2n, dn
                u[act], dist2[act] = un, dn
                pending = pending[:0]
            else:
                sel = pending[ok]
                ua[sel], ra[sel], d1a[sel], d2a[sel], da[sel] = (
                    un[ok], rn[ok], d1n[ok], d2n[ok], dn[ok])
                u[act[sel]], dist2[act[sel]] = un[ok], dn[ok]
                pending, pstep = pending[~ok], pstep[~ok]
                k = pending.size
                un = np.clip(np.concatenate([ua[pending] - 0.5 * pstep, ua[pending] - 0.25 * pstep]),
                             a, b)
                cn, d1n, d2n = self._derivatives012(un)
                rn = cn - np.concatenate([pa[pending], pa[pending]])
                dn = np.einsum("ij,ij->i", rn, rn)
                ok2 = dn <= np.concatenate([da[pending], da[pending]])
                half, quarter = ok2[:k], ok2[k:] & ~ok2[:k]
                take = np.flatnonzero(half)
                take = np.concatenate([take, k + np.flatnonzero(quarter)])
                sel = np.concatenate([pending[half], pending[quarter]])
                done[sel[un[take] == ua[sel]]] = True
                ua[sel], ra[sel], d1a[sel], d2a[sel], da[sel] = (
                    un[take], rn[take], d1n[take], d2n[take], dn[take])
                u[act[sel]], dist2[act[sel]] = un[take], dn[take]
                pending = pending[~(half | quarter)]
            if pending.size:  # where no damped step helps, the point sits at its local minimum
                done[pending] = True
            if done.any():
                keep = ~done
                act = act[keep]
                ua, pa, ra, d1a, d2a, da = ua[keep], pa[keep], ra[keep], d1a[keep], d2a[keep], da[keep]
                if act.size == 0:
                    break
        return u, np.sqrt(dist2)

    def _seed(self, pts, k: int = 4):
        """Start parameters for :meth:`project`: the ``k`` nearest of a sampling dense enough
        that no part of the curve is missed (chord error 1e-3 of the curve's size), so that a
        curve passing near itself does not pull a point to the wrong branch. Shape (m, k)."""
        from scipy.spatial import cKDTree

        a, b = self.domain
        size = float(np.ptp(self.control_points, axis=0).max()) or 1.0
        us, samples = self.sample_by_chord(1e-3 * size, max_points=200_000)
        n_min = max(64, 16 * self.n_control)
        if len(us) < n_min:
            us = np.linspace(a, b, n_min)
            samples = self(us)
        kk = min(k, len(us))
        _, idx = cKDTree(samples).query(pts, k=kk)
        return us[np.asarray(idx).reshape(len(pts), kk)]

    def deviation(self, points, u0=None) -> np.ndarray:
        """True distance of each point to the curve (see :meth:`project`)."""
        return self.project(points, u0)[1]

    # -- transforms ---------------------------------------------------------------------------
    def reparametrized(self, a: float, b: float) -> "NurbsCurve":
        """The same curve with its domain mapped linearly onto ``[a, b]``."""
        u0, u1 = self.domain
        t = a + (self.knots - u0) * ((b - a) / (u1 - u0))
        return NurbsCurve(self.degree, t, self.control_points, self.weights)

    def with_knots(self, knots) -> "NurbsCurve":
        return NurbsCurve(self.degree, knots, self.control_points, self.weights)

    def __repr__(self):
        return (f"NurbsCurve(degree={self.degree}, n_control={self.n_control}, ndim={self.ndim}, "
                f"domain={self.domain}, rational={self.is_rational})")
