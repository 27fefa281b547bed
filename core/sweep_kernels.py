"""The sweep's band search (:func:`nurbspost.core.sweep._band_min` with its two cost functions)
compiled with numba, bit for bit the numpy code it replaces.

The sweep measures every point against a band of ``2 * band + 1`` chords around its mapped
position and moves the band along while the least value lies at an edge. In numpy that is a
few dozen array operations per band step over all points (~0.3 s CPU per 10^5 points); here it
is one loop per point. The arithmetic is the numpy code's, operation by operation and in the
same order: :func:`~nurbspost.core.distance.segment_distances` (``einsum`` sums the three
products as ``(x0 y0 + x2 y2) + x1 y1``, ``norm`` as ``(x0^2 + x1^2) + x2^2``), ``clip``,
``minimum``, the first least value as ``argmin``; no fast-math. So the figures are the same
floats with and without numba (``tests/test_sweep_kernels.py`` compares both bit for bit).
numba is optional (:mod:`nurbspost.core.kernels`: ``ENABLED``, ``NURBSPOST_JIT=0``); it is
imported and the kernels compiled (or loaded from numba's cache) at the first call.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .kernels import ENABLED

__all__ = ["ENABLED", "band_min", "path_levels", "global_nearest", "search_right"]

_built = False
_lock = threading.Lock()


def _build() -> None:
    """Replace the kernels of this module by numba dispatchers (once; thread-safe: the
    sweep's two checks may start in two threads at once)."""
    if _built:
        return
    with _lock:
        _build_locked()


def _build_locked() -> None:
    global _built, ENABLED, _chord_cost, _band_one, _band_min_kernel, _path_levels, _mx, _mn
    global _segdist, _global_kernel, _box_gap, _vdist, _search_kernel
    if _built:
        return
    try:
        import numba
    except ImportError:  # pragma: no cover - kernels.ENABLED saw it, the import failed
        ENABLED = False
        return
    opts = dict(cache=True, nogil=True, error_model="numpy")
    _chord_cost = numba.njit(inline="always", **opts)(_chord_cost)
    _band_one = numba.njit(inline="always", **opts)(_band_one)
    _mx = numba.njit(inline="always", **opts)(_mx)
    _mn = numba.njit(inline="always", **opts)(_mn)
    _band_min_kernel = numba.njit(**opts)(_band_min_kernel)
    _path_levels = numba.njit(**opts)(_path_levels)
    _segdist = numba.njit(inline="always", **opts)(_segdist)
    _vdist = numba.njit(inline="always", **opts)(_vdist)
    _box_gap = numba.njit(inline="always", **opts)(_box_gap)
    _global_kernel = numba.njit(**opts)(_global_kernel)
    _search_kernel = numba.njit(**opts)(_search_kernel)
    _built = True


def _segdist(px, py, pz, verts, j):
    """:func:`~nurbspost.core.distance.segment_distances` of the point to chord ``j``."""
    ax, ay, az = verts[j, 0], verts[j, 1], verts[j, 2]
    abx, aby, abz = verts[j + 1, 0] - ax, verts[j + 1, 1] - ay, verts[j + 1, 2] - az
    ll = (abx * abx + abz * abz) + aby * aby
    pax, pay, paz = px - ax, py - ay, pz - az
    num = (pax * abx + paz * abz) + pay * aby
    s = num / (ll if ll > 0 else 1.0)
    s = min(max(s, 0.0), 1.0)
    qx = px - (ax + s * abx)
    qy = py - (ay + s * aby)
    qz = pz - (az + s * abz)
    return math.sqrt((qx * qx + qy * qy) + qz * qz)


def _chord_cost(px, py, pz, verts, valid, sag, j, vertex_exact):
    d = _segdist(px, py, pz, verts, j) + sag[j]
    if vertex_exact:
        ax, ay, az = px - verts[j, 0], py - verts[j, 1], pz - verts[j, 2]
        da = math.sqrt((ax * ax + ay * ay) + az * az)
        dx, dy, dz = px - verts[j + 1, 0], py - verts[j + 1, 1], pz - verts[j + 1, 2]
        db = math.sqrt((dx * dx + dy * dy) + dz * dz)
        d = min(d, min(da, db))
    if not valid[j]:
        d = np.inf
    return d


def _vdist(px, py, pz, verts, v):
    """The point's distance to vertex ``v`` (as :func:`_chord_cost` measures a chord's ends)."""
    ax, ay, az = px - verts[v, 0], py - verts[v, 1], pz - verts[v, 2]
    return math.sqrt((ax * ax + ay * ay) + az * az)


def _band_one(px, py, pz, verts, valid, sag, center, band, steps, vertex_exact):
    """``(value, chord)`` of one point: the band search of ``_band_min``. Within a band each
    chord's cost is :func:`_chord_cost`'s, computed once per chord (a chord the clamp at a
    path end repeats has the same cost) and, with ``vertex_exact``, each vertex distance once
    (chord ``j``'s end is chord ``j + 1``'s start: the same operations, the same float)."""
    n_chords = verts.shape[0] - 1
    width = 2 * band + 1
    b = np.inf
    a = 0
    for _ in range(steps):
        vk = 0.0
        jk = 0
        k = 0
        pj = -2                        # the chord before in this band, its cost, its end's
        pd = 0.0                       # distance
        pdb = 0.0
        for o in range(width):
            j = center - band + o
            if j < 0:
                j = 0
            elif j > n_chords - 1:
                j = n_chords - 1
            if j == pj:
                d = pd
            elif vertex_exact:
                d = _segdist(px, py, pz, verts, j) + sag[j]
                da = pdb if j == pj + 1 else _vdist(px, py, pz, verts, j)
                db = _vdist(px, py, pz, verts, j + 1)
                d = min(d, min(da, db))
                if not valid[j]:
                    d = np.inf
                pdb = db
            else:
                d = _chord_cost(px, py, pz, verts, valid, sag, j, False)
            pj, pd = j, d
            if o == 0 or d < vk:
                vk, jk, k = d, j, o
        if not vk < b:
            break
        b, a = vk, jk
        lo = center - band
        hi = center + band
        at_edge = ((k == 0 and max(lo, 0) > 0)
                   or (k == width - 1 and min(hi, n_chords - 1) < n_chords - 1))
        if not (at_edge and math.isfinite(vk)):
            break
        center = jk
    return b, a


def _band_min_kernel(points, verts, valid, sag, j0, band, steps, vertex_exact, best, arg):
    for i in range(points.shape[0]):
        best[i], arg[i] = _band_one(points[i, 0], points[i, 1], points[i, 2], verts, valid,
                                    sag, j0[i], band, steps, vertex_exact)


def _mx(x, y):
    """``np.maximum`` of two floats (nan propagates)."""
    if x != x:
        return x
    if y != y:
        return y
    return x if x >= y else y


def _mn(x, y):
    """``np.minimum`` of two floats (nan propagates)."""
    if x != x:
        return x
    if y != y:
        return y
    return x if x <= y else y


def _path_levels(pverts, vc, dv, qv, verts, valid, sag, floor, limit, eps, max_levels, chunk,
                 band, steps, out):
    """The bisection of :func:`nurbspost.core.sweep.path_deviation` (chords ``vc`` of the
    checked path in chunks of ``chunk``, level by level, the running maximum ``floor``
    raised after each level's middles), its figures into ``out``. Returns the floor."""
    nvc = vc.size
    for lo in range(0, nvc, chunk):
        n = min(chunk, nvc - lo)
        p0 = np.empty((n, 3))
        p1 = np.empty((n, 3))
        d0 = np.empty(n)
        d1 = np.empty(n)
        j0 = np.empty(n, dtype=np.int64)
        j1 = np.empty(n, dtype=np.int64)
        ow = np.empty(n, dtype=np.int64)
        for i in range(n):
            c = vc[lo + i]
            for q in range(3):
                p0[i, q] = pverts[c, q]
                p1[i, q] = pverts[c + 1, q]
            d0[i], d1[i], j0[i], j1[i], ow[i] = dv[c], dv[c + 1], qv[c], qv[c + 1], c
        for level in range(max_levels + 1):
            is_open = np.zeros(n, dtype=np.bool_)
            m = 0
            for i in range(n):
                dx = p1[i, 0] - p0[i, 0]
                dy = p1[i, 1] - p0[i, 1]
                dz = p1[i, 2] - p0[i, 2]
                length = math.sqrt((dx * dx + dy * dy) + dz * dz)
                c1 = _chord_cost(p1[i, 0], p1[i, 1], p1[i, 2], verts, valid, sag, j0[i], False)
                c0 = _chord_cost(p0[i, 0], p0[i, 1], p0[i, 2], verts, valid, sag, j1[i], False)
                ub = _mn(_mn(_mx(d0[i], c1), _mx(c0, d1[i])), 0.5 * (d0[i] + d1[i] + length))
                ends = _mx(d0[i], d1[i])
                op = (ub > ends + eps) and (ub > floor) and (ends <= limit)
                if level == max_levels:
                    op = False
                if op:
                    is_open[i] = True
                    m += 1
                else:
                    out[ow[i]] = _mx(out[ow[i]], ub)
            if m == 0:
                break
            q0 = np.empty((2 * m, 3))
            q1 = np.empty((2 * m, 3))
            e0 = np.empty(2 * m)
            e1 = np.empty(2 * m)
            k0 = np.empty(2 * m, dtype=np.int64)
            k1 = np.empty(2 * m, dtype=np.int64)
            ow2 = np.empty(2 * m, dtype=np.int64)
            r = 0
            top = 0.0
            for i in range(n):
                if not is_open[i]:
                    continue
                mx = 0.5 * (p0[i, 0] + p1[i, 0])
                my = 0.5 * (p0[i, 1] + p1[i, 1])
                mz = 0.5 * (p0[i, 2] + p1[i, 2])
                dm, jm = _band_one(mx, my, mz, verts, valid, sag, j0[i], band, steps, False)
                if dm <= limit and dm > top:
                    top = dm
                for q in range(3):
                    q0[r, q] = p0[i, q]
                    q1[r, q] = p1[i, q]
                q1[r, 0], q1[r, 1], q1[r, 2] = mx, my, mz
                q0[m + r, 0], q0[m + r, 1], q0[m + r, 2] = mx, my, mz
                for q in range(3):
                    q1[m + r, q] = p1[i, q]
                e0[r], e1[r], k0[r], k1[r] = d0[i], dm, j0[i], jm
                e0[m + r], e1[m + r], k0[m + r], k1[m + r] = dm, d1[i], jm, j1[i]
                ow2[r] = ow2[m + r] = ow[i]
                r += 1
            if top > floor:
                floor = top
            p0, p1, d0, d1, j0, j1, ow = q0, q1, e0, e1, k0, k1, ow2
            n = 2 * m
    return floor


def band_min(points, path, j0, band: int, steps: int, vertex_exact: bool):
    """``(value, chord)`` of :func:`nurbspost.core.sweep._band_min` for the cost of
    ``point_deviation`` (``vertex_exact``: a chord's ends count with their exact distance) or
    of ``_local_nearest``, compiled (call only when :data:`ENABLED`)."""
    if not _built:
        _build()
    m = len(points)
    best = np.empty(m)
    arg = np.empty(m, dtype=np.int64)
    _band_min_kernel(np.ascontiguousarray(points, dtype=float), path.verts, path.valid,
                     path.sag, np.ascontiguousarray(j0, dtype=np.int64), band, steps,
                     vertex_exact, best, arg)
    return best, arg


def path_levels(path, vc, dv, qv, ref, floor, limit, eps, max_levels, chunk, band, steps):
    """The figures per chord (``out``, len(path) - 1) of the bisection of
    :func:`nurbspost.core.sweep.path_deviation`, compiled (call only when :data:`ENABLED`)."""
    if not _built:
        _build()
    out = np.zeros(len(path) - 1)
    _path_levels(path.verts, np.ascontiguousarray(vc, dtype=np.int64), dv,
                 np.ascontiguousarray(qv, dtype=np.int64), ref.verts, ref.valid, ref.sag,
                 float(floor), float(limit), float(eps), int(max_levels), int(chunk), band,
                 steps, out)
    return out


def _global_kernel(pts, verts, valid, sag, bound, part, block, best, arg):
    nc = verts.shape[0] - 1
    nb = (nc + block - 1) // block
    lo_box = np.empty((nb, 3))
    hi_box = np.empty((nb, 3))
    live = np.zeros(nb, dtype=np.bool_)
    for b in range(nb):
        lo = b * block
        hi = min(nc, lo + block)
        for q in range(3):
            mn = verts[lo, q]
            mx = mn
            for v in range(lo + 1, hi + 1):
                x = verts[v, q]
                if x < mn:
                    mn = x
                if x > mx:
                    mx = x
            lo_box[b, q] = mn
            hi_box[b, q] = mx
        for j in range(lo, hi):
            if valid[j]:
                live[b] = True
                break
    bpp = part // block                      # blocks per part
    npart = (nb + bpp - 1) // bpp
    part_lo = np.empty((npart, 3))
    part_hi = np.empty((npart, 3))
    for p in range(npart):
        for q in range(3):
            part_lo[p, q] = np.inf
            part_hi[p, q] = -np.inf
        for b in range(p * bpp, min(nb, p * bpp + bpp)):
            for q in range(3):
                part_lo[p, q] = min(part_lo[p, q], lo_box[b, q])
                part_hi[p, q] = max(part_hi[p, q], hi_box[b, q])
    for i in range(pts.shape[0]):
        px, py, pz = pts[i, 0], pts[i, 1], pts[i, 2]
        lim = bound[i]
        bi = np.inf
        ai = 0
        for p in range(npart):
            if _box_gap(px, py, pz, part_lo, part_hi, p) - 1e-9 > lim:
                continue         # every chord of the part is farther than what counts
            lo = p * part
            hi = min(nc, lo + part)
            dmin = np.inf
            jmin = -1
            for b in range(p * bpp, min(nb, p * bpp + bpp)):
                if not live[b]:
                    continue
                if _box_gap(px, py, pz, lo_box, hi_box, b) - 1e-9 > min(dmin, lim):
                    continue     # every chord of the block is farther than what counts
                for j in range(b * block, min(hi, b * block + block)):
                    if valid[j]:
                        d = _segdist(px, py, pz, verts, j)
                        if d < dmin:
                            dmin, jmin = d, j
            if jmin < 0:
                continue
            ub = dmin + sag[jmin]
            if ub < bi:
                bi, ai = ub, jmin
        best[i] = bi
        arg[i] = ai


def _box_gap(px, py, pz, lo, hi, b):
    """Distance of the point to box ``b`` (0 inside)."""
    gx = max(max(lo[b, 0] - px, px - hi[b, 0]), 0.0)
    gy = max(max(lo[b, 1] - py, py - hi[b, 1]), 0.0)
    gz = max(max(lo[b, 2] - pz, pz - hi[b, 2]), 0.0)
    return math.sqrt(gx * gx + gy * gy + gz * gz)


def global_nearest(pts, path, bound, part: int, block: int = 64):
    """:func:`nurbspost.core.sweep._global_nearest` compiled: per point the nearest chord
    of each part of ``part`` chords (distance, the first of exact ties; then ``+ sag``), the
    least over the parts (the first on ties); a part, and a block of ``block`` chords in it,
    is measured only if its bounding box is within ``bound`` (and the block's within the
    nearest distance found so far in the part; 1 nm margin), so the figures below ``bound``
    are those of every chord, each measured to the whole chord (``part`` a multiple of
    ``block``)."""
    if not _built:
        _build()
    m = len(pts)
    best = np.empty(m)
    arg = np.empty(m, dtype=np.int64)
    _global_kernel(np.ascontiguousarray(pts, dtype=float), path.verts, path.valid, path.sag,
                   np.ascontiguousarray(bound, dtype=float), int(part), int(block), best, arg)
    return best, arg


def _search_kernel(a, v, out):
    """``out[i]``: the number of ``a``'s items <= ``v[i]`` (``a`` non-decreasing, no nan),
    searched from the previous answer outwards (galloping, then bisection)."""
    n = a.size
    j = 0
    for i in range(v.size):
        x = v[i]
        if j < n and not (a[j] > x):            # the answer is beyond j
            lo = j + 1
            hi = lo
            step = 1
            while hi < n and not (a[hi] > x):
                lo = hi + 1
                hi = lo + step
                step *= 2
            if hi > n:
                hi = n
        elif j > 0 and a[j - 1] > x:             # the answer is before j
            hi = j - 1
            lo = hi
            step = 1
            while lo > 0 and a[lo - 1] > x:
                hi = lo - 1
                lo = hi - step
                step *= 2
            if lo < 0:
                lo = 0
        else:
            out[i] = j
            continue
        while lo < hi:
            mid = (lo + hi) // 2
            if a[mid] > x:
                hi = mid
            else:
                lo = mid + 1
        j = lo
        out[i] = j


def search_right(a, v):
    """``numpy.searchsorted(a, v, "right")`` for a non-decreasing ``a`` without nan and
    ``v`` without nan, in time linear in their lengths when ``v`` is nearly sorted (the
    sweep maps arc lengths in order): the same indices (call only when :data:`ENABLED`)."""
    if not _built:
        _build()
    out = np.empty(len(v), dtype=np.int64)
    _search_kernel(np.ascontiguousarray(a, dtype=np.float64),
                   np.ascontiguousarray(v, dtype=np.float64), out)
    return out
