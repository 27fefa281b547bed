"""The anchors of the sweep (:mod:`nurbspost.core.sweep`): element ends both paths share, matched
in order; they map arc length on one path piecewise linearly onto the other."""

from __future__ import annotations

import numpy as np

from .sampled import SampledPath

ANCHOR_MM = 1e-6
"""Element ends of both paths closer than this (every axis) are anchors."""


def anchors(a: SampledPath, b: SampledPath) -> tuple[np.ndarray, np.ndarray]:
    """Vertex indices ``(ia, ib)``, both strictly increasing, of element ends of ``a`` and
    ``b`` at the same point (within :data:`ANCHOR_MM`), matched in order, plus both paths'
    first and last vertex.

    Vectorised: quantised keys; a point that occurs once in ``b`` is matched first (then a
    strictly increasing subsequence: isolated outliers dropped, then a running maximum); a
    point that occurs several times in ``b`` (a pass repeated, a path that comes back) is
    matched to the occurrence nearest, in arc length, to where those first anchors map it;
    then the increasing subsequence of all of them."""
    na, nb = len(a), len(b)
    if na == 0 or nb == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    ia = np.flatnonzero(a.node)
    ib = np.flatnonzero(b.node)
    ka = _keys(a.verts[ia])
    kb = _keys(b.verts[ib])
    order = np.argsort(kb, kind="stable")
    ks, ps = kb[order], ib[order]
    lo = np.searchsorted(ks, ka, "left")
    hi = np.searchsorted(ks, ka, "right")
    have = hi > lo
    cand = np.where(have, ps[np.minimum(lo, len(ps) - 1)], -1)
    multi = (hi - lo) > 1
    one = have & ~multi
    xa, xb = _increasing(a, b, ia[one], cand[one], na, nb)
    if multi.any():
        sa, sb = a.cum_length, b.cum_length
        mi = np.flatnonzero(multi)
        s_exp = np.interp(sa[ia[mi]], sa[xa], sb[xb])
        group = np.cumsum(np.concatenate([[1], ks[1:] != ks[:-1]])) - 1
        big = float(sb[-1]) + 1.0
        comp = group * big + sb[ps]           # by group, then arc length (positions sorted)
        g = group[lo[mi]]
        at = np.searchsorted(comp, g * big + s_exp, "left")
        at = np.clip(at, lo[mi], hi[mi] - 1)
        before = np.maximum(at - 1, lo[mi])
        pick = np.where(np.abs(sb[ps[before]] - s_exp) < np.abs(sb[ps[at]] - s_exp), before, at)
        cand[mi] = ps[pick]
        sel = cand >= 0
        xa, xb = _increasing(a, b, ia[sel], cand[sel], na, nb)
    return xa, xb


def _increasing(a, b, xa, xb, na, nb):
    """The exact ones of the candidate pairs, as a strictly increasing subsequence, with both
    paths' ends."""
    exact = np.all(np.abs(a.verts[xa] - b.verts[xb]) <= ANCHOR_MM, axis=1)
    xa, xb = xa[exact], xb[exact]
    for _ in range(2):   # drop anchors out of order with a neighbour (isolated outliers)
        if len(xb) < 3:
            break
        up = np.concatenate([[True], xb[1:] > xb[:-1]])
        down = np.concatenate([xb[:-1] < xb[1:], [True]])
        ok = up & down
        xa, xb = xa[ok], xb[ok]
    keep = np.ones(len(xb), dtype=bool)
    if len(xb):
        run = np.maximum.accumulate(xb)
        keep[1:] = xb[1:] > run[:-1]
    xa, xb = xa[keep], xb[keep]
    inner = (xa > 0) & (xa < na - 1) & (xb > 0) & (xb < nb - 1)
    xa = np.concatenate([[0], xa[inner], [na - 1]])
    xb = np.concatenate([[0], xb[inner], [nb - 1]])
    if na == 1 or nb == 1:
        return xa[:1].astype(np.int64), xb[:1].astype(np.int64)
    return xa.astype(np.int64), xb.astype(np.int64)


KEY_LIMIT = float(1 << 62)
"""Quantised coordinates up to this (in units of :data:`ANCHOR_MM`, ~4.6e12 mm) are keyed by
their integer; beyond it (and inf, nan) by the bits of the float itself."""


def _keys(v) -> np.ndarray:
    """One int64 key per point (rows of ``v``): equal points have equal keys (a key is
    only a candidate: :func:`_increasing` checks every pair exactly). Each coordinate is
    quantised to :data:`ANCHOR_MM`; a coordinate whose quantum exceeds :data:`KEY_LIMIT`
    (|x| > 4.6e12 mm, where float64's own spacing is already coarser than 1 nm times
    several hundred), or is not finite, is keyed by its float's bits (``-0.0`` as ``0.0``)
    instead of a cast that would overflow int64."""
    q = np.round(v / ANCHOR_MM) + 0.0          # + 0.0: -0.0 becomes 0.0
    small = np.abs(q) < KEY_LIMIT              # False for nan
    if small.all():
        k = q.astype(np.int64)
    else:
        k = np.where(small, q, 0.0).astype(np.int64)
        k = np.where(small, k, np.ascontiguousarray(q).view(np.int64))
    return k[:, 0] * np.int64(1000003) ^ k[:, 1] * np.int64(998244353) ^ k[:, 2]
