"""The compiled band search of the sweep (core/sweep_kernels.py) gives the numpy code's floats."""

from __future__ import annotations

import numpy as np
import pytest

from nurbspost.core import sweep as sw
from nurbspost.core import sweep_kernels as kern
from nurbspost.core.sampled import SampledPath

pytestmark = pytest.mark.skipif(not kern.ENABLED, reason="numba not installed")


def _path(rng, n):
    t = np.cumsum(rng.uniform(0.01, 0.3, n))
    verts = np.column_stack([t, np.sin(t) + rng.normal(0, 0.01, n), 0.1 * np.cos(3 * t)])
    valid = rng.random(n - 1) > 0.03                 # some gaps between elements
    sag = np.where(rng.random(n - 1) < 0.5, 0.0, rng.uniform(0, 2e-4, n - 1))
    z = np.zeros(n - 1)
    return SampledPath(verts, valid, sag, np.full(n - 1, -1), z, z + 1, np.ones(n, bool), [])


def _both(monkeypatch, f):
    monkeypatch.setattr(kern, "ENABLED", True)
    a = f()
    monkeypatch.setattr(kern, "ENABLED", False)
    b = f()
    return a, b


def test_band_search_is_the_numpy_codes(monkeypatch):
    rng = np.random.default_rng(5)
    moved = 0
    for _ in range(6):
        path = _path(rng, int(rng.integers(50, 400)))
        m = 300
        k = rng.integers(0, len(path) - 1, m)
        pts = path.verts[k] + rng.normal(0, 0.05, (m, 3))
        # start the bands off their chord, sometimes far: the band has to move along
        j0 = np.clip(k + rng.integers(-40, 40, m), 0, len(path) - 2)
        (da, ja), (db, jb) = _both(monkeypatch, lambda: sw._local_nearest(pts, path, j0))
        assert np.array_equal(da, db) and np.array_equal(ja, jb)
        moved += int(np.count_nonzero(np.abs(ja - j0) > sw.BAND))
        s = path.cum_length
        anchors = np.array([0, len(path) - 1])
        (pa, na), (pb, nb) = _both(monkeypatch, lambda: sw.point_deviation(
            pts, s[k], path, s, s, anchors, anchors, 0.02))
        assert np.array_equal(pa, pb) and na == nb
    assert moved > 100


def test_sweep_figures_are_the_same_floats(monkeypatch):
    rng = np.random.default_rng(8)
    a, b = _path(rng, 600), _path(rng, 600)
    b = SampledPath(a.verts + rng.normal(0, 0.002, a.verts.shape), b.valid, b.sag, b.owner,
                    b.u0, b.u1, b.node, [])
    r1, r2 = _both(monkeypatch, lambda: sw.sweep_check(a, b, 0.005, 0.015))
    assert r1 == r2


def test_bisection_is_the_numpy_codes(monkeypatch):
    """path_deviation's bisection (compiled: sweep_kernels.path_levels) gives the numpy
    code's figure for every chord, on paths whose chords pass between reference vertices (so
    they are bisected, some many levels deep) and with the running maximum stopping some."""
    rng = np.random.default_rng(21)
    bisected = 0
    for trial in range(4):
        ref = _path(rng, 500)
        n = 300
        k = np.sort(rng.choice(len(ref) - 1, n, replace=False))
        # vertices near the reference, chords long enough to span several reference chords
        verts = ref.verts[k] + rng.normal(0, 0.01, (n, 3))
        valid = rng.random(n - 1) > 0.05
        z = np.zeros(n - 1)
        path = SampledPath(verts, valid, z + 1e-5, np.full(n - 1, -1), z, z + 1,
                           np.ones(n, bool), [])
        vc = np.flatnonzero(path.valid)
        j0 = np.clip(np.searchsorted(np.arange(len(ref)), k) - 1, 0, len(ref) - 2)
        dv, qv = sw._local_nearest(path.verts, ref, j0)
        e = np.maximum(dv[vc], dv[vc + 1])
        for limit in (0.05, 0.02 if trial % 2 else 1.0):
            floor = float(np.max(e[e <= limit], initial=0.0))
            a = kern.path_levels(path, vc, dv, qv, ref, floor, limit, 1e-6, 40, 64,
                                 sw.BAND, sw.MAX_STEPS)
            b = sw._levels(path, vc, dv, qv, ref, floor, limit, 1e-6, 40, 64)
            assert np.array_equal(a, b)
            ends = np.zeros(n - 1)
            ends[vc] = e
            bisected += int(np.count_nonzero(a > ends + 1e-6))
    assert bisected > 50


def test_global_nearest_is_the_numpy_codes(monkeypatch):
    """The compiled global check (sweep_kernels.global_nearest: bounding boxes per block of
    chords instead of k-d trees) gives the numpy code's figure and chord wherever the figure
    is below the bound (where it counts), in parts as the numpy code; above the bound both are
    above it. Chords under 0.5 mm (Segments does not cut them: the same distances); longer
    ones are cut into pieces by Segments, so there the figures agree to rounding."""
    rng = np.random.default_rng(4)
    monkeypatch.setattr(sw, "GLOBAL_CHUNK", 256)
    counted = 0
    for trial in range(3):
        path = _path(rng, 1500)            # passes that come back: several parts are near
        path = SampledPath(np.vstack([path.verts, path.verts[::-1] + [0, 0.003, 0]]),
                           np.concatenate([path.valid, [False], path.valid[::-1]]),
                           np.concatenate([path.sag, [0.0], path.sag[::-1]]),
                           np.full(2 * len(path) - 1, -1), np.zeros(2 * len(path) - 1),
                           np.ones(2 * len(path) - 1), np.ones(2 * len(path), bool), [])
        k = rng.integers(0, len(path) - 1, 200)
        pts = path.verts[k] + rng.normal(0, 0.004, (200, 3))
        bound = rng.uniform(0.001, 0.02, 200)
        bound[::7] = np.inf
        a, ja = sw._global_nearest(pts, path, bound)
        for block in (64, 8):
            b, jb = kern.global_nearest(pts, path, bound, 256, block)
            low = a < bound
            assert np.array_equal(low, b < bound)
            assert np.array_equal(a[low], b[low]) and np.array_equal(ja[low], jb[low])
            counted += int(low.sum())
    assert counted > 300
    # long straight chords: Segments measures their 0.5 mm pieces, the kernel the chord
    t = np.linspace(0, 20, 12)
    verts = np.column_stack([t, np.sin(t), 0 * t])
    z = np.zeros(11)
    path = SampledPath(verts, np.ones(11, bool), z, np.full(11, -1), z, z + 1,
                       np.ones(12, bool), [])
    pts = verts[:-1] + 0.3 * np.diff(verts, axis=0) + rng.normal(0, 0.01, (11, 3))
    a, ja = sw._global_nearest(pts, path, np.full(11, np.inf))
    b, jb = kern.global_nearest(pts, path, np.full(11, np.inf), 256)
    assert np.array_equal(ja, jb) and np.allclose(a, b, rtol=1e-13, atol=0)


def test_search_right_is_numpys_searchsorted():
    """The galloping search the sweep's map uses: numpy's searchsorted(.., "right") indices on
    repeated values, queries in order, out of order, equal to items, beyond both ends."""
    rng = np.random.default_rng(9)
    for _ in range(30):
        n = int(rng.integers(1, 300))
        a = np.sort(np.round(rng.uniform(0, 10, n), int(rng.integers(0, 3))))   # repeats
        m = int(rng.integers(0, 400))
        v = np.concatenate([rng.uniform(-1, 11, m), rng.choice(a, 20), [-np.inf, np.inf]])
        if rng.random() < 0.5:
            v = np.sort(v)
            if rng.random() < 0.5:
                v[1::7] -= 1e-9          # nearly sorted, as the mapped arc lengths are
        got = kern.search_right(a, v)
        assert np.array_equal(got, np.searchsorted(a, v, "right"))
