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

import numpy as np

from .kernels import ENABLED

__all__ = ["ENABLED", "band_min"]

_built = False


def _build() -> None:
    """Replace the kernels of this module by numba dispatchers (once)."""
    global _built, ENABLED, _chord_cost, _band_min_kernel
    try:
        import numba
    except ImportError:  # pragma: no cover - kernels.ENABLED saw it, the import failed
        ENABLED = False
        return
    opts = dict(cache=True, nogil=True, error_model="numpy")
    _chord_cost = numba.njit(inline="always", **opts)(_chord_cost)
    _band_min_kernel = numba.njit(**opts)(_band_min_kernel)
    _built = True


def _chord_cost(px, py, pz, verts, valid, sag, j, vertex_exact):
    ax, ay, az = verts[j, 0], verts[j, 1], verts[j, 2]
    bx, by, bz = verts[j + 1, 0], verts[j + 1, 1], verts[j + 1, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    ll = (abx * abx + abz * abz) + aby * aby
    pax, pay, paz = px - ax, py - ay, pz - az
    num = (pax * abx + paz * abz) + pay * aby
    s = num / (ll if ll > 0 else 1.0)
    s = min(max(s, 0.0), 1.0)
    qx = px - (ax + s * abx)
    qy = py - (ay + s * aby)
    qz = pz - (az + s * abz)
    d = math.sqrt((qx * qx + qy * qy) + qz * qz) + sag[j]
    if vertex_exact:
        da = math.sqrt((pax * pax + pay * pay) + paz * paz)
        dx, dy, dz = px - bx, py - by, pz - bz
        db = math.sqrt((dx * dx + dy * dy) + dz * dz)
        d = min(d, min(da, db))
    if not valid[j]:
        d = np.inf
    return d


def _band_min_kernel(points, verts, valid, sag, j0, band, steps, vertex_exact, best, arg):
    n_chords = verts.shape[0] - 1
    width = 2 * band + 1
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        b = np.inf
        a = 0
        center = j0[i]
        for _ in range(steps):
            vk = 0.0
            jk = 0
            k = 0
            for o in range(width):
                j = center - band + o
                if j < 0:
                    j = 0
                elif j > n_chords - 1:
                    j = n_chords - 1
                d = _chord_cost(px, py, pz, verts, valid, sag, j, vertex_exact)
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
        best[i] = b
        arg[i] = a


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
