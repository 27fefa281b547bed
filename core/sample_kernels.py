"""Chord sampling of many cubic NURBS in a few compiled calls, bit for bit the numpy code.

``verify`` samples every curve of the fitted program once
(:meth:`nurbspost.core.sampled.PathBuilder.element`): :meth:`NurbsCurve.sample_by_chord`
(a pilot of 16 steps per knot span, the steps each span needs for its sagitta bound, the
points there) and the chord-error bound of each chord (:func:`nurbspost.core.sampled._chord_sag`:
``L^2 kappa / 8`` with ``kappa`` the largest curvature at the chord's ends and middle). In
numpy that is about 6 spline evaluations and 20 small array calls per curve, ~0.4 ms of
per-call overhead for a curve of ~250 samples. :func:`sample_cubics` does it for a batch of
plain (non-rational) cubic curves at once: five compiled loops over all the batch's spans and
samples, and numpy's own ``s1 ** 1.5`` between them (numpy's power may be vectorised
differently from the C library's, so it stays numpy's).

Same floats, operation by operation: scipy's de Boor evaluation
(:mod:`nurbspost.core.kernels_spline`: ``_find_interval``, ``_cubic_levels``, ``_combine4``), the
clip of the parameters to the domain, ``einsum``'s order for the dot products of the
curvature, ``norm`` summed left to right, numpy's pairwise sum of a pilot span's 16 chord
lengths (eight lanes, ``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``), ``ceil`` and
``clip`` of the steps, the steps ``j * step + t_i`` of ``_span_steps``, ``maximum`` with nan
propagated. A curve whose numbers leave the ordinary case (a nan, a step count beyond int64, a
zero step: numpy's special cases) is flagged and sampled by the numpy code instead.
``tests/test_sample_kernels.py`` compares both paths bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import inline, jit
from .kernels import ENABLED  # noqa: F401  (True when the loops here are used)
from .kernels_spline import _combine4, _cubic0, _cubic_levels, _find_interval, _kappa, _maximum

PILOT = 16
"""Pilot steps per knot span (:meth:`NurbsCurve.sample_by_chord`)."""
_LIN = np.linspace(0, 1, PILOT + 1)


@jit
def _spans(T, kofs, tofs):
    """Distinct knots in each curve's domain (``np.unique`` of the knots in ``[a, b]``: the
    values ``T[3 .. len - 4]`` of a cubic's clamped knot vector) into one array; ``tofs``
    (n + 1) gets their offsets. Returns the array (room for every knot)."""
    out = np.empty(T.size)
    r = 0
    for i in range(kofs.size - 1):
        o, e = kofs[i], kofs[i + 1]
        tofs[i] = r
        for q in range(o + 3, e - 3):
            v = T[q]
            if q == o + 3 or v != out[r - 1]:
                out[r] = v
                r += 1
    tofs[kofs.size - 1] = r
    return out


@inline
def _curv_parts(t, c, x, ell, buf):
    """``|C'|^2`` and ``max(|C'|^2 |C''|^2 - (C'.C'')^2, 0)`` at ``x`` as
    :func:`~nurbspost.core.curve.curvature_of` computes them (einsum's two lanes: columns 0
    and 2, then column 1), and the point into ``buf[0]``."""
    bb = _cubic_levels(t, ell, x)
    _combine4(c, ell - 3, 3, bb[0], bb[1], bb[2], bb[3], buf, 0)
    _combine4(c, ell - 3, 3, bb[4], bb[5], bb[6], bb[7], buf, 1)
    _combine4(c, ell - 3, 3, bb[8], bb[9], bb[10], bb[11], buf, 2)
    s1 = (buf[1, 0] * buf[1, 0] + buf[1, 2] * buf[1, 2]) + buf[1, 1] * buf[1, 1]
    s2 = (buf[2, 0] * buf[2, 0] + buf[2, 2] * buf[2, 2]) + buf[2, 1] * buf[2, 1]
    s12 = (buf[1, 0] * buf[2, 0] + buf[1, 2] * buf[2, 2]) + buf[1, 1] * buf[2, 1]
    return s1, _maximum(s1 * s2 - s12 * s12, 0.0)


@jit
def _pilot(T, kofs, C, cofs, tu, tofs, lin, flag):
    """Per span of every curve the length of its 16-step pilot polyline (summed as numpy's
    pairwise ``sum``), and per pilot point ``|C'|^2`` and the cross part of the curvature."""
    ns = tofs[tofs.size - 1] - (tofs.size - 1)        # spans: distinct knots - 1 per curve
    seg = np.empty(ns)
    s1 = np.empty(ns * 17)
    cr = np.empty(ns * 17)
    buf = np.empty((3, 3))
    pts = np.empty((17, 3))
    lens = np.empty(16)
    for i in range(kofs.size - 1):
        t = T[kofs[i]:kofs[i + 1]]
        c = C[cofs[i]:cofs[i + 1]]
        a = t[3]
        b = t[t.size - 4]
        hint = 3
        for s in range(tofs[i] - i, tofs[i + 1] - i - 1):
            t0 = tu[s + i]
            width = tu[s + i + 1] - t0
            for j in range(17):
                x = t0 + width * lin[j]
                x = min(max(x, a), b)
                ell = _find_interval(t, 3, x, hint)
                if ell < 0:
                    flag[i] = True
                    ell = 3
                hint = ell
                s1[s * 17 + j], cr[s * 17 + j] = _curv_parts(t, c, x, ell, buf)
                pts[j, 0], pts[j, 1], pts[j, 2] = buf[0, 0], buf[0, 1], buf[0, 2]
            for j in range(16):
                dx = pts[j + 1, 0] - pts[j, 0]
                dy = pts[j + 1, 1] - pts[j, 1]
                dz = pts[j + 1, 2] - pts[j, 2]
                lens[j] = math.sqrt((dx * dx + dy * dy) + dz * dz)
            r0, r1, r2, r3 = lens[0] + lens[8], lens[1] + lens[9], lens[2] + lens[10], lens[3] + lens[11]
            r4, r5, r6, r7 = lens[4] + lens[12], lens[5] + lens[13], lens[6] + lens[14], lens[7] + lens[15]
            seg[s] = 0.0 + (((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)))
    return seg, s1, cr


@jit
def _steps(tu, tofs, seg, s1, cr, s1_15, tol, max_points, flag):
    """Steps per span (``ceil(seg sqrt(max(kappa, 1e-300) / (8 tol)))`` clipped to
    ``[1, max(1, max_points // spans)]``) and the sample count of every curve (``sum + 1``);
    a curve with a nan, a count beyond int64 or a zero step is flagged (numpy's special
    cases: the numpy code samples it)."""
    n = tofs.size - 1
    need = np.ones(seg.size, dtype=np.int64)
    count = np.zeros(n + 1, dtype=np.int64)
    eight = 8.0 * tol
    for i in range(n):
        lo, hi = tofs[i] - i, tofs[i + 1] - i - 1
        cap = max(1, max_points // max(1, hi - lo))
        total = 1
        for s in range(lo, hi):
            kap = _kappa(s1[s * 17], cr[s * 17], s1_15[s * 17])
            for j in range(1, 17):
                kap = _maximum(kap, _kappa(s1[s * 17 + j], cr[s * 17 + j], s1_15[s * 17 + j]))
            v = np.ceil(seg[s] * np.sqrt(_maximum(kap, 1e-300) / eight))
            if not (-4.0e18 < v < 4.0e18):
                flag[i] = True
                q = 1
            else:
                q = min(max(int(v), 1), cap)
            if (tu[s + i + 1] - tu[s + i]) / q == 0.0:
                flag[i] = True          # linspace's denormal-step case
            need[s] = q
            total += q
        count[i + 1] = count[i] + (1 if flag[i] else total)
    return need, count


@jit
def _samples(T, kofs, C, cofs, tu, tofs, need, count, flag):
    """The sample parameters of every curve (``j * step + t_s`` per span, then ``b``), the
    points there, and ``|C'|^2`` and the cross part at the samples and the chord middles."""
    m = count[count.size - 1]
    u = np.empty(m)
    pts = np.empty((m, 3))
    s1u = np.empty(m)
    cru = np.empty(m)
    s1m = np.empty(m)
    crm = np.empty(m)
    buf = np.empty((3, 3))
    for i in range(kofs.size - 1):
        r = count[i]
        if flag[i]:
            u[r] = 0.0
            s1u[r] = cru[r] = s1m[r] = crm[r] = 0.0
            pts[r, 0] = pts[r, 1] = pts[r, 2] = 0.0
            continue
        t = T[kofs[i]:kofs[i + 1]]
        c = C[cofs[i]:cofs[i + 1]]
        a = t[3]
        b = t[t.size - 4]
        for s in range(tofs[i] - i, tofs[i + 1] - i - 1):
            lo = tu[s + i]
            q = need[s]
            step = (tu[s + i + 1] - lo) / q
            for j in range(q):
                u[r] = float(j) * step + lo
                r += 1
        u[r] = b
        hint = 3
        for q in range(count[i], count[i + 1]):
            x = min(max(u[q], a), b)
            ell = _find_interval(t, 3, x, hint)
            hint = ell
            s1u[q], cru[q] = _curv_parts(t, c, x, ell, buf)
            pts[q, 0], pts[q, 1], pts[q, 2] = buf[0, 0], buf[0, 1], buf[0, 2]
        hint = 3
        for q in range(count[i], count[i + 1] - 1):
            x = 0.5 * (u[q] + u[q + 1])
            x = min(max(x, a), b)
            ell = _find_interval(t, 3, x, hint)
            hint = ell
            s1m[q], crm[q] = _curv_parts(t, c, x, ell, buf)
        s1m[count[i + 1] - 1] = crm[count[i + 1] - 1] = 0.0
    return u, pts, s1u, cru, s1m, crm


@jit
def _sags(pts, count, s1u, cru, s1u_15, s1m, crm, s1m_15):
    """Chord-error bound of every chord (``chord ** 2 * kappa / 8 + 1e-12``, ``kappa`` the
    ``maximum`` of the curvature at its start, middle and end); the last sample of each curve
    (no chord) gets 0."""
    m = pts.shape[0]
    sag = np.zeros(m)
    for i in range(count.size - 1):
        for q in range(count[i], count[i + 1] - 1):
            dx = pts[q + 1, 0] - pts[q, 0]
            dy = pts[q + 1, 1] - pts[q, 1]
            dz = pts[q + 1, 2] - pts[q, 2]
            chord = math.sqrt((dx * dx + dy * dy) + dz * dz)
            k0 = _kappa(s1u[q], cru[q], s1u_15[q])
            km = _kappa(s1m[q], crm[q], s1m_15[q])
            k1 = _kappa(s1u[q + 1], cru[q + 1], s1u_15[q + 1])
            kap = _maximum(_maximum(k0, km), k1)
            sag[q] = chord * chord * kap / 8.0 + 1e-12
    return sag


@jit
def _end(t, c):
    b = t[t.size - 4]
    ell = _find_interval(t, 3, b, 3)
    out = np.empty((1, 3))
    w0, w1, w2, w3 = _cubic0(t, ell, b)
    _combine4(c, ell - 3, 3, w0, w1, w2, w3, out, 0)
    return out[0]


def end_point(t, c) -> np.ndarray:
    """The end point (3,) of a plain cubic 3-D curve with knots ``t`` and homogeneous
    coefficients ``c``: the last point :func:`sample_cubics` gives it (and scipy's)."""
    return _end(t, c)


def sample_cubics(tcks, tol: float, max_points: int = 1_000_000):
    """Sample plain cubic curves (``(knots, homogeneous coefficients (n, 4), 3)`` each, as
    :meth:`NurbsCurve.kernel_tck` gives them) as ``PathBuilder.element`` does, all at once.

    Returns ``(u, pts, sag, count, flag)``: curve ``i``'s parameters ``u[count[i]:count[i +
    1]]``, points ``pts[...]`` (m, 3) and chord bounds ``sag[count[i]:count[i + 1] - 1]``
    exactly as ``sample_by_chord(tol, max_points)`` and ``_chord_sag`` give them; where
    ``flag[i]`` the curve left the ordinary case and the caller samples it by the numpy code
    (its one row here is a placeholder)."""
    n = len(tcks)
    lens = np.fromiter((len(t[0]) for t in tcks), dtype=np.int64, count=n)
    clen = np.fromiter((len(t[1]) for t in tcks), dtype=np.int64, count=n)
    kofs = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(lens, out=kofs[1:])
    cofs = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(clen, out=cofs[1:])
    T = np.concatenate([t[0] for t in tcks])
    C = np.concatenate([t[1] for t in tcks])
    tofs = np.empty(n + 1, dtype=np.int64)
    tu = _spans(T, kofs, tofs)
    flag = np.zeros(n, dtype=np.bool_)
    seg, s1, cr = _pilot(T, kofs, C, cofs, tu, tofs, _LIN, flag)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s1_15 = s1 ** 1.5
    need, count = _steps(tu, tofs, seg, s1, cr, s1_15, float(tol), int(max_points), flag)
    u, pts, s1u, cru, s1m, crm = _samples(T, kofs, C, cofs, tu, tofs, need, count, flag)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s1u_15 = s1u ** 1.5
        s1m_15 = s1m ** 1.5
    sag = _sags(pts, count, s1u, cru, s1u_15, s1m, crm, s1m_15)
    return u, pts, sag, count, flag
