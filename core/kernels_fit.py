"""Compiled checks of one candidate curve (numba, :mod:`.jit`): Newton foot points
(:meth:`~nurbspost.core.curve.NurbsCurve.project`), a region's foot points and its bow and
curvature guards (:class:`~nurbspost.core.fit_problem._RegionProblem`), knot removal's
between test. Each the numpy code's operations in the same order. Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import jit
from .kernels_spline import (_combine4, _cubic_levels, _d12_into, _dot, _eval_point, _find_interval,
                             _maximum, _norm_diff, _pos, _s1_cross2, _segdist, _clipped)


# rows of the scratch buffer of the Newton iteration
_C0, _C1, _C2, _N0, _N1, _N2, _R, _RN = 0, 1, 2, 3, 4, 5, 6, 7


@jit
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


@jit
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


@jit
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


@jit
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


@jit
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


@jit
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


@jit
def between_parameters(u):
    """A quarter, the half and three quarters between consecutive ``u``: all quarters, then
    the halves, then the three quarters (``lo + f (hi - lo)``)."""
    n = u.size - 1
    us = np.empty(3 * n)
    for f in range(3):
        fr = 0.25 * (f + 1)
        for i in range(n):
            us[f * n + i] = u[i] + fr * (u[i + 1] - u[i])
    return us


@jit
def between_points(t, c, u):
    """:func:`~nurbspost.core.knots._between_reference_of` after its interpolant (knots ``t``,
    homogeneous coefficients ``c`` of a cubic): the parameters at a quarter, the half and
    three quarters between consecutive ``u`` (all quarters, then the halves, then the three
    quarters, ``lo + f (hi - lo)``), the curve's points there and its unit tangents
    (``C' / np.linalg.norm(C')``), where the speed is positive. The parameters are clamped to
    the domain for the evaluation as :meth:`~nurbspost.core.curve.NurbsCurve.derivatives`
    clamps them; the unclamped ones are returned."""
    n = u.size - 1
    d = c.shape[1] - 1
    m = 3 * n
    us = between_parameters(u)
    lo = t[3]
    hi = t[t.size - 4]
    p0 = np.empty((m, d))
    tan = np.empty((m, d))
    keep = np.empty(m, dtype=np.int64)
    h = np.empty(8)
    buf = np.empty((1, d))
    ell = 3
    r = 0
    for i in range(m):
        x = min(max(us[i], lo), hi)
        ell2 = _find_interval(t, 3, x, ell)
        if ell2 >= 0:
            ell = ell2
        _eval_point(t, c, 3, x, 1, d, ell2, h, buf, 0)
        acc = 0.0
        for j in range(d):
            acc = buf[0, j] * buf[0, j] if j == 0 else acc + buf[0, j] * buf[0, j]
        speed = np.sqrt(acc)
        if not speed > 0:
            continue
        for j in range(d):
            tan[r, j] = buf[0, j] / speed
        _eval_point(t, c, 3, x, 0, d, ell2, h, p0, r)
        keep[r] = i
        r += 1
    out = np.empty(r)
    for j in range(r):
        out[j] = us[keep[j]]
    return out, p0[:r].copy(), tan[:r].copy()
