"""Compiled contour-band bound (numba, :mod:`.jit`): the three stages of
:func:`~nurbspost.core.distance.segment_band_bounds` between numpy's powers ``s ** 1.5``, the
numpy code's operations in the same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import inline, jit
from .kernels_guards import _EPS, _second_max, _slack
from .kernels_spline import (_clipped, _combine4, _cubic_levels, _d12_into, _dot, _find_interval,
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


BAND_PASS, BAND_FAIL, BAND_NUMPY = 0, 1, 2
"""Verdicts of :func:`band_verdict`: every bound of :func:`segment_band_bounds` is within
the contour tolerance; some bound exceeds it; not decided here (the caller computes the
bounds)."""

_BAND_MARGIN = 1e-9  # relative margin of a verdict taken with libm's power


@jit
def band_verdict(t, c, k, pts, u_foot, sagitta_tol, contour_tol):
    """Whether every per-segment bound of
    :func:`~nurbspost.core.distance.segment_band_bounds` is ``<= contour_tol``, in one call
    and without computing the bounds where a certified bound decides.

    Per interval of the bound (between the domain ends and the foot parameters, increasing
    here, else :data:`BAND_NUMPY`): a sample chord ``j`` of the interval adds ``best_j +
    sag_j`` to its segment's bound, ``best_j`` at most the largest distance of the curve in
    the interval to the interval's own segment, ``sag_j = chord^2 kappa / 8``. Both are
    bounded as in :mod:`.kernels_guards` (``max(dist(C(a)), dist(C(b))) + (b - a)^2 M / 8``;
    ``chord <= (b - a) / k max|C'|``, ``kappa <= M / min|C'|^2``, ``k`` at least the pilot's
    ``speed (b - a) sqrt(kappa / (8 sagitta_tol))``, within 1..64), with the rounding slack;
    an interval whose bound is within ``contour_tol`` needs no samples. The other intervals
    are sampled as the three stages sample them (the same parameters and evaluations), with
    libm's power for the curvature: a sample bound more than 1e-9 (relative) beyond
    ``contour_tol`` is :data:`BAND_FAIL`, one within 1e-9 of it, a chord count within 1e-9
    of an integer, or anything not finite :data:`BAND_NUMPY`."""
    n, d = pts.shape
    a = t[3]
    b = t[t.size - 4]
    if n < 2 or not contour_tol > 0.0:
        return BAND_NUMPY
    e_pos, e_d1, e_d2, usable = _slack(t, c, pts)
    # interval ends: a, the foot parameters (increasing, in the domain), b
    brk = np.empty(n + 2)
    brk[0] = a
    for i in range(n):
        v = u_foot[i]
        if not (v >= a and v <= b) or (i > 0 and v < u_foot[i - 1]):
            return BAND_NUMPY
        brk[i + 1] = v
    brk[n + 1] = b
    # position, |C'|, |C''| at every interval end
    ne = n + 2
    pos = np.empty((ne, d))
    n1 = np.empty(ne)
    n2 = np.empty(ne)
    ells = np.empty(ne, dtype=np.int64)
    buf = np.empty((4, d))
    hint = 3
    for i in range(ne):
        x = brk[i]
        ell = _find_interval(t, 3, x, hint)
        if ell < 0:
            return BAND_NUMPY
        hint = ell
        ells[i] = ell
        bb = _cubic_levels(t, ell, x)
        _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], pos, i)
        _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 1)
        _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 2)
        n1[i] = np.sqrt(_dot(buf, 1, 1, d))
        n2[i] = np.sqrt(_dot(buf, 2, 2, d))
    samp = np.empty((2, d))
    hint = 3
    for kk in range(n + 1):
        lo = brk[kk]
        hi = brk[kk + 1]
        width = hi - lo
        sg = min(max(kk - 1, 0), n - 2)
        # the pilot at the interval middle: the chord count
        x = _clipped(0.5 * (lo + hi), a, b)
        ell = _find_interval(t, 3, x, hint)
        if ell < 0:
            return BAND_NUMPY
        hint = ell
        _d12_into(t, c, x, ell, d, buf, 1, 2)
        acc = 0.0
        for j in range(d):
            acc = buf[1, j] * buf[1, j] if j == 0 else acc + buf[1, j] * buf[1, j]
        speed = np.sqrt(acc)
        s1, cross2 = _s1_cross2(buf, 1, 2, d)
        kap = _kappa_libm(s1, cross2)
        v = speed * width * np.sqrt(_maximum(kap, 1e-12) / (8.0 * sagitta_tol))
        if not (v == v and v < 1e18):
            return BAND_NUMPY
        # the bound of the interval
        if usable:
            big_m = _second_max(t, c, d, ells[kk], ells[kk + 1], n2[kk], n2[kk + 1], width,
                                e_d2, buf)
            if big_m >= 0.0:
                kl = 1.0 if width <= 0 else min(max(v * (1.0 - 1e-12), 1.0), 64.0)
                ends = max(_segdist(pos, kk, pts, sg, d), _segdist(pos, kk + 1, pts, sg, d))
                ulp = 4.0 * _EPS * max(abs(lo), abs(hi))
                hi1 = max(n1[kk], n1[kk + 1])
                slack = 2.0 * e_pos + (width + ulp) * ulp * (hi1 + e_d1 + big_m)
                low = 0.5 * (n1[kk] + n1[kk + 1]) - big_m * width / 2.0 - 2.0 * e_d1
                top = hi1 + big_m * width / 2.0 + 2.0 * e_d1
                if low > 1e-100:
                    chord = (width + ulp) / kl * (1.0 + 1e-12) * top + 2.0 * e_pos
                    sag = chord * chord * (big_m / (low * low)) / 8.0 * (1.0 + 1e-6)
                    bound = (ends + width * width * big_m / 8.0 + slack + sag) * (1.0 + 1e-12)
                    if bound <= contour_tol:
                        continue
        # sampled as band_samples / band_finish sample it
        q = 1
        if width > 0:
            cv = np.ceil(v)
            if cv - v < _BAND_MARGIN * max(1.0, v) and cv < 64.0:
                return BAND_NUMPY  # the chord count could differ with numpy's power
            if v - (cv - 1.0) < _BAND_MARGIN * max(1.0, v) and cv - 1.0 >= 1.0 and cv <= 64.0:
                return BAND_NUMPY
            q = min(max(int(cv), 1), 64)
        for j in range(q):
            u0 = lo + width * (j / q)
            # the next sample: the interval's next, or the next interval's first (its start
            # plus 0.0), or b; its distances to the segments around this one's (the
            # three-segment rule of band_finish, whichever segment it belongs to)
            u1 = lo + width * ((j + 1) / q) if j + 1 < q else hi
            k0, ell0 = _sample(t, c, d, u0, a, b, samp, 0, buf, hint)
            k1, ell1 = _sample(t, c, d, u1, a, b, samp, 1, buf, max(ell0, 3))
            xm = _clipped(0.5 * (u0 + u1), a, b)
            ellm = _find_interval(t, 3, xm, max(ell0, 3))
            if ell0 < 0 or ell1 < 0 or ellm < 0:
                return BAND_NUMPY
            hint = ell1
            _d12_into(t, c, xm, ellm, d, buf, 1, 2)
            s1m, crm = _s1_cross2(buf, 1, 2, d)
            km = _kappa_libm(s1m, crm)
            kap = _maximum(_maximum(k0, km), k1)
            acc = 0.0
            for qd in range(d):
                e = samp[1, qd] - samp[0, qd]
                acc = e * e if qd == 0 else acc + e * e
            chord = np.sqrt(acc)
            sag = chord * chord * kap / 8.0
            best = np.inf
            for off in (-1, 0, 1):
                s_off = min(max(sg + off, 0), n - 2)
                best = _minimum(best, _maximum(_segdist(samp, 0, pts, s_off, d),
                                               _segdist(samp, 1, pts, s_off, d)))
            val = best + sag
            if not (val == val and val < np.inf):
                return BAND_NUMPY
            margin = _BAND_MARGIN * (abs(val) + contour_tol)
            if val > contour_tol + margin:
                return BAND_FAIL
            if val > contour_tol - margin:
                return BAND_NUMPY
    return BAND_PASS


@inline
def _kappa_libm(s1, cross2):
    """The curvature of :func:`_kappa` with libm's power (a few ulp from numpy's)."""
    return np.sqrt(cross2) / s1 ** 1.5 if s1 > 0 else 0.0


@inline
def _sample(t, c, d, u, a, b, out, row, buf, hint):
    """A band sample: its position into ``out[row]`` and its curvature (libm's power);
    ``(kappa, interval)``, the interval -1 outside the domain."""
    x = _clipped(u, a, b)
    ell = _find_interval(t, 3, x, hint)
    if ell < 0:
        return np.nan, ell
    bb = _cubic_levels(t, ell, x)
    _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], out, row)
    _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 1)
    _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 2)
    s1, cross2 = _s1_cross2(buf, 1, 2, d)
    return _kappa_libm(s1, cross2), ell
