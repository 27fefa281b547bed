"""A candidate's bow and curvature guards with certified bounds (numba, :mod:`.jit`):
:meth:`~nurbspost.core.fit_problem._RegionProblem.guards` in one call, sampling only the
segments a bound does not decide. Part of :mod:`.kernels`.

The guards' callers read a segment's value only where it is positive (a violation: its
size) and test the rest as ``<= 0`` (``bow > 0``, ``max(bow, 0)``, ``max() <= 0``). So a
segment whose samples provably all lie within its allowance may get any value ``<= 0``
without a change to any decision; every positive value is the sampled one, the same floats.

The bounds, for a segment between the foot parameters ``a`` and ``b`` (cubic, simple
interior knots; ``C''`` is piecewise linear, so ``M = max |C''|`` over ``[a, b]`` is its
largest value at ``a``, ``b`` and the knots between):

- bow: ``C(x) = L(x) + R(x)`` with ``L`` the chord of the curve from ``C(a)`` to ``C(b)`` and
  ``|R(x)| <= (x - a)(b - x) M / 2 <= (b - a)^2 M / 8``; the distance to the polyline
  segment is convex, so every bow sample is within ``max(dist(C(a)), dist(C(b))) + (b - a)^2
  M / 8`` of the segment;
- curvature at the middle: ``|C' x C''| / |C'|^3 <= |C''| / |C'|^2 <= M / (max(|C'(a)|,
  |C'(b)|) - M (b - a) / 2)^2``.

Each is taken with a slack for the rounding of every float involved (the evaluation's,
bounded from the largest coordinate and the shortest knot span, and the distance's), and the
curvature's with a relative margin of 1e-6 (the sampled curvature's cancellation error is
about ``sqrt(eps)`` of ``|C''| / |C'|^2``); only what is proven with those margins is not
sampled. Everything else is sampled as :func:`~nurbspost.core.kernels_fit.guards_raw` samples
it (the same evaluations, the same order of operations), with C', C'' at each foot parameter
computed once for the two gaps it ends and the middle sample's position and derivatives from
one evaluation; the curvature verdicts use libm's power where they are sure without numpy's
(:func:`_kappa_sure`), else the caller takes the three-stage path.
"""

from __future__ import annotations

import numpy as np

from .jit import inline, jit
from .kernels_spline import (_clipped, _combine4, _cubic_levels, _dot, _find_interval,
                             _maximum, _pos, _s1_cross2, _segdist)

_TINY = 2.2250738585072014e-308  # the smallest normal float64
_SURE = 1e-12  # relative margin of a curvature verdict taken with libm's power


@inline
def _kappa_sure(s1, cross2, allow):
    """The verdict ``curvature <= allow`` of :func:`guards_finish` for one sample without
    numpy's power: ``(verdict, sure)``. The curvature ``sqrt(cross2) / s1 ** 1.5`` is taken
    with libm's power, which differs from numpy's (SIMD) power by a few ulp at most; the
    verdict is sure where the curvature is finite and more than :data:`_SURE` (relative)
    away from ``allow``, and ``s1 = 0`` (curvature 0) is sure anyway."""
    if s1 == 0.0:
        return 0.0 <= allow, True
    if not (s1 > 0.0 and s1 < np.inf and cross2 == cross2 and cross2 < np.inf):
        return False, False
    p = s1 ** 1.5
    if not p >= _TINY or p == np.inf:
        return False, False
    kq = np.sqrt(cross2) / p
    if abs(kq - allow) <= _SURE * abs(allow):
        return False, False
    return kq <= allow, True


_EPS = 2.220446049250313e-16
_KAPPA_MARGIN = 1e-6
_MAX_CROSSED = 4  # knots a gap may cross for its bound (more: sampled)


@jit
def _slack(t, c, pts):
    """The rounding slack of the bounds, from the largest coordinate (control points and
    cutter points) and the shortest knot span: ``(e_pos, e_d1, e_d2, usable)``, bounds of the
    float error of a position (with a distance to a segment), of C' and of C''."""
    m, d = pts.shape
    cmax = 0.0
    for i in range(c.shape[0]):
        for j in range(d):
            cmax = max(cmax, abs(c[i, j]))
    pmax = 0.0
    for i in range(m):
        for j in range(d):
            pmax = max(pmax, abs(pts[i, j]))
    hmin = np.inf
    for j in range(3, t.size - 4):
        h = t[j + 1] - t[j]
        if h > 0.0:
            hmin = min(hmin, h)
    e_pos = 64.0 * _EPS * (cmax + pmax)
    e_d1 = 64.0 * _EPS * cmax * 6.0 / hmin
    e_d2 = 256.0 * _EPS * cmax * 12.0 / (hmin * hmin)
    usable = cmax < np.inf and pmax < np.inf and hmin < np.inf and e_d2 < np.inf
    return e_pos, e_d1, e_d2, usable


@inline
def _second_max(t, c, d, ea, eb, n2a, n2b, span, e_d2, buf):
    """An upper bound of ``|C''|`` between two parameters in the intervals ``ea``, ``eb``
    where ``|C''|`` is ``n2a``, ``n2b`` (C'' is piecewise linear: its largest norm is at an
    end or at a knot between, each evaluated, plus the slack ``2 e_d2``); -1 where no bound
    is taken (outside the domain, nan, a repeated knot inside, more than
    :data:`_MAX_CROSSED` knots)."""
    if ea < 0 or eb < 0:
        return -1.0
    if ea > eb:
        ea, eb = eb, ea
    big_m = max(n2a, n2b)
    if not (big_m == big_m and span == span and eb - ea <= _MAX_CROSSED):
        return -1.0
    for j in range(ea + 1, eb + 1):  # the knots t[j] inside: C''(t[j])
        if t[j + 1] == t[j] or t[j] == t[j - 1]:
            return -1.0
        bb = _cubic_levels(t, j, t[j])
        _combine4(c, j - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 3)
        big_m = max(big_m, np.sqrt(_dot(buf, 3, 3, d)))
    if not big_m < np.inf:
        return -1.0
    return big_m + 2.0 * e_d2


@jit
def guards_bound(t, c, k, pts, uf, bow_check, kappa_check, allowance, kappa_allow):
    """:meth:`_RegionProblem.guards` of a plain cubic at the foot parameters ``uf`` (in the
    domain or nan): per segment the bow excess over ``allowance`` and the curvature mark
    (``max(v, 1e-12)`` where a sample exceeds ``kappa_allow``), nan -> inf; segments the
    bounds of the module docstring prove get a value ``<= 0`` instead of their sampled one.
    Returns ``(out, sure, proven)``: ``sure`` False where a sampled curvature verdict needs
    numpy's power (the caller then takes the three-stage path), ``proven`` the number of
    segments decided without sampling their bow."""
    m, d = pts.shape
    ns = m - 1
    lo_d = t[3]
    hi_d = t[t.size - 4]
    out = np.empty(max(ns, 0))
    buf = np.empty((4, d))
    e_pos, e_d1, e_d2, usable = _slack(t, c, pts)
    # position, C', C'' at each foot parameter (clipped): its interval, |C'|, |C''|, and the
    # curvature parts of the feet (the same floats as guards_raw's)
    xp = np.empty(m)
    ellp = np.empty(m, dtype=np.int64)
    posp = np.empty((m, d))
    n1p = np.empty(m)
    n2p = np.empty(m)
    s1p = np.empty(m)
    crp = np.empty(m)
    hint = 3
    for i in range(m):
        x = _clipped(uf[i], lo_d, hi_d)
        xp[i] = x
        ell = _find_interval(t, 3, x, hint)
        ellp[i] = ell
        if ell >= 0:
            hint = ell
            bb = _cubic_levels(t, ell, x)
            _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], buf, 0)
            _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 1)
            _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 2)
            for j in range(d):
                posp[i, j] = buf[0, j]
            s1p[i], crp[i] = _s1_cross2(buf, 1, 2, d)
            n1p[i] = np.sqrt(_dot(buf, 1, 1, d))
            n2p[i] = np.sqrt(_dot(buf, 2, 2, d))
        else:
            s1p[i] = np.nan
            crp[i] = np.nan
            n1p[i] = np.nan
            n2p[i] = np.nan
    proven = 0
    for i in range(ns):
        lo = uf[i]
        gap = uf[i + 1] - lo
        v = 0.0
        kv = True
        # ---- the bound of the segment: M over the gap, then the bow bound
        bow_done = False
        span = abs(xp[i + 1] - xp[i])
        big_m = -1.0
        if usable:
            big_m = _second_max(t, c, d, ellp[i], ellp[i + 1], n2p[i], n2p[i + 1], span, e_d2, buf)
        have_m = big_m >= 0.0
        end_a = end_b = slack = 0.0
        if bow_check and have_m:
            end_a = _segdist(posp, i, pts, i, d)
            end_b = _segdist(posp, i + 1, pts, i, d)
            ulp = 4.0 * _EPS * max(abs(xp[i]), abs(xp[i + 1]))
            slack = 2.0 * e_pos + (span + ulp) * ulp * (max(n1p[i], n1p[i + 1]) + e_d1 + big_m)
            bound = (max(end_a, end_b) + span * span * big_m / 8.0 + slack) * (1.0 + 1e-12)
            if bound <= allowance[i]:
                v = bound - allowance[i]  # <= 0: every bow sample is within the allowance
                bow_done = True
                proven += 1
        elif not bow_check and have_m:
            bow_done = True  # no bow: only the curvature decides the middle sample
        mid_done = False
        if kappa_check and bow_done:
            low = max(n1p[i], n1p[i + 1]) - big_m * span / 2.0 - 2.0 * e_d1
            if low > 1e-100:
                kb = big_m / (low * low)
                if kb * (1.0 + _KAPPA_MARGIN) <= kappa_allow:
                    mid_done = True
        s1m = np.nan
        crm = np.nan
        dm = np.nan
        need_mid = (bow_check and not bow_done) or (kappa_check and not mid_done)
        if need_mid:  # the middle sample: position (bow) and C', C'' (curvature), one evaluation
            xm = _clipped(lo + 0.5 * gap, lo_d, hi_d)
            ellm = _find_interval(t, 3, xm, hint)
            if ellm >= 0:
                hint = ellm
                bb = _cubic_levels(t, ellm, xm)
                _combine4(c, ellm - 3, d, bb[0], bb[1], bb[2], bb[3], buf, 0)
                if kappa_check:
                    _combine4(c, ellm - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 1)
                    _combine4(c, ellm - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 2)
                    s1m, crm = _s1_cross2(buf, 1, 2, d)
                dm = _segdist(buf, 0, pts, i, d)
        if bow_check and not bow_done and have_m and dm <= allowance[i]:
            # the quarter samples from the middle one: half the gap, a quarter of the bound
            half = span / 2.0
            bound = (max(max(end_a, end_b), dm) + half * half * big_m / 8.0 + slack) * (1.0 + 1e-12)
            if bound <= allowance[i]:
                v = bound - allowance[i]
                bow_done = True
                proven += 1
        if bow_check and not bow_done:
            worst = 0.0
            for q in range(3):
                if q == 1:
                    dq = dm
                else:
                    x = _clipped(lo + (0.25 if q == 0 else 0.75) * gap, lo_d, hi_d)
                    ell = _find_interval(t, 3, x, hint)
                    if ell >= 0:
                        hint = ell
                        _pos(t, c, x, ell, d, buf, 0)
                        dq = _segdist(buf, 0, pts, i, d)
                    else:
                        dq = np.nan
                worst = dq if q == 0 else _maximum(worst, dq)
            v = worst - allowance[i]
        if kappa_check:
            for q in range(3):
                if q == 1:
                    if mid_done:
                        continue
                    s1q, crq = s1m, crm
                else:
                    x = _clipped(lo + (0.0 if q == 0 else 1.0) * gap, lo_d, hi_d)
                    j = i if q == 0 else i + 1
                    if x == xp[j] and x != 0.0:  # the foot parameter's own C', C''
                        s1q, crq = s1p[j], crp[j]
                    else:
                        ell = _find_interval(t, 3, x, hint)
                        if ell >= 0:
                            hint = ell
                            bb = _cubic_levels(t, ell, x)
                            _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 1)
                            _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, 2)
                            s1q, crq = _s1_cross2(buf, 1, 2, d)
                        else:
                            s1q, crq = np.nan, np.nan
                ok, sure = _kappa_sure(s1q, crq, kappa_allow)
                if not sure:
                    return out, False, proven
                kv = kv and ok
            if not kv:
                v = _maximum(v, 1e-12)
        out[i] = np.inf if v != v else v
    return out, True, proven
