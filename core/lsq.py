"""Parameters, knot vectors and (constrained) least-squares B-spline fits.

The factories here return :class:`~nurbspost.core.curve.NurbsCurve` objects with unit weights.
Everything is built on :meth:`scipy.interpolate.BSpline.design_matrix` (sparse) and sparse LU
factorisations, so the cost is linear in the number of points.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline
from scipy.sparse.linalg import splu

from . import kernels
from .curve import NurbsCurve

try:  # the routine behind BSpline.design_matrix: the (m, k + 1) nonzeros and their offsets
    from scipy.interpolate import _dierckx
    _data_matrix = _dierckx.data_matrix
except (ImportError, AttributeError):  # pragma: no cover - other scipy layouts
    _data_matrix = None


DENSE_LIMIT = 120
"""KKT systems up to this size are solved densely (LU), larger ones by sparse LU."""


class SchoenbergWhitneyError(ValueError):
    """The data parameters do not support the knot vector (a least-squares fit is singular)."""

    def __init__(self, span: int, t_lo: float, t_hi: float):
        self.span = span
        super().__init__(
            f"Schoenberg-Whitney condition fails for basis function {span}: no free data "
            f"parameter in its support ({t_lo:.9g}, {t_hi:.9g})")


def segment_lengths(points) -> np.ndarray:
    return np.linalg.norm(np.diff(np.asarray(points, dtype=float), axis=0), axis=1)


def chord_parameters(points, feature_idx=None, exponent: float = 1.0) -> np.ndarray:
    """Parameters of ``points`` on ``[0, L]``, ``L`` the polyline length.

    The parameter increment between consecutive *feature* points is ``(polyline length between
    them) ** exponent`` (exponent 1: chord length; 0.5: the paper's centripetal eqs. 6-8); points
    between two features get parameters proportional to the polyline length. The result is
    rescaled so that the domain is ``[0, L]``: with chord length the parameter is arc length.
    ``feature_idx`` defaults to every point (the classic chord / centripetal parameterisation).

    Examples
    --------
    >>> chord_parameters([[0, 0], [1, 0], [1, 4]])
    array([0., 1., 5.])
    """
    pts = np.asarray(points, dtype=float)
    seg = segment_lengths(pts)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    if not total > 0:
        raise ValueError("points must not all coincide")
    if feature_idx is None and exponent == 1.0:
        return s
    f = np.arange(len(pts)) if feature_idx is None else np.unique(np.asarray(feature_idx))
    if f[0] != 0 or f[-1] != len(pts) - 1:
        raise ValueError(f"feature indices must include 0 and {len(pts) - 1}, got {f[0]}..{f[-1]}")
    df = np.diff(s[f]) ** exponent
    uf = np.concatenate([[0.0], np.cumsum(df)])
    u = np.interp(s, s[f], uf)
    return u * (total / uf[-1])


def clamped_knots(interior, a: float, b: float, degree: int = 3) -> np.ndarray:
    """Clamped knot vector ``[a]*(p+1) + interior + [b]*(p+1)`` (the paper's eq. 9 for p = 3)."""
    interior = np.sort(np.asarray(interior, dtype=float))
    if interior.size and not (a < interior[0] and interior[-1] < b):
        raise ValueError(f"interior knots must lie strictly inside ({a}, {b}), got "
                         f"{interior[0]} .. {interior[-1]}")
    return np.concatenate([np.full(degree + 1, a), interior, np.full(degree + 1, b)])


def check_schoenberg_whitney(u, t, k: int) -> None:
    """Raise :class:`SchoenbergWhitneyError` unless distinct data parameters ``u`` (sorted) can
    be assigned to the basis functions so that ``t[j] < u_j < t[j+k+1]`` (end functions may take
    the end parameters). Vectorised greedy assignment."""
    u = np.asarray(u, dtype=float)
    t = np.asarray(t, dtype=float)
    n = len(t) - k - 1
    if kernels.ENABLED and u.ndim == 1 and t.ndim == 1:  # the same assignment, compiled
        jj = kernels.schoenberg_whitney(u, t, int(k))
        if jj == n:
            raise SchoenbergWhitneyError(n - 1, t[n - 1], t[-1])
        if jj >= 0:
            raise SchoenbergWhitneyError(jj, t[jj], t[jj + k + 1])
        return
    if len(u) < n:
        raise SchoenbergWhitneyError(n - 1, t[n - 1], t[-1])
    # first data index usable for basis j: u > t[j] (u >= t[0] for j = 0)
    first = np.searchsorted(u, t[:n], side="right")
    first[0] = 0
    j = np.arange(n)
    assign = j + np.maximum.accumulate(first - j)
    bad = assign >= len(u)
    ok_hi = np.zeros(n, dtype=bool)
    inside = ~bad
    upper = t[j + k + 1]
    ok_hi[inside] = (u[assign[inside]] < upper[inside]) | ((j[inside] == n - 1) & (u[assign[inside]] <= upper[inside]))
    fail = np.flatnonzero(bad | ~ok_hi)
    if fail.size:
        jj = int(fail[0])
        raise SchoenbergWhitneyError(jj, t[jj], t[jj + k + 1])


def lsq_spline(u, points, t, k: int = 3, *, interpolate=None, start_tangent=None,
               end_tangent=None, check: bool = True) -> NurbsCurve:
    """Least-squares B-spline through ``points`` at parameters ``u`` with equality constraints.

    Minimises ``sum |C(u_i) - Q_i|^2`` subject to ``C(u_j) = Q_j`` for every index ``j`` in
    ``interpolate`` (the first and last point are always interpolated) and, when given, to the
    end derivatives ``C'(u_0) = start_tangent`` and ``C'(u_m) = end_tangent``. The equality-
    constrained problem is solved through its KKT system

        [[B^T B, C^T], [C, 0]] [V; lambda] = [B^T Q; D]

    by one sparse LU factorisation (shared by all coordinates), never by inverting ``B^T B``.

    Parameters
    ----------
    u : (m,) increasing parameters
    points : (m, ndim)
    t : knot vector, clamped
    interpolate : indices of points to pass through exactly
    start_tangent, end_tangent : (ndim,) derivative vectors, optional

    Examples
    --------
    >>> import numpy as np
    >>> u = np.linspace(0, 1, 20)
    >>> q = np.c_[u, u**2]
    >>> c = lsq_spline(u, q, clamped_knots([0.5], 0, 1))
    >>> bool(np.allclose(c(u), q))
    True
    """
    u = np.asarray(u, dtype=float)
    q = np.asarray(points, dtype=float)
    t = np.asarray(t, dtype=float)
    m, d = q.shape
    n = len(t) - k - 1
    if u.shape != (m,):
        raise ValueError(f"u has shape {u.shape}, points {q.shape}")
    if np.any(np.diff(u) <= 0):
        i = int(np.argmax(np.diff(u) <= 0))
        raise ValueError(f"parameters must increase: u[{i}]={u[i]!r} >= u[{i + 1}]={u[i + 1]!r}")
    if check:
        check_schoenberg_whitney(u, t, k)
    idx = np.unique(np.concatenate([[0, m - 1], np.asarray(interpolate if interpolate is not None else [], dtype=int)]))
    n_tan = (start_tangent is not None) + (end_tangent is not None)
    if _data_matrix is not None and n + len(idx) + n_tan <= DENSE_LIMIT:
        return _lsq_dense(u, q, t, k, idx, start_tangent, end_tangent)
    B = BSpline.design_matrix(u, t, k)
    rows = [B[idx]]
    rhs = [q[idx]]
    if start_tangent is not None or end_tangent is not None:
        for tan, at, sl in ((start_tangent, 0, slice(0, 2)), (end_tangent, -1, slice(n - 2, n))):
            if tan is None:
                continue
            # derivative at a clamped end depends on the two end control points only
            if at == 0:
                c = k / (t[k + 1] - t[1])
                row = sp.csr_matrix(([-c, c], ([0, 0], [0, 1])), shape=(1, n))
            else:
                c = k / (t[n + k - 1] - t[n - 1])
                row = sp.csr_matrix(([-c, c], ([0, 0], [n - 2, n - 1])), shape=(1, n))
            rows.append(row)
            rhs.append(np.asarray(tan, dtype=float).reshape(1, d))
    C = sp.vstack(rows).tocsr()
    D = np.vstack(rhs)
    kc = C.shape[0]
    if n + kc <= DENSE_LIMIT:  # small systems: dense LU is cheaper than sparse bookkeeping
        Bd = B.toarray()
        Cd = C.toarray()
        K = np.zeros((n + kc, n + kc))
        K[:n, :n] = Bd.T @ Bd
        K[:n, n:] = Cd.T
        K[n:, :n] = Cd
        sol = _solve_refined(K, np.vstack([Bd.T @ q, D]), t)
    else:
        N = (B.T @ B).tocsc()
        K = sp.bmat([[N, C.T], [C, None]], format="csc")
        try:
            sol = splu(K, permc_spec="COLAMD").solve(np.vstack([B.T @ q, D]))
        except RuntimeError as exc:  # exactly singular
            raise SchoenbergWhitneyError(-1, t[0], t[-1]) from exc
    V = _exact_ends(sol[:n], u, q, t, k)
    if not np.all(np.isfinite(V)):
        raise SchoenbergWhitneyError(-1, t[0], t[-1])
    return NurbsCurve(k, t, V)


def _solve_refined(K, rhs, t) -> np.ndarray:
    """``K^-1 rhs``, with one step of iterative refinement where the residual shows the solve
    lost accuracy: the KKT matrix holds the normal matrix ``B^T B`` (its condition squared),
    and a region of 1000 points on a dozen control points lost 0.16 um of its interpolated
    end. The residual is formed without BLAS (``einsum``), since on small systems a threaded
    BLAS call costs more than the arithmetic when the other core is busy."""
    try:
        sol = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError as exc:
        raise SchoenbergWhitneyError(-1, t[0], t[-1]) from exc
    if not np.all(np.isfinite(sol)):
        raise SchoenbergWhitneyError(-1, t[0], t[-1])
    r = np.abs(rhs - np.einsum("ij,jk->ik", K, sol)).max()
    if r > 1e-12 * max(1.0, float(np.abs(rhs).max())):
        with np.errstate(all="ignore"):
            refined = sol + np.linalg.solve(K, rhs - np.einsum("ij,jk->ik", K, sol))
            r2 = np.abs(rhs - np.einsum("ij,jk->ik", K, refined)).max()
        if np.isfinite(r2) and r2 < r:     # kept only where it helps (not near singular)
            sol = refined
    return sol


def _exact_ends(V, u, q, t, k) -> np.ndarray:
    """The control points with the end ones set to the end points where the knots are clamped
    at the end parameters (there ``C(u_0) = V_0`` and ``C(u_m) = V_n``): the constraint the
    solve meets only to rounding, made exact, so consecutive pieces share their end point
    and a curve starts exactly where the previous block ended."""
    if t[0] == t[k] == u[0]:
        V[0] = q[0]
    if t[-1] == t[-k - 1] == u[-1]:
        V[-1] = q[-1]
    return V


def _lsq_dense(u, q, t, k, idx, start_tangent, end_tangent) -> NurbsCurve:
    """The small KKT systems of :func:`lsq_spline`, dense: the normal matrix ``B^T B`` and
    ``B^T Q`` gathered from the ``k + 1`` nonzeros of each row of ``B`` (banded, no dense
    ``B``, no BLAS call on a tiny matrix), one LU solve."""
    m, d = q.shape
    n = len(t) - k - 1
    if kernels.ENABLED and k == 3:  # the same sums in one compiled pass (kernels.lsq_kkt)
        none = np.zeros(d)
        K, rhs = kernels.lsq_kkt(
            np.ascontiguousarray(u, dtype=np.float64), np.ascontiguousarray(q, dtype=np.float64),
            np.ascontiguousarray(t, dtype=np.float64), int(k), np.asarray(idx, dtype=np.int64),
            none if start_tangent is None else np.asarray(start_tangent, dtype=float).reshape(d),
            start_tangent is not None,
            none if end_tangent is None else np.asarray(end_tangent, dtype=float).reshape(d),
            end_tangent is not None)
        V = _exact_ends(_solve_refined(K, rhs, t)[:n], u, q, t, k)
        if not np.all(np.isfinite(V)):
            raise SchoenbergWhitneyError(-1, t[0], t[-1])
        return NurbsCurve._plain(k, t, V)
    data, off, _ = _data_matrix(u, t, k, np.ones(m), False)
    cols = off[:, None] + np.arange(k + 1)
    pair = (cols[:, :, None] * n + cols[:, None, :]).ravel()
    N = np.bincount(pair, weights=(data[:, :, None] * data[:, None, :]).ravel(),
                    minlength=n * n).reshape(n, n)
    flat = cols.ravel()
    btq = np.empty((n, d))
    for j in range(d):
        btq[:, j] = np.bincount(flat, weights=(data * q[:, j:j + 1]).ravel(), minlength=n)
    kc = len(idx) + (start_tangent is not None) + (end_tangent is not None)
    K = np.zeros((n + kc, n + kc))
    K[:n, :n] = N
    r = np.arange(len(idx))
    K[n + r[:, None], cols[idx]] = data[idx]
    rhs = np.zeros((n + kc, d))
    rhs[:n] = btq
    rhs[n:n + len(idx)] = q[idx]
    row = n + len(idx)
    if start_tangent is not None:  # a clamped end's derivative: its two end control points
        c = k / (t[k + 1] - t[1])
        K[row, 0], K[row, 1] = -c, c
        rhs[row] = np.asarray(start_tangent, dtype=float).reshape(d)
        row += 1
    if end_tangent is not None:
        c = k / (t[n + k - 1] - t[n - 1])
        K[row, n - 2], K[row, n - 1] = -c, c
        rhs[row] = np.asarray(end_tangent, dtype=float).reshape(d)
    K[:n, n:] = K[n:, :n].T
    V = _exact_ends(_solve_refined(K, rhs, t)[:n], u, q, t, k)
    if not np.all(np.isfinite(V)):
        raise SchoenbergWhitneyError(-1, t[0], t[-1])
    return NurbsCurve._plain(k, t, V)  # t clamped by the caller's knots, V finite


def interpolating_spline(u, points, k: int = 3) -> NurbsCurve:
    """Cubic spline through every point (clamped, not-a-knot style knots by averaging):
    scipy's ``make_interp_spline``. For a cubic through finite points on strictly increasing
    parameters, its own steps are taken directly (the not-a-knot knots, the banded
    collocation matrix, LAPACK's ``gbsv``: the same floats, without its argument handling,
    ~100 -> ~40 us); anything else, or a singular system, goes through it."""
    u = np.asarray(u, dtype=float)
    q = np.asarray(points, dtype=float)
    k = min(k, len(u) - 1)
    fast = _interp_cubic(u, q) if k == 3 else None
    if fast is not None:
        return NurbsCurve._plain(3, *fast)
    from scipy.interpolate import make_interp_spline

    spl = make_interp_spline(u, q, k=k)
    return NurbsCurve(k, spl.t, spl.c)


def _interp_cubic(u, q):
    """``(t, c)`` of ``make_interp_spline(u, q, k=3)`` by its own steps, or None where that
    function must decide (its checks, errors, other layouts)."""
    if _SCIPY_INTERP is None or u.ndim != 1 or q.ndim != 2 or q.shape[0] != u.size or u.size < 4:
        return None
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(q)) and np.all(u[1:] > u[:-1])):
        return None
    not_a_knot, coloc, gbsv = _SCIPY_INTERP
    t = not_a_knot(u, 3)
    nt = t.size - 4
    if nt != u.size:
        return None
    ab = np.zeros((10, nt), dtype=np.float64, order="F")
    coloc(u, t, 3, ab.T, 0)
    rhs = np.empty((nt, q.shape[1]), dtype=np.float64)
    rhs[:] = q
    _, _, c, info = gbsv(3, 3, ab, rhs, overwrite_ab=True, overwrite_b=True)
    if info != 0 or not np.all(np.isfinite(c)):
        return None
    return t, np.ascontiguousarray(c)


def _scipy_interp():
    """scipy's steps of ``make_interp_spline`` (private names: None where they moved)."""
    try:
        from scipy.interpolate import _dierckx
        from scipy.interpolate._bsplines import _not_a_knot
        from scipy.linalg import get_lapack_funcs

        gbsv, = get_lapack_funcs(("gbsv",), (np.zeros((2, 2)), np.zeros((2, 2))))
        return _not_a_knot, _dierckx._coloc, gbsv
    except (ImportError, AttributeError):  # pragma: no cover - another scipy layout
        return None


_SCIPY_INTERP = _scipy_interp()
