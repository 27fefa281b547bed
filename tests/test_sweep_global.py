"""The sweep's global fallback skips parts of the path that cannot hold a nearer chord."""

from __future__ import annotations

import numpy as np

from nurbspost.core import sweep as sw
from nurbspost.core.sampled import SampledPath


def test_skipped_parts_change_no_figure_below_the_bound(monkeypatch):
    rng = np.random.default_rng(2)
    n = 5000
    t = np.cumsum(rng.uniform(0.01, 0.2, n))
    verts = np.column_stack([t, np.sin(t / 7) * 20, np.cos(t / 3)])    # parts far apart
    valid = rng.random(n - 1) > 0.01
    sag = rng.uniform(0, 1e-4, n - 1)
    z = np.zeros(n - 1)
    path = SampledPath(verts, valid, sag, np.full(n - 1, -1), z, z + 1, np.ones(n, bool), [])
    monkeypatch.setattr(sw, "GLOBAL_CHUNK", 256)
    pts = verts[rng.integers(0, n, 40)] + rng.normal(0, 0.3, (40, 3))
    full, jf = sw._global_nearest(pts, path)
    bound = full + rng.choice([-1e-3, 0.0, 1e-3, 5.0], 40)
    built = []
    real = sw.Segments

    class Counting(real):
        def __init__(self, *a, **k):
            built.append(1)
            super().__init__(*a, **k)

    monkeypatch.setattr(sw, "Segments", Counting)
    got, jg = sw._global_nearest(pts, path, bound)
    below = full < bound
    assert below.sum() >= 10
    assert np.array_equal(got[below], full[below]) and np.array_equal(jg[below], jf[below])
    assert np.all(got[~below] >= bound[~below])        # never a smaller (wrong) figure
    assert len(built) < (n - 1) // 256                 # parts were skipped
