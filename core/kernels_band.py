"""Compiled contour-band bound (numba, :mod:`.jit`): the three stages of
:func:`~nurbspost.core.distance.segment_band_bounds` between numpy's powers ``s ** 1.5``, the
numpy code's operations in the same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import jit
from .kernels_spline import (_clipped, _combine4, _cubic_levels, _d12_into, _find_interval,
                             _kappa, _maximum, _minimum, _s1_cross2, _segdist)

@jit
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


@jit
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


@jit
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
