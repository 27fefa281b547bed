"""Compiled measurements of a point chain (numba, :mod:`.jit`): the three-point radius of
:func:`~nurbspost.core.smoothing.three_point_radius`, the numpy code's operations in the
same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import jit


@jit
def three_point_radius(p):
    """:func:`~nurbspost.core.smoothing.three_point_radius` of finite points ``p`` (m, 2 or
    3): ``|u| |w| |w - u| / (2 |u x w|)`` at each interior point with ``u = P_{i-1} - P_i``,
    ``w = P_{i+1} - P_i`` (numpy's ``cross`` component by component, norms summed left to
    right as ``np.linalg.norm(.., axis=1)`` sums rows that short), ``inf`` at the ends and
    where ``|u x w|`` is not positive. Returns ``(radius, first)``: ``first`` the first
    segment of zero length (the numpy code raises there), -1 if none."""
    m, nd = p.shape
    out = np.full(m, np.inf)
    for i in range(m - 1):
        acc = 0.0
        for j in range(nd):
            e = p[i + 1, j] - p[i, j]
            acc = e * e if j == 0 else acc + e * e
        if np.sqrt(acc) == 0.0:
            return out, i
    for i in range(1, m - 1):
        if nd == 2:
            u0 = -(p[i, 0] - p[i - 1, 0])
            u1 = -(p[i, 1] - p[i - 1, 1])
            w0 = p[i + 1, 0] - p[i, 0]
            w1 = p[i + 1, 1] - p[i, 1]
            cr = abs(u0 * w1 - u1 * w0)
            nu = np.sqrt(u0 * u0 + u1 * u1)
            nw = np.sqrt(w0 * w0 + w1 * w1)
            a0 = w0 - u0
            a1 = w1 - u1
            nwu = np.sqrt(a0 * a0 + a1 * a1)
        else:
            u0 = -(p[i, 0] - p[i - 1, 0])
            u1 = -(p[i, 1] - p[i - 1, 1])
            u2 = -(p[i, 2] - p[i - 1, 2])
            w0 = p[i + 1, 0] - p[i, 0]
            w1 = p[i + 1, 1] - p[i, 1]
            w2 = p[i + 1, 2] - p[i, 2]
            c0 = u1 * w2 - u2 * w1
            c1 = u2 * w0 - u0 * w2
            c2 = u0 * w1 - u1 * w0
            cr = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            nu = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            nw = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            a0 = w0 - u0
            a1 = w1 - u1
            a2 = w2 - u2
            nwu = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        num = nu * nw * nwu
        out[i] = num / (2.0 * cr) if cr > 0 else np.inf
    return out, -1
