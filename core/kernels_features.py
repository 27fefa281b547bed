"""Compiled feature points of a region (numba, :mod:`.jit`): :mod:`.features`' inflections
(the sign test of paper eq. 5 on the significant turns) and curvature maxima (prominence with
the stretch boundaries as walls), the numpy code's floats and the same indices. Part of
:mod:`.kernels`.

The floats are the numpy code's: the same operations in the same order (cross products by
components, ``np.linalg.norm(.., axis=1)`` summing its two or three squares left to right,
the rounding bound ``F`` associated as written). The prominence's bases are minima, which are
exact whatever the algorithm, so one stack pass per side (the nearest strictly higher sample
and the minimum up to it, linear) gives the sparse tables' floats."""

from __future__ import annotations

import numpy as np

from .jit import jit
from .kernels_points import first_degenerate

_EPS = float(np.finfo(float).eps)

FEATURES_OK = 0
FEATURES_NUMPY = 1
"""Status: a point not finite or two consecutive points equal: the numpy code raises there."""


@jit
def valid_points(p):
    """Whether every coordinate is finite and no segment has zero length (as numpy's
    ``np.linalg.norm(np.diff(p), axis=1) == 0`` finds)."""
    return first_degenerate(p) < 0


@jit
def _inflections_2d(p, ax, ay, resolution, noise_factor, out, n):
    """:func:`.features._inflections_2d` of the projection ``(ax, ay)``: appends the indices to
    ``out[n:]``, returns the new count."""
    m = p.shape[0]
    big = 0.0
    for i in range(m):
        a = abs(p[i, ax])
        if a > big:
            big = a
        a = abs(p[i, ay])
        if a > big:
            big = a
    res = max(resolution, 4.0 * _EPS * big)
    half = (res / 2.0) * np.sqrt(2.0)
    prev = -1          # the last significant turn (vertex - 1)
    prev_sign = False
    for i in range(m - 2):
        ua0 = p[i + 1, ax] - p[i, ax]
        ua1 = p[i + 1, ay] - p[i, ay]
        ub0 = p[i + 2, ax] - p[i + 1, ax]
        ub1 = p[i + 2, ay] - p[i + 1, ay]
        D = ua0 * ub1 - ua1 * ub0
        la = np.sqrt(ua0 * ua0 + ua1 * ua1)
        lb = np.sqrt(ub0 * ub0 + ub1 * ub1)
        c0 = ua0 + ub0
        c1 = ua1 + ub1
        c = np.sqrt(c0 * c0 + c1 * c1)
        F = half * (la + lb + c) + 4.0 * _EPS * la * lb
        if abs(D) > noise_factor * F:
            s = np.signbit(D)
            if prev >= 0 and s != prev_sign:
                a = prev + 1
                b = i + 1
                out[n] = (a + b + 1) // 2
                n += 1
            prev = i
            prev_sign = s
    return n


@jit
def inflections(p, resolution, noise_factor):
    """:func:`.features.inflection_points` of valid points ``p`` (m >= 4, 2 or 3 columns):
    the sorted indices (3-D: the union over the XY, YZ, ZX views, neighbours merged)."""
    m, nd = p.shape
    if nd == 2:
        out = np.empty(m, dtype=np.int64)
        n = _inflections_2d(p, 0, 1, resolution, noise_factor, out, 0)
        return out[:n].copy()
    out = np.empty(3 * m, dtype=np.int64)
    n = _inflections_2d(p, 0, 1, resolution, noise_factor, out, 0)
    n = _inflections_2d(p, 1, 2, resolution, noise_factor, out, n)
    n = _inflections_2d(p, 2, 0, resolution, noise_factor, out, n)
    found = np.sort(out[:n])
    u = np.empty(n, dtype=np.int64)   # np.unique
    k = 0
    for i in range(n):
        if k == 0 or found[i] != u[k - 1]:
            u[k] = found[i]
            k += 1
    if k < 2:
        return u[:k].copy()
    res = np.empty(k, dtype=np.int64)  # runs of neighbouring indices: one, the midpoint rule
    r = 0
    first = u[0]
    for i in range(1, k + 1):
        if i == k or u[i] - u[i - 1] > 1:
            res[r] = (first + u[i - 1] + 1) // 2
            r += 1
            if i < k:
                first = u[i]
    return res[:r].copy()


@jit
def _noise_floor(p, resolution, noise_factor):
    """``noise_factor`` times :func:`.features._curvature_and_noise`'s noise bound."""
    m, nd = p.shape
    floor = np.zeros(m)
    big = 0.0
    for i in range(m):
        for j in range(nd):
            a = abs(p[i, j])
            if a > big:
                big = a
    delta = max(resolution, 4.0 * _EPS * big)
    half = (delta / 2.0) * np.sqrt(float(nd))
    for i in range(1, m - 1):
        sa = 0.0
        sb = 0.0
        sc = 0.0
        for j in range(nd):
            da = p[i, j] - p[i - 1, j]
            db = p[i + 1, j] - p[i, j]
            dc = da + db
            if j == 0:
                sa = da * da
                sb = db * db
                sc = dc * dc
            else:
                sa = sa + da * da
                sb = sb + db * db
                sc = sc + dc * dc
        la = np.sqrt(sa)
        lb = np.sqrt(sb)
        c = np.sqrt(sc)
        F = half * (la + lb + c) + 4.0 * _EPS * la * lb
        floor[i] = noise_factor * (2.0 * F / (la * lb * c))
    return floor


@jit
def _bases(k):
    """Per sample, the minimum of ``k`` from it back to (not including) the nearest strictly
    higher sample on the left (or the border): ``lo``; the same to the right: ``hi`` (one
    monotonic stack per side)."""
    n = k.size
    lo = np.empty(n)
    hi = np.empty(n)
    sv = np.empty(n)  # stack: values, and the minimum of the samples each entry stands for
    sm = np.empty(n)
    _stack_pass(k, 0, n, 1, lo, sv, sm)
    _stack_pass(k, n - 1, -1, -1, hi, sv, sm)
    return lo, hi


@jit
def _stack_pass(k, start, stop, step, out, sv, sm):
    """One side of :func:`_bases`: samples ``start, start + step, ..`` (to ``stop``)."""
    top = 0
    for i in range(start, stop, step):
        x = k[i]
        cur = x
        while top > 0 and sv[top - 1] <= x:
            top -= 1
            if sm[top] < cur:
                cur = sm[top]
        out[i] = cur
        sv[top] = x
        sm[top] = cur
        top += 1


@jit
def maxima(p, infl, radius, resolution, noise_factor, min_prominence):
    """:func:`.features.curvature_maxima` of valid points ``p`` (m >= 3) with the inflection
    indices ``infl`` (within ``0..m-1``) and the three-point radii ``radius``;
    ``min_prominence < 0`` stands for None. Sorted indices."""
    m = p.shape[0]
    floor = _noise_floor(p, resolution, noise_factor)
    k = np.empty(m)
    for i in range(m):
        k[i] = 1.0 / radius[i]
    wall = np.zeros(m, dtype=np.bool_)
    wall[0] = True
    wall[m - 1] = True
    for j in range(infl.size):
        wall[infl[j]] = True
    for i in range(m):
        if wall[i]:
            k[i] = np.inf
    lo, hi = _bases(k)
    keep = np.zeros(m, dtype=np.bool_)
    best = -1       # the largest significant peak of the current stretch (the first on a tie)
    for i in range(1, m - 1):
        if wall[i]:
            if best >= 0:
                keep[best] = True
            best = -1
            continue
        v = k[i]
        if not (v > k[i - 1] and v >= k[i + 1]) or not np.isfinite(v):
            continue
        prom = v - max(lo[i], hi[i])
        fp = floor[i]
        if not (v > fp and prom > 2.0 * fp):
            continue
        if best < 0 or v > k[best]:
            best = i
        if min_prominence >= 0 and prom >= min_prominence * v:
            keep[i] = True
    if best >= 0:
        keep[best] = True
    return np.flatnonzero(keep)


@jit
def feature_set(p, mask, radius, resolution, noise_factor, min_prominence):
    """:func:`.features.feature_points` without precomputed inflections or maxima: the ends,
    the points where ``mask`` is set (``mask.size == 0``: none), the inflections and the
    curvature maxima (``radius``: the three-point radii). Returns ``(status, indices)``;
    :data:`FEATURES_NUMPY` (a point not finite, two consecutive points equal) leaves the
    numpy code to raise."""
    m = p.shape[0]
    if not valid_points(p):
        return FEATURES_NUMPY, np.empty(0, dtype=np.int64)
    flag = np.zeros(m, dtype=np.bool_)
    flag[0] = True
    flag[m - 1] = True
    for i in range(mask.size):
        if mask[i]:
            flag[i] = True
    if m >= 4:
        infl = inflections(p, resolution, noise_factor)
    else:
        infl = np.empty(0, dtype=np.int64)
    for j in range(infl.size):
        flag[infl[j]] = True
    if m >= 3:
        mx = maxima(p, infl, radius, resolution, noise_factor, min_prominence)
        for j in range(mx.size):
            flag[mx[j]] = True
    return FEATURES_OK, np.flatnonzero(flag)
