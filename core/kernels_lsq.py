"""Compiled least squares of a region (numba, :mod:`.jit`): the KKT sums of
:func:`~nurbspost.core.lsq._lsq_dense` and the Schoenberg-Whitney check, each the numpy code's
operations in the same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import jit
from .kernels_spline import _basis0, _find_interval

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
