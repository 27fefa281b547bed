"""Compiled least squares of a region (numba, :mod:`.jit`): the KKT sums of
:func:`~nurbspost.core.lsq._lsq_dense`, the Schoenberg-Whitney check, and one whole refit of
:func:`~nurbspost.core.fit_problem._fit_with_knots` around numpy's LAPACK solve
(:func:`refit_system` before it, :func:`refit_finish` after it), each the numpy code's
operations in the same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import jit
from .kernels_spline import _basis0, _cubic0, _find_interval



@jit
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


@jit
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


REFIT_OK, REFIT_NUMPY, REFIT_SINGULAR = 0, 1, 2
"""Verdicts of :func:`refit_system` / :func:`refit_finish`: done; not decided here (the
caller runs the numpy code, which decides: an error, a refinement step, a case the kernels
do not mirror); the solve's result not finite (a singular system)."""


@jit
def _round(x, f):
    """``np.round(x, decimals)`` for ``f = 10.0 ** decimals`` (numpy's order: ``x * f``,
    ``rint``, ``/ f``)."""
    return np.rint(x * f) / f


@jit
def refit_system(u, q, interior, kf, idx, start_tangent, has_start, dense_limit):
    """The part of :func:`~nurbspost.core.fit_problem._fit_with_knots` before the solve, for
    a cubic with quantised knots: the interior knots rounded (``np.round(.., decimals)``,
    ``kf = 10.0 ** decimals``), sorted, without repeats, strictly inside ``(u[0], u[-1])``;
    the clamped knot vector; the Schoenberg-Whitney check; the KKT system of
    :func:`lsq_kkt` (the rows of ``idx``, the start tangent when ``has_start``). Returns
    ``(verdict, t, K, rhs)``: :data:`REFIT_NUMPY` where the numpy code must decide (a knot
    that rounds to nan or to a zero, whose sign ``np.unique`` may keep either way; a failed
    check, which the numpy code raises as it always did; a system larger than
    ``dense_limit``). ``u`` must increase strictly."""
    m, d = q.shape
    a = u[0]
    b = u[m - 1]
    ni = interior.size
    r = np.empty(ni)
    for i in range(ni):
        x = _round(interior[i], kf)
        if x != x or x == 0.0:
            return REFIT_NUMPY, np.empty(0), np.empty((0, 0)), np.empty((0, d))
        r[i] = x
    r = np.sort(r)
    cnt = 0
    for i in range(ni):
        if i > 0 and r[i] == r[i - 1]:
            continue
        if r[i] > a and r[i] < b:
            r[cnt] = r[i]
            cnt += 1
    t = np.empty(cnt + 8)
    for i in range(4):
        t[i] = a
        t[cnt + 4 + i] = b
    for i in range(cnt):
        t[4 + i] = r[i]
    n = cnt + 4
    kc = idx.size + (1 if has_start else 0)
    if n + kc > dense_limit or schoenberg_whitney(u, t, 3) != -1:
        return REFIT_NUMPY, t, np.empty((0, 0)), np.empty((0, d))
    K = np.zeros((n + kc, n + kc))
    rhs = np.zeros((n + kc, d))
    ell = 3
    for i in range(m):  # lsq_kkt's sums, point by point
        x = u[i]
        ell = _find_interval(t, 3, x, ell)
        h0, h1, h2, h3 = _cubic0(t, ell, x)
        o = ell - 3
        K[o, o] += h0 * h0
        K[o, o + 1] += h0 * h1
        K[o, o + 2] += h0 * h2
        K[o, o + 3] += h0 * h3
        K[o + 1, o] += h1 * h0
        K[o + 1, o + 1] += h1 * h1
        K[o + 1, o + 2] += h1 * h2
        K[o + 1, o + 3] += h1 * h3
        K[o + 2, o] += h2 * h0
        K[o + 2, o + 1] += h2 * h1
        K[o + 2, o + 2] += h2 * h2
        K[o + 2, o + 3] += h2 * h3
        K[o + 3, o] += h3 * h0
        K[o + 3, o + 1] += h3 * h1
        K[o + 3, o + 2] += h3 * h2
        K[o + 3, o + 3] += h3 * h3
        for j in range(d):
            qj = q[i, j]
            rhs[o, j] += h0 * qj
            rhs[o + 1, j] += h1 * qj
            rhs[o + 2, j] += h2 * qj
            rhs[o + 3, j] += h3 * qj
    for r2 in range(idx.size):
        i = idx[r2]
        x = u[i]
        e2 = _find_interval(t, 3, x, 3)
        h0, h1, h2, h3 = _cubic0(t, e2, x)
        o = e2 - 3
        K[n + r2, o] = h0
        K[o, n + r2] = h0
        K[n + r2, o + 1] = h1
        K[o + 1, n + r2] = h1
        K[n + r2, o + 2] = h2
        K[o + 2, n + r2] = h2
        K[n + r2, o + 3] = h3
        K[o + 3, n + r2] = h3
        for j in range(d):
            rhs[n + r2, j] = q[i, j]
    if has_start:
        row = n + idx.size
        c = 3 / (t[4] - t[1])
        K[row, 0] = -c
        K[row, 1] = c
        K[0, row] = -c
        K[1, row] = c
        for j in range(d):
            rhs[row, j] = start_tangent[j]
    return REFIT_OK, t, K, rhs


@jit
def refit_finish(K, rhs, sol, u, q, t, kf, cf, unit):
    """The part of :func:`~nurbspost.core.fit_problem._fit_with_knots` after numpy's solve
    ``sol = K^-1 rhs``, and the writer's rounding of its result
    (:meth:`~nurbspost.core.fit_problem.Quantizer.curve`).

    :func:`~nurbspost.core.lsq._solve_refined` refines ``sol`` where the residual
    ``max |rhs - K sol|`` (numpy's ``einsum``) exceeds ``1e-12 max(1, max |rhs|)``. Here the
    residual is summed left to right with a bound on how far any summation order can be from
    it (``2 N eps sum |K| |sol|``, with margin): only where the whole bound lies below the
    threshold is the verdict "no refinement" certain, and the refit is finished here; anything
    else (a refinement, or a residual near the threshold) is :data:`REFIT_NUMPY`. Then the
    control points ``sol[:n]`` with the end ones set to the end points (``_exact_ends``),
    :data:`REFIT_SINGULAR` unless finite, and the rounding: knots ``np.round(t, decimals)``
    (``kf``), control points ``np.round(V / unit, decimals) * unit`` (``cf``). Returns
    ``(verdict, V, H, tq, Vq, Hq, written)``: ``H``/``Hq`` the homogeneous coefficients
    (``[V | 1]``) of the curve and of its rounding, ``written`` False where the rounded knots
    leave no domain (the caller's rounding then fails as it always did). A ``sol`` that is
    not finite is :data:`REFIT_SINGULAR` (as :func:`~nurbspost.core.lsq._solve_refined`
    raises)."""
    nk, d = rhs.shape
    n = t.size - 4
    none = np.empty((0, d))
    for i in range(nk):  # _solve_refined: a solution that is not finite is singular
        for j in range(d):
            if not np.isfinite(sol[i, j]):
                return REFIT_SINGULAR, none, none, t, none, none, False
    rmax = 0.0
    for i in range(nk):
        for j in range(d):
            v = abs(rhs[i, j])
            if v > rmax:
                rmax = v
    thr = 1e-12 * max(1.0, rmax)
    worst = 0.0
    smax = 0.0
    for i in range(nk):
        for j in range(d):
            acc = 0.0
            s = 0.0
            for c in range(nk):
                p = K[i, c] * sol[c, j]
                acc = acc + p
                s = s + abs(p)
            e = abs(rhs[i, j] - acc)
            if e > worst:
                worst = e
            if s > smax:
                smax = s
    eps = 2.220446049250313e-16
    bound = worst * (1.0 + 4 * eps) + 4.0 * (nk + 2) * eps * (smax + rmax)
    if not (worst == worst and bound < thr):
        return REFIT_NUMPY, none, none, t, none, none, False
    V = np.empty((n, d))
    for i in range(n):
        for j in range(d):
            V[i, j] = sol[i, j]
    m = u.size
    if t[0] == t[3] and t[3] == u[0]:
        for j in range(d):
            V[0, j] = q[0, j]
    if t[t.size - 1] == t[t.size - 4] and t[t.size - 4] == u[m - 1]:
        for j in range(d):
            V[n - 1, j] = q[m - 1, j]
    for i in range(n):
        for j in range(d):
            if not np.isfinite(V[i, j]):
                return REFIT_SINGULAR, none, none, t, none, none, False
    H = np.empty((n, d + 1))
    Vq = np.empty((n, d))
    Hq = np.empty((n, d + 1))
    for i in range(n):
        for j in range(d):
            H[i, j] = V[i, j]
            x = _round(V[i, j] / unit, cf) * unit
            Vq[i, j] = x
            Hq[i, j] = x
        H[i, d] = 1.0
        Hq[i, d] = 1.0
    tq = np.empty(t.size)
    for i in range(t.size):
        tq[i] = _round(t[i], kf)
    return REFIT_OK, V, H, tq, Vq, Hq, tq[3] < tq[n]
