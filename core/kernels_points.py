"""Compiled measurements of a point chain (numba, :mod:`.jit`): the three-point radius of
:func:`~nurbspost.core.smoothing.three_point_radius`, the numpy code's operations in the
same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import jit


@jit
def first_degenerate(p):
    """``m`` if a coordinate of the points ``p`` (m, nd) is not finite, else the first segment
    of zero length (``np.linalg.norm(np.diff(p), axis=1) == 0``), else -1."""
    m, nd = p.shape
    for i in range(m):
        for j in range(nd):
            if not np.isfinite(p[i, j]):
                return m
    for i in range(m - 1):
        acc = 0.0
        for j in range(nd):
            e = p[i + 1, j] - p[i, j]
            acc = e * e if j == 0 else acc + e * e
        if np.sqrt(acc) == 0.0:
            return i
    return -1


@jit
def three_point_radius(p):
    """:func:`~nurbspost.core.smoothing.three_point_radius` of finite points ``p`` (m, 2 or
    3): ``|u| |w| |w - u| / (2 |u x w|)`` at each interior point with ``u = P_{i-1} - P_i``,
    ``w = P_{i+1} - P_i`` (numpy's ``cross`` component by component, norms summed left to
    right as ``np.linalg.norm(.., axis=1)`` sums rows that short), ``inf`` at the ends and
    where ``|u x w|`` is not positive. Returns ``(radius, first)``: ``first`` the first
    segment of zero length (the numpy code raises there), ``m`` if a coordinate is not
    finite (the numpy code raises that), -1 if neither."""
    m, nd = p.shape
    out = np.full(m, np.inf)
    bad = first_degenerate(p)
    if bad >= 0:
        return out, bad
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


@jit
def turn_parts(p):
    """The parts of :func:`~nurbspost.core.vertices.excess_turning` before its ``arctan2``, on
    the points ``p`` (m, 2 or 3) without their repeated consecutive points (as
    :func:`~nurbspost.core.vertices.noise_offset` drops them): ``(status, length, cross, sn,
    dot)`` with ``length`` the segment lengths, ``cross`` the cross products of consecutive
    unit segment vectors (numpy's ``cross``, 2-D ones padded with a zero z), ``sn`` their
    norms and ``dot`` the unit vectors' ``einsum`` dot products. ``status``: 0, 1 a point not
    finite (the numpy code raises), 2 fewer than 5 distinct points (the offset is 0)."""
    m, nd = p.shape
    empty = np.empty(0)
    for i in range(m):
        for j in range(nd):
            if not np.isfinite(p[i, j]):
                return 1, empty, np.empty((0, 3)), empty, empty
    q = np.empty((m, 3))
    n = 0
    for i in range(m):
        same = n > 0
        if same:
            for j in range(nd):
                if p[i, j] != q[n - 1, j]:
                    same = False
        if not same:
            for j in range(nd):
                q[n, j] = p[i, j]
            n += 1
    if n < 5:
        return 2, empty, np.empty((0, 3)), empty, empty
    e = np.zeros((n - 1, 3))
    length = np.empty(n - 1)
    for i in range(n - 1):
        acc = 0.0
        for j in range(nd):
            d = q[i + 1, j] - q[i, j]
            e[i, j] = d
            acc = d * d if j == 0 else acc + d * d
        length[i] = np.sqrt(acc)
        for j in range(nd):
            e[i, j] = e[i, j] / length[i]
    cross = np.empty((n - 2, 3))
    sn = np.empty(n - 2)
    dot = np.empty(n - 2)
    for i in range(n - 2):
        a0, a1, a2 = e[i, 0], e[i, 1], e[i, 2]
        b0, b1, b2 = e[i + 1, 0], e[i + 1, 1], e[i + 1, 2]
        c0 = a1 * b2 - a2 * b1
        c1 = a2 * b0 - a0 * b2
        c2 = a0 * b1 - a1 * b0
        cross[i, 0] = c0
        cross[i, 1] = c1
        cross[i, 2] = c2
        sn[i] = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        dot[i] = (0.0 + a0 * b0 + a2 * b2) + (0.0 + a1 * b1)
    return 0, length, cross, sn, dot


@jit
def noise_median(length, cross, sn, theta):
    """:func:`~nurbspost.core.vertices.noise_offset` from :func:`turn_parts` and
    ``theta = np.arctan2(sn, dot)``: the excess turning (without a tolerance), the offset it
    stands for and the median of that, as numpy computes them (nan if any offset is nan)."""
    n = theta.size
    b = np.zeros((n, 3))
    for i in range(n):
        if sn[i] > 0:
            for j in range(3):
                b[i, j] = cross[i, j] / sn[i]
    k = np.empty(n)
    for i in range(n):
        k[i] = theta[i] / (0.5 * (length[i] + length[i + 1]))
    vals = np.empty(n)
    for i in range(n):
        la = length[i]
        lb = length[i + 1]
        h = 0.5 * (la + lb)
        ip = 1 if i == 0 else i - 1          # the end vertices use their one neighbour
        inx = n - 2 if i == n - 1 else i + 1
        if sn[i] == 0:
            cp = 1.0
            cn = 1.0
        else:
            cp = (0.0 + b[ip, 0] * b[i, 0] + b[ip, 2] * b[i, 2]) + (0.0 + b[ip, 1] * b[i, 1])
            cn = (0.0 + b[inx, 0] * b[i, 0] + b[inx, 2] * b[i, 2]) + (0.0 + b[inx, 1] * b[i, 1])
        w = lb / (la + lb)
        if i == 0:
            w = 0.0
        if i == n - 1:
            w = 1.0
        pred = w * k[ip] * cp + (1.0 - w) * k[inx] * cn
        turn = pred * h
        x = abs(theta[i] - turn)
        excess = x if x <= np.pi else np.pi
        if x != x:
            excess = x
        vals[i] = excess * la * lb / (2.0 * (la + lb))
        if vals[i] != vals[i]:
            return np.nan
    s = np.sort(vals)
    if n % 2 == 1:
        return s[n // 2]
    return (s[n // 2 - 1] + s[n // 2]) / 2.0
