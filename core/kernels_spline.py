"""Compiled cubic B-spline evaluation for the kernels (numba, :mod:`.jit`): scipy's de Boor
recursion (``scipy.interpolate._dierckx``'s ``_find_interval`` and ``_deBoor_D``) with the same
operations in the same order, unrolled for cubics, and the scalar helpers the kernels share
(numpy's dot-product order, ``np.maximum``/``np.minimum``/``np.clip`` of floats, the parts of
:func:`~nurbspost.core.curve.curvature_of` before its power). Part of :mod:`.kernels`."""

from __future__ import annotations

import numpy as np

from .jit import inline, jit

@jit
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


@jit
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


@jit
def _std(hp, saved, xb, xa, x):
    """One term of a standard de Boor level (``_deBoor_D``): ``(h[n - 1], saved)``."""
    if xb == xa:
        return saved, 0.0
    w = hp / (xb - xa)
    return saved + w * (xb - x), w * (x - xa)


@jit
def _der(hp, saved, xb, xa, j):
    """One term of a derivative level of ``_deBoor_D``: ``(h[n - 1], saved)``."""
    if xb == xa:
        return saved, 0.0
    w = j * hp / (xb - xa)
    return saved - w, w


@jit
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


@jit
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


@jit
def _basis0(t, k, x, ell, h):
    """The 4 cubic B-splines at ``x`` into ``h`` (``_deBoor_D`` with k = 3, m = 0)."""
    h[0], h[1], h[2], h[3] = _cubic0(t, ell, x)


@jit
def _combine4(c, o, d, w0, w1, w2, w3, out, row):
    """``out[row, j] = sum_a c[o + a, j] w_a`` summed as scipy does (left to right from 0)."""
    for j in range(d):
        s = 0.0
        s = s + c[o, j] * w0
        s = s + c[o + 1, j] * w1
        s = s + c[o + 2, j] * w2
        s = s + c[o + 3, j] * w3
        out[row, j] = s


@jit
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


@jit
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


@jit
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


@inline
def _pos(t, c, x, ell, d, out, row):
    """``out[row, :d]``: the cubic at ``x`` in interval ``ell`` (>= 0)."""
    w0, w1, w2, w3 = _cubic0(t, ell, x)
    _combine4(c, ell - 3, d, w0, w1, w2, w3, out, row)


@jit
def _norm_diff(buf, row, pts, i, d):
    """``np.linalg.norm(buf[row] - pts[i])`` (left to right)."""
    acc = 0.0
    for j in range(d):
        e = buf[row, j] - pts[i, j]
        acc = e * e if j == 0 else acc + e * e
    return np.sqrt(acc)


@jit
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


@jit
def _maximum(x, y):
    """``np.maximum`` of two floats (nan propagates)."""
    if x != x:
        return x
    if y != y:
        return y
    return x if x >= y else y


@jit
def _minimum(x, y):
    """``np.minimum`` of two floats (nan propagates)."""
    if x != x:
        return x
    if y != y:
        return y
    return x if x <= y else y


@jit
def _clipped(x, lo, hi):
    return min(max(x, lo), hi) if x == x else x


@jit
def _kappa(s1, cross2, s1_15):
    return np.sqrt(cross2) / s1_15 if s1 > 0 else 0.0


@inline
def _d12_into(t, c, x, ell, d, buf, r1, r2):
    """First and second derivative of the cubic at ``x`` (interval ``ell`` >= 0) into rows
    ``r1, r2`` of ``buf``."""
    bb = _cubic_levels(t, ell, x)
    _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, r1)
    _combine4(c, ell - 3, d, bb[8], bb[9], bb[10], bb[11], buf, r2)


@inline
def _s1_cross2(buf, r1, r2, d):
    """``|C'|^2`` and ``max(|C'|^2 |C''|^2 - (C'.C'')^2, 0)`` as :func:`curvature_of`
    (before its power ``s1 ** 1.5``)."""
    a1 = _dot(buf, r1, r1, d)
    a2 = _dot(buf, r2, r2, d)
    a12 = _dot(buf, r1, r2, d)
    return a1, _maximum(a1 * a2 - a12 * a12, 0.0)


@jit
def curvature_parts(t, c, x, d):
    """The parts of :func:`~nurbspost.core.curve.curvature_of` before numpy's power at the
    parameters ``x`` (clipped to the domain, as :meth:`NurbsCurve.derivatives` clips them)
    of a cubic: ``s1 = |C'|^2`` and ``max(s1 |C''|^2 - (C'.C'')^2, 0)``, nan outside the
    domain (nan parameters), C' and C'' as scipy's ``evaluate_spline`` gives them.
    Returns ``(s1, cross2)``."""
    m = x.size
    lo = t[3]
    hi = t[t.size - 4]
    s1 = np.empty(m)
    cross2 = np.empty(m)
    buf = np.empty((3, d))
    hint = 3
    for i in range(m):
        xi = _clipped(x[i], lo, hi)
        ell = _find_interval(t, 3, xi, hint)
        if ell < 0:
            s1[i] = np.nan
            cross2[i] = np.nan
            continue
        hint = ell
        _d12_into(t, c, xi, ell, d, buf, 1, 2)
        s1[i], cross2[i] = _s1_cross2(buf, 1, 2, d)
    return s1, cross2
