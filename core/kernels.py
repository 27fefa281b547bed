"""Compiled inner loops of the fitter (numba), bit for bit the numpy code they replace.

The fitter judges ~20 candidate curves per region, and each judgement is a few dozen small
numpy calls on ~170 points, so its cost is per-call overhead, not arithmetic. The kernels
here do one judgement step in one call: spline evaluation (scipy's de Boor recursion, the
same operations in the same order as ``scipy.interpolate._dierckx.evaluate_spline``), the
damped Newton foot points of :meth:`~nurbspost.core.curve.NurbsCurve.project`, ...

The kernels take cubic splines (the fitter's degree; callers keep numpy for other degrees)
and points of 2 to :data:`MAX_DIM` coordinates. Every kernel performs the same
floating-point operations in the same order as the numpy
code beside it (no fast-math, no reassociation: sums run left to right as numpy's do for
the short rows involved), so the fitter takes the same decisions and writes the same bytes
with or without numba; ``tests/test_kernels.py`` compares both paths bit for bit.

numba is optional (``pip install nurbspost[fast]``): without it, or with the environment
variable ``NURBSPOST_JIT=0``, :data:`ENABLED` is False and callers keep their numpy code.
Compiled code is cached on disk (``cache=True``), so only the first run after an install
pays the compilation.
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np

ENABLED = (os.environ.get("NURBSPOST_JIT", "1") != "0"
           and importlib.util.find_spec("numba") is not None)
"""Whether the callers use the kernels (numba installed and not switched off). numba is
imported, and the kernels compiled or loaded from its cache, at the first call of a kernel,
so commands that never fit or project pay nothing for it."""

_INLINE = set()


class _Lazy:
    """A kernel before numba is imported: the first call of any kernel turns every one of
    them into a numba dispatcher (:func:`_build`) and then runs it."""

    def __init__(self, f):
        self.py_func = f
        self.__name__ = f.__name__
        self.__doc__ = f.__doc__

    def __call__(self, *args):
        _build()
        return globals()[self.__name__](*args)


def _build():
    global ENABLED
    g = globals()
    lazy = [name for name, v in g.items() if isinstance(v, _Lazy)]
    try:
        import numba
    except ImportError:  # pragma: no cover - find_spec saw it, the import failed
        ENABLED = False
        for name in lazy:
            g[name] = g[name].py_func
        return
    for name in lazy:
        g[name] = numba.njit(cache=True, nogil=True, error_model="numpy",
                             inline="always" if name in _INLINE else "never")(g[name].py_func)


def _jit(f):
    return _Lazy(f)


def _inline(f):
    """A small helper that calls others, inlined into its callers by numba: a call that
    LLVM does not inline passes (and reference-counts) every array argument, which costs
    more than the arithmetic of one point."""
    _INLINE.add(f.__name__)
    return _Lazy(f)


@_jit
def _find_interval(t, k, x, prev):
    """scipy's ``_find_interval``: ``l`` with ``t[l] <= x < t[l + 1]`` (``n - 1`` at the right
    end), -1 outside ``[t[k], t[n]]`` or for nan."""
    n = t.size - k - 1
    if x != x or x < t[k] or x > t[n]:
        return -1
    lo = prev if (k < prev and prev < n) else k
    while x < t[lo] and lo != k:
        lo -= 1
    lo += 1
    while x >= t[lo] and lo != n:
        lo += 1
    return lo - 1


@_jit
def _de_boor(t, x, k, ell, m, h):
    """scipy's ``_deBoor_D``: the ``k + 1`` nonzero values of the ``m``-th derivative of the
    B-splines at ``x`` in ``h[:k + 1]``."""
    h[0] = 1.0
    for j in range(1, k - m + 1):
        saved = 0.0
        for n in range(1, j + 1):
            xb = t[ell + n]
            xa = t[ell + n - j]
            if xb == xa:
                h[n - 1] = saved
                saved = 0.0
                continue
            w = h[n - 1] / (xb - xa)
            h[n - 1] = saved + w * (xb - x)
            saved = w * (x - xa)
        h[j] = saved
    for j in range(k - m + 1, k + 1):
        saved = 0.0
        for n in range(1, j + 1):
            xb = t[ell + n]
            xa = t[ell + n - j]
            if xb == xa:
                h[n - 1] = saved
                saved = 0.0
                continue
            w = j * h[n - 1] / (xb - xa)
            h[n - 1] = saved - w
            saved = w
        h[j] = saved


@_jit
def _std(hp, saved, xb, xa, x):
    """One term of a standard de Boor level (``_deBoor_D``): ``(h[n - 1], saved)``."""
    if xb == xa:
        return saved, 0.0
    w = hp / (xb - xa)
    return saved + w * (xb - x), w * (x - xa)


@_jit
def _der(hp, saved, xb, xa, j):
    """One term of a derivative level of ``_deBoor_D``: ``(h[n - 1], saved)``."""
    if xb == xa:
        return saved, 0.0
    w = j * hp / (xb - xa)
    return saved - w, w


@_jit
def _cubic_levels(t, ell, x):
    """The cubic B-splines at ``x`` and their first and second derivatives: ``_deBoor_D``
    for k = 3 and m = 0, 1, 2 unrolled, sharing the levels the three have in common (the
    same operations). Returns 12 values: m = 0 (4), m = 1 (4), m = 2 (4)."""
    a0, s = _std(1.0, 0.0, t[ell + 1], t[ell], x)
    a1 = s
    # m = 2: levels 2 and 3 are derivative levels
    e0, s = _der(a0, 0.0, t[ell + 1], t[ell - 1], 2)
    e1, s = _der(a1, s, t[ell + 2], t[ell], 2)
    e2 = s
    f0, s = _der(e0, 0.0, t[ell + 1], t[ell - 2], 3)
    f1, s = _der(e1, s, t[ell + 2], t[ell - 1], 3)
    f2, s = _der(e2, s, t[ell + 3], t[ell], 3)
    f3 = s
    # level 2 standard (m = 0 and 1)
    b0, s = _std(a0, 0.0, t[ell + 1], t[ell - 1], x)
    b1, s = _std(a1, s, t[ell + 2], t[ell], x)
    b2 = s
    # m = 1: level 3 derivative
    d0, s = _der(b0, 0.0, t[ell + 1], t[ell - 2], 3)
    d1, s = _der(b1, s, t[ell + 2], t[ell - 1], 3)
    d2, s = _der(b2, s, t[ell + 3], t[ell], 3)
    d3 = s
    # m = 0: level 3 standard
    c0, s = _std(b0, 0.0, t[ell + 1], t[ell - 2], x)
    c1, s = _std(b1, s, t[ell + 2], t[ell - 1], x)
    c2, s = _std(b2, s, t[ell + 3], t[ell], x)
    c3 = s
    return c0, c1, c2, c3, d0, d1, d2, d3, f0, f1, f2, f3


@_jit
def _cubic0(t, ell, x):
    """``_deBoor_D`` for k = 3, m = 0, unrolled (the same operations)."""
    a0, s = _std(1.0, 0.0, t[ell + 1], t[ell], x)
    a1 = s
    b0, s = _std(a0, 0.0, t[ell + 1], t[ell - 1], x)
    b1, s = _std(a1, s, t[ell + 2], t[ell], x)
    b2 = s
    c0, s = _std(b0, 0.0, t[ell + 1], t[ell - 2], x)
    c1, s = _std(b1, s, t[ell + 2], t[ell - 1], x)
    c2, s = _std(b2, s, t[ell + 3], t[ell], x)
    return c0, c1, c2, s


@_jit
def _basis0(t, k, x, ell, h):
    """The 4 cubic B-splines at ``x`` into ``h`` (``_deBoor_D`` with k = 3, m = 0)."""
    h[0], h[1], h[2], h[3] = _cubic0(t, ell, x)


@_jit
def _combine4(c, o, d, w0, w1, w2, w3, out, row):
    """``out[row, j] = sum_a c[o + a, j] w_a`` summed as scipy does (left to right from 0)."""
    for j in range(d):
        s = 0.0
        s = s + c[o, j] * w0
        s = s + c[o + 1, j] * w1
        s = s + c[o + 2, j] * w2
        s = s + c[o + 3, j] * w3
        out[row, j] = s


@_jit
def _eval_point(t, c, k, x, nu, d, ell, h, out, row):
    """``out[row, :d]`` = derivative ``nu`` of the spline at ``x`` (interval ``ell``); nan
    outside the domain, as scipy without extrapolation."""
    if ell < 0:
        for j in range(d):
            out[row, j] = np.nan
        return
    if k == 3 and nu == 0:
        w0, w1, w2, w3 = _cubic0(t, ell, x)
        _combine4(c, ell - 3, d, w0, w1, w2, w3, out, row)
        return
    _de_boor(t, x, k, ell, nu, h)
    for j in range(d):
        s = 0.0
        for a in range(k + 1):
            s = s + c[ell + a - k, j] * h[a]
        out[row, j] = s


@_jit
def evaluate(t, c, k, x, nu, d):
    """``(m, d)``: derivative ``nu`` at the parameters ``x`` of the spline with knots ``t`` and
    coefficients ``c`` (its first ``d`` columns): ``evaluate_spline(t, c, k, x, nu)[:, :d]``."""
    out = np.empty((x.size, d))
    h = np.empty(2 * k + 2)
    ell = k
    for i in range(x.size):
        ell2 = _find_interval(t, k, x[i], ell)
        if ell2 >= 0:
            ell = ell2
        _eval_point(t, c, k, x[i], nu, d, ell2, h, out, i)
    return out


MAX_DIM = 7
"""The kernels take points of 2 to this many coordinates: numpy's ``einsum("ij,ij->i")``
sums rows that short in two lanes (even and odd columns, each left to right, then the two),
and the kernels' dot products do the same."""


@_jit
def _dot(buf, i, k, d):
    """``einsum("ij,ij->i")`` of rows ``i`` and ``k`` of ``buf``, in einsum's order (two
    lanes: even and odd columns, each left to right, then their sum; :data:`MAX_DIM`)."""
    s0 = 0.0
    s1 = 0.0
    for j in range(0, d, 2):
        s0 = s0 + buf[i, j] * buf[k, j]
    for j in range(1, d, 2):
        s1 = s1 + buf[i, j] * buf[k, j]
    return s0 + s1


@_inline
def _pos(t, c, x, ell, d, out, row):
    """``out[row, :d]``: the cubic at ``x`` in interval ``ell`` (>= 0)."""
    w0, w1, w2, w3 = _cubic0(t, ell, x)
    _combine4(c, ell - 3, d, w0, w1, w2, w3, out, row)


@_jit
def _segdist(pc, row, pts, i, d):
    """:func:`~nurbspost.core.distance.segment_distances` of ``pc[row]`` to the segment
    ``pts[i] -> pts[i + 1]`` (the same operations: einsum dot products, clip, norm)."""
    ll0 = 0.0
    ll1 = 0.0
    pa0 = 0.0
    pa1 = 0.0
    for j in range(d):
        ab = pts[i + 1, j] - pts[i, j]
        if j % 2 == 0:
            ll0 = ll0 + ab * ab
            pa0 = pa0 + (pc[row, j] - pts[i, j]) * ab
        else:
            ll1 = ll1 + ab * ab
            pa1 = pa1 + (pc[row, j] - pts[i, j]) * ab
    ll = ll0 + ll1
    s = (pa0 + pa1) / (ll if ll > 0 else 1.0)
    if s == s:
        s = min(max(s, 0.0), 1.0)
    acc = 0.0
    for j in range(d):
        e = pc[row, j] - (pts[i, j] + s * (pts[i + 1, j] - pts[i, j]))
        acc = e * e if j == 0 else acc + e * e
    return np.sqrt(acc)


@_jit
def _norm_diff(buf, row, pts, i, d):
    """``np.linalg.norm(buf[row] - pts[i])`` (left to right)."""
    acc = 0.0
    for j in range(d):
        e = buf[row, j] - pts[i, j]
        acc = e * e if j == 0 else acc + e * e
    return np.sqrt(acc)


# rows of the scratch buffer of the Newton iteration
_C0, _C1, _C2, _N0, _N1, _N2, _R, _RN = 0, 1, 2, 3, 4, 5, 6, 7


@_jit
def _newton_point(t, c, pts, i, ui, iterations, a, b, eps, d, buf, hint):
    """:meth:`NurbsCurve.project` of point ``pts[i]`` from ``ui`` (in the domain), as the
    vectorised code steps it: Newton on ``C'.(C - P)`` (Gauss-Newton where not convex),
    taken when it does not increase the distance, else the half, else the quarter step; the
    point stops when its step is at most ``eps``, when the step taken leaves it where it
    was, when no damped step helps, or after ``iterations`` steps.
    Returns ``(u, dist2, hint)``."""
    ell = _find_interval(t, 3, ui, hint)
    if ell < 0:
        return ui, np.nan, hint
    hint = ell
    bb = _cubic_levels(t, ell, ui)
    _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], buf, _C0)
    _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, _C1)
    _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, _C2)
    for j in range(d):
        buf[_R, j] = buf[_C0, j] - pts[i, j]
    di = _dot(buf, _R, _R, d)
    for _ in range(iterations):
        f = _dot(buf, _C1, _R, d)
        speed2 = _dot(buf, _C1, _C1, d)
        fp = _dot(buf, _C2, _R, d) + speed2
        if not fp > 1e-300:
            fp = speed2 + 1e-300
        step = f / fp
        if not abs(step) > eps:
            break
        done = True
        for q in range(3):
            un = ui - step if q == 0 else ui - (0.5, 0.25)[q - 1] * step
            un = min(max(un, a), b) if un == un else un
            ell = _find_interval(t, 3, un, hint)
            if ell < 0:  # nan: no step helps
                continue
            hint = ell
            bb = _cubic_levels(t, ell, un)
            _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], buf, _N0)
            for j in range(d):
                buf[_RN, j] = buf[_N0, j] - pts[i, j]
            dn = _dot(buf, _RN, _RN, d)
            if dn <= di:
                _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, _C1)
                _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, _C2)
                for j in range(d):
                    buf[_C0, j] = buf[_N0, j]
                    buf[_R, j] = buf[_RN, j]
                done = un == ui
                ui = un
                di = dn
                break
        if done:
            break
    return ui, di, hint


@_jit
def newton(t, c, k, pts, u0, iterations):
    """:meth:`NurbsCurve.project` from start parameters ``u0`` (clipped to the domain) of
    a cubic, point by point (:func:`_newton_point`): ``(u, dist2)``."""
    m, d = pts.shape
    a = t[3]
    b = t[t.size - 4]
    eps = 1e-12 * max(1.0, b - a)
    u = u0.copy()
    dist2 = np.empty(m)
    buf = np.empty((8, d))
    hint = 3
    for i in range(m):
        u[i], dist2[i], hint = _newton_point(t, c, pts, i, u[i], iterations, a, b, eps, d,
                                             buf, hint)
    return u, dist2


@_jit
def foot_points(t, c, k, pts, u, tol, iterations):
    """:meth:`_RegionProblem.foot_points` on a plain cubic: the distance of each point to
    the curve at its parameter ``u`` (clipped to the domain), and for the points farther
    than ``tol`` Newton's foot point and its distance; not finite -> inf.
    Returns ``(dist, u_foot)``."""
    m, d = pts.shape
    a = t[3]
    b = t[t.size - 4]
    eps = 1e-12 * max(1.0, b - a)
    uf = np.empty(m)
    dist = np.empty(m)
    buf = np.empty((8, d))
    hint = 3
    for i in range(m):
        x = u[i]
        x = min(max(x, a), b) if x == x else x
        ell = _find_interval(t, 3, x, hint)
        if ell >= 0:
            hint = ell
            _pos(t, c, x, ell, d, buf, _C0)
            di = _norm_diff(buf, _C0, pts, i, d)
        else:
            di = np.nan
        if di > tol:
            x, d2, hint = _newton_point(t, c, pts, i, x, iterations, a, b, eps, d, buf, hint)
            di = np.sqrt(d2)
        uf[i] = x
        dist[i] = di if np.isfinite(di) else np.inf
    return dist, uf


@_jit
def _maximum(x, y):
    """``np.maximum`` of two floats (nan propagates)."""
    if x != x:
        return x
    if y != y:
        return y
    return x if x >= y else y


@_inline
def _d12_into(t, c, x, ell, d, buf, r1, r2):
    """First and second derivative of the cubic at ``x`` (interval ``ell`` >= 0) into rows
    ``r1, r2`` of ``buf``."""
    bb = _cubic_levels(t, ell, x)
    _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, r1)
    _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, r2)


@_inline
def _s1_cross2(buf, r1, r2, d):
    """``|C'|^2`` and ``max(|C'|^2 |C''|^2 - (C'.C'')^2, 0)`` as :func:`curvature_of`
    (before its power ``s1 ** 1.5``)."""
    a1 = _dot(buf, r1, r1, d)
    a2 = _dot(buf, r2, r2, d)
    a12 = _dot(buf, r1, r2, d)
    return a1, _maximum(a1 * a2 - a12 * a12, 0.0)


@_jit
def guards_raw(t, c, k, pts, uf, bow_check, kappa_check, allowance):
    """The parts of :meth:`_RegionProblem.guards` before numpy's ``s1 ** 1.5``: per segment
    the bow at 1/4, 1/2, 3/4 of its parameter gap minus ``allowance`` (the largest of the
    three), and at 0, 1/2, 1 of the gap ``s1 = |C'|^2`` and ``max(s1 |C''|^2 - (C'.C'')^2,
    0)``, each ``(3 (m - 1),)`` in the order of the fractions (a cubic; nan parameters give
    nan). Returns ``(bow, s1, cross2)``."""
    m, d = pts.shape
    ns = m - 1
    lo_d = t[3]
    hi_d = t[t.size - 4]
    bow = np.zeros(ns)
    s1 = np.zeros(3 * ns)
    cross2 = np.zeros(3 * ns)
    buf = np.empty((3, d))
    hint = 3
    for i in range(ns):
        lo = uf[i]
        gap = uf[i + 1] - lo
        if bow_check:
            worst = 0.0
            for q in range(3):
                x = lo + (0.25 if q == 0 else (0.5 if q == 1 else 0.75)) * gap
                x = min(max(x, lo_d), hi_d) if x == x else x
                ell = _find_interval(t, 3, x, hint)
                if ell >= 0:
                    hint = ell
                    _pos(t, c, x, ell, d, buf, 0)
                    dq = _segdist(buf, 0, pts, i, d)
                else:
                    dq = np.nan
                worst = dq if q == 0 else _maximum(worst, dq)
            bow[i] = worst - allowance[i]
        if kappa_check:
            for q in range(3):
                x = lo + (0.0 if q == 0 else (0.5 if q == 1 else 1.0)) * gap
                x = min(max(x, lo_d), hi_d) if x == x else x
                ell = _find_interval(t, 3, x, hint)
                if ell >= 0:
                    hint = ell
                    _d12_into(t, c, x, ell, d, buf, 1, 2)
                    s1[q * ns + i], cross2[q * ns + i] = _s1_cross2(buf, 1, 2, d)
                else:
                    s1[q * ns + i] = np.nan
                    cross2[q * ns + i] = np.nan
    return bow, s1, cross2


@_jit
def guards_finish(bow, s1, cross2, s1_15, kappa_check, kappa_allow):
    """:meth:`_RegionProblem.guards` from :func:`guards_raw` and ``s1 ** 1.5`` (numpy's
    power): the curvature ``sqrt(cross2) / s1^1.5`` (0 where ``s1 = 0``), its largest of
    the three per segment beyond ``kappa_allow`` marks the segment (at least 1e-12); nan
    -> inf."""
    ns = bow.size
    out = np.empty(ns)
    for i in range(ns):
        v = bow[i]
        if kappa_check:
            kap = 0.0
            for q in range(3):
                j = q * ns + i
                kq = np.sqrt(cross2[j]) / s1_15[j] if s1[j] > 0 else 0.0
                kap = kq if q == 0 else _maximum(kap, kq)
            if not kap <= kappa_allow:
                v = _maximum(v, 1e-12)
        out[i] = np.inf if v != v else v
    return out


@_jit
def lsq_kkt(u, q, t, k, idx, start_tangent, has_start, end_tangent, has_end):
    """The KKT system of :func:`~nurbspost.core.lsq._lsq_dense`: ``(K, rhs)`` with the
    normal matrix ``B^T B`` and ``B^T Q`` summed point by point in the order numpy's
    ``bincount`` sums them (the B-spline values of scipy's ``data_matrix``), the rows of the
    interpolated points ``idx`` and the end-derivative rows (``k / (t[k+1] - t[1])`` times
    the difference of the two end control points)."""
    m, d = q.shape
    n = t.size - k - 1
    kc = idx.size + (1 if has_start else 0) + (1 if has_end else 0)
    K = np.zeros((n + kc, n + kc))
    rhs = np.zeros((n + kc, d))
    h = np.empty(2 * k + 2)
    ell = k
    for i in range(m):
        x = u[i]
        ell = _find_interval(t, k, x, ell)
        _basis0(t, k, x, ell, h)
        o = ell - k
        for a in range(k + 1):
            for b2 in range(k + 1):
                K[o + a, o + b2] += h[a] * h[b2]
        for j in range(d):
            for a in range(k + 1):
                rhs[o + a, j] += h[a] * q[i, j]
        # the constraint rows of the interpolated points, from the same B-spline values
    for r in range(idx.size):
        i = idx[r]
        x = u[i]
        e2 = _find_interval(t, k, x, k)
        _basis0(t, k, x, e2, h)
        for a in range(k + 1):
            K[n + r, e2 - k + a] = h[a]
            K[e2 - k + a, n + r] = h[a]
        for j in range(d):
            rhs[n + r, j] = q[i, j]
    row = n + idx.size
    if has_start:
        c = k / (t[k + 1] - t[1])
        K[row, 0] = -c
        K[row, 1] = c
        K[0, row] = -c
        K[1, row] = c
        for j in range(d):
            rhs[row, j] = start_tangent[j]
        row += 1
    if has_end:
        c = k / (t[n + k - 1] - t[n - 1])
        K[row, n - 2] = -c
        K[row, n - 1] = c
        K[n - 2, row] = -c
        K[n - 1, row] = c
        for j in range(d):
            rhs[row, j] = end_tangent[j]
    return K, rhs


@_jit
def _minimum(x, y):
    """``np.minimum`` of two floats (nan propagates)."""
    if x != x:
        return x
    if y != y:
        return y
    return x if x <= y else y


@_jit
def _clipped(x, lo, hi):
    return min(max(x, lo), hi) if x == x else x


@_jit
def _kappa(s1, cross2, s1_15):
    return np.sqrt(cross2) / s1_15 if s1 > 0 else 0.0


@_jit
def band_pilot(t, c, k, d, u_foot):
    """Stage 1 of :func:`~nurbspost.core.distance.segment_band_bounds` (a cubic): the
    interval ends ``brk`` (domain ends and the running maximum of the foot parameters,
    clipped), and at each interval's middle ``|C'|`` and the two parts of the curvature
    before numpy's power. Returns ``(brk, speed, s1, cross2)``."""
    n = u_foot.size
    a = t[3]
    b = t[t.size - 4]
    brk = np.empty(n + 2)
    brk[0] = a
    run = u_foot[0]
    for i in range(n):
        v = u_foot[i]
        run = v if i == 0 else _maximum(run, v)
        brk[i + 1] = _clipped(run, a, b)
    brk[n + 1] = b
    speed = np.empty(n + 1)
    s1 = np.empty(n + 1)
    cross2 = np.empty(n + 1)
    buf = np.empty((3, d))
    hint = 3
    for i in range(n + 1):
        x = _clipped(0.5 * (brk[i] + brk[i + 1]), a, b)
        ell = _find_interval(t, 3, x, hint)
        if ell < 0:
            speed[i] = s1[i] = cross2[i] = np.nan
            continue
        hint = ell
        _d12_into(t, c, x, ell, d, buf, 1, 2)
        acc = 0.0
        for j in range(d):
            acc = buf[1, j] * buf[1, j] if j == 0 else acc + buf[1, j] * buf[1, j]
        speed[i] = np.sqrt(acc)
        s1[i], cross2[i] = _s1_cross2(buf, 1, 2, d)
    return brk, speed, s1, cross2


@_jit
def band_samples(t, c, k, d, brk, speed, s1, cross2, s1_15, sagitta_tol):
    """Stage 2: the chords per interval (``ceil(L sqrt(max(kappa, 1e-12) / (8 tol)))``,
    1..64, as numpy's cast and clip give it), the sample parameters, the points there and the
    curvature parts at the samples and the chord middles. Returns
    ``(owner, pts, s1u, cru, s1m, crm)``."""
    a = t[3]
    b = t[t.size - 4]
    ni = brk.size - 1
    kk = np.empty(ni, dtype=np.int64)
    total = 0
    for i in range(ni):
        width = brk[i + 1] - brk[i]
        kap = _kappa(s1[i], cross2[i], s1_15[i])
        v = np.ceil(speed[i] * width * np.sqrt(_maximum(kap, 1e-12) / (8.0 * sagitta_tol)))
        if v != v or not (-9.223372036854775808e18 <= v < 9.223372036854775808e18):
            q = 1  # numpy's cast of nan / out of range is INT64_MIN on x86: clipped to 1
        else:
            q = min(max(int(v), 1), 64)
        if width <= 0:
            q = 1
        kk[i] = q
        total += q
    u = np.empty(total + 1)
    owner = np.empty(total, dtype=np.int64)
    r = 0
    for i in range(ni):
        width = brk[i + 1] - brk[i]
        for j in range(kk[i]):
            u[r] = brk[i] + width * (j / kk[i])
            owner[r] = i
            r += 1
    u[total] = b
    pts = np.empty((total + 1, d))
    s1u = np.empty(total + 1)
    cru = np.empty(total + 1)
    s1m = np.empty(total)
    crm = np.empty(total)
    buf = np.empty((3, d))
    hint = 3
    for i in range(total + 1):
        x = _clipped(u[i], a, b)
        ell = _find_interval(t, 3, x, hint)
        if ell < 0:
            for j in range(d):
                pts[i, j] = np.nan
            s1u[i] = cru[i] = np.nan
            continue
        hint = ell
        bb = _cubic_levels(t, ell, x)
        _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], pts, i)
        _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 1)
        _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 2)
        s1u[i], cru[i] = _s1_cross2(buf, 1, 2, d)
    for i in range(total):
        x = _clipped(0.5 * (u[i] + u[i + 1]), a, b)
        ell = _find_interval(t, 3, x, hint)
        if ell < 0:
            s1m[i] = crm[i] = np.nan
            continue
        hint = ell
        _d12_into(t, c, x, ell, d, buf, 1, 2)
        s1m[i], crm[i] = _s1_cross2(buf, 1, 2, d)
    return owner, pts, s1u, cru, s1m, crm


@_jit
def band_finish(points, owner, cpts, s1u, cru, s1u_15, s1m, crm, s1m_15):
    """Stage 3: per chord the sagitta ``chord^2 kappa / 8`` (kappa the largest at its ends
    and middle) plus the smallest over the segments ``i - 1, i, i + 1`` of the larger end
    distance, the largest per segment (``np.maximum.at`` from 0)."""
    n, d = points.shape
    total = owner.size
    out = np.zeros(n - 1)
    dist = np.empty((4, total + 1))
    segs = np.empty(total + 1, dtype=np.int64)
    for i in range(total + 1):
        o = owner[i] if i < total else owner[total - 1]
        sg = min(max(o - 1, 0), n - 2)
        segs[i] = sg
        for off in range(4):
            s = min(max(sg + off - 2, 0), n - 2)
            dist[off, i] = _segdist(cpts, i, points, s, d)
    for j in range(total):
        k0 = _kappa(s1u[j], cru[j], s1u_15[j])
        km = _kappa(s1m[j], crm[j], s1m_15[j])
        k1 = _kappa(s1u[j + 1], cru[j + 1], s1u_15[j + 1])
        kap = _maximum(_maximum(k0, km), k1)
        acc = 0.0
        for q in range(d):
            e = cpts[j + 1, q] - cpts[j, q]
            acc = e * e if q == 0 else acc + e * e
        chord = np.sqrt(acc)
        sag = chord * chord * kap / 8.0
        step = segs[j + 1] - segs[j]
        best = np.inf
        for off in (-1, 0, 1):
            far = dist[off + 2, j + 1] if step == 0 else dist[off + 1, j + 1]
            best = _minimum(best, _maximum(dist[off + 2, j], far))
        v = best + sag
        sj = segs[j]
        out[sj] = _maximum(out[sj], v)
    return out


@_jit
def schoenberg_whitney(u, t, k):
    """:func:`~nurbspost.core.lsq.check_schoenberg_whitney`'s greedy assignment: the first
    basis function without a data parameter of its own (``n`` when there are fewer data
    parameters than basis functions), or -1 when the condition holds."""
    n = t.size - k - 1
    m = u.size
    if m < n:
        return n
    run = -(1 << 62)
    pos = 0
    for j in range(n):
        if j == 0:
            first = 0
        else:
            while pos < m and u[pos] <= t[j]:  # searchsorted(u, t[j], side="right")
                pos += 1
            first = pos
        run = max(run, first - j)
        assign = j + run
        if assign >= m:
            return j
        upper = t[j + k + 1]
        if not (u[assign] < upper or (j == n - 1 and u[assign] <= upper)):
            return j
    return -1




@_jit
def within_between(t, c, k, us, ref, tangent, limit):
    """The knot-removal test of :func:`~nurbspost.core.knots._within_between` on a cubic: at
    the parameters ``us`` the curve's offset from the reference points ``ref``, less its part
    along the unit ``tangent`` (``diff -= einsum(diff, tangent) tangent``), no longer than
    ``limit`` (``np.linalg.norm``); False on nan, as ``max() <= limit`` is."""
    m, d = ref.shape
    buf = np.empty((2, d))
    lo = t[3]
    hi = t[t.size - 4]
    hint = 3
    for i in range(m):
        x = _clipped(us[i], lo, hi)
        ell = _find_interval(t, 3, x, hint)
        if ell < 0:
            return False
        hint = ell
        _pos(t, c, x, ell, d, buf, 0)
        for j in range(d):
            buf[1, j] = buf[0, j] - ref[i, j]
        e0 = 0.0
        e1 = 0.0
        for j in range(0, d, 2):
            e0 = e0 + buf[1, j] * tangent[i, j]
        for j in range(1, d, 2):
            e1 = e1 + buf[1, j] * tangent[i, j]
        e = e0 + e1
        acc = 0.0
        for j in range(d):
            v = buf[1, j] - e * tangent[i, j]
            acc = v * v if j == 0 else acc + v * v
        if not np.sqrt(acc) <= limit:
            return False
    return True
