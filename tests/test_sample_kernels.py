"""The batched chord sampling of cubics (core/sample_kernels.py) gives the numpy code's floats."""

from __future__ import annotations

import numpy as np
import pytest

from nurbspost.core import sample_kernels as sk
from nurbspost.core import sampled
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.path import Arc
from nurbspost.core.sampled import PathBuilder, _chord_sag

pytestmark = pytest.mark.skipif(not sk.ENABLED, reason="numba not installed")


def _curves(rng, n):
    """Cubics of every shape the sampler meets: interior knots repeated up to 3 times (smooth
    joins written as one curve), long and tiny curves, straight ones (no curvature), control
    points repeated (zero speed), a curve long enough to hit the step cap."""
    out = []
    for i in range(n):
        m = int(rng.integers(4, 30))
        inner = np.sort(rng.uniform(0, 1, m - 4))
        if m > 6 and i % 3 == 0:
            inner[2:5] = inner[2]                       # a knot of multiplicity 3
        scale = 10.0 ** rng.uniform(-2, 1.5)
        knots = np.concatenate([[0.0] * 4, inner, [1.0] * 4]) * rng.uniform(0.5, 50)
        pts = np.cumsum(rng.normal(0, 1, (m, 3)), axis=0) * scale
        if i % 7 == 1:
            pts[:, 1] = 0.0                             # a plane curve (the XZ raster)
        if i % 11 == 2:
            pts = np.outer(np.linspace(0, 1, m) ** 2, [1.0, 2.0, -1.0])   # straight
        if i % 13 == 3:
            pts[3:6] = pts[3]                           # repeated control points
        out.append(NurbsCurve(3, knots, pts))
    return out


def _pilot_numpy(e):
    """``sample_by_chord``'s pilot: per knot span the pilot polyline's length and the
    largest curvature (numpy)."""
    a, b = e.domain
    t = np.unique(e.knots[(e.knots >= a) & (e.knots <= b)])
    uu = t[:-1, None] + (t[1:] - t[:-1])[:, None] * np.linspace(0, 1, sk.PILOT + 1)[None, :]
    seg = np.linalg.norm(np.diff(e(uu), axis=1), axis=2).sum(axis=1)
    return seg, e.curvature(uu).max(axis=1)


def test_batch_is_the_numpy_code():
    rng = np.random.default_rng(11)
    els = _curves(rng, 120)
    tcks = [e._tck for e in els]
    # the pilot stage itself (its sums decide the steps only rarely, so compare them)
    T = np.concatenate([t[0] for t in tcks])
    C = np.concatenate([t[1] for t in tcks])
    kofs = np.concatenate([[0], np.cumsum([len(t[0]) for t in tcks])])
    cofs = np.concatenate([[0], np.cumsum([len(t[1]) for t in tcks])])
    tofs = np.empty(len(els) + 1, dtype=np.int64)
    tu = sk._spans(T, kofs, tofs)
    seg, s1, cr = sk._pilot(T, kofs, C, cofs, tu, tofs, sk._LIN, np.zeros(len(els), bool))
    s1_15 = s1 ** 1.5
    kap = np.array([max(sk._kappa(*v) for v in zip(s1[r:r + 17], cr[r:r + 17], s1_15[r:r + 17]))
                    for r in range(0, len(s1), 17)])
    segs, kaps = zip(*(_pilot_numpy(e) for e in els))
    assert np.array_equal(seg, np.concatenate(segs))
    assert np.array_equal(kap, np.concatenate(kaps))
    for tol, cap in ((1e-4, 1_000_000), (1e-6, 2000)):
        u, pts, sag, count, flag = sk.sample_cubics(tcks, tol, cap)
        assert not flag.any()
        capped = 0
        for i, e in enumerate(els):
            uu, pp = e.sample_by_chord(tol, max_points=cap)
            pp = np.asarray(pp)[:, :3]
            a, b = count[i], count[i + 1]
            assert b - a == len(uu)
            assert np.array_equal(u[a:b], uu)
            assert np.array_equal(pts[a:b], pp)
            assert np.array_equal(sag[a:b - 1], _chord_sag(e, uu, pp))
            assert np.array_equal(sk.end_point(*e._tck[:2]), pp[-1])
            capped += len(uu) > 0.9 * cap
        assert tol == 1e-4 or capped > 0


def _build(items, sag=sampled.SAG_MM, background=None):
    pb = PathBuilder(sag, background)
    for it in items:
        if isinstance(it, tuple):
            pb.line(*it)
        else:
            pb.element(it)
    return pb.finish()


def _same_paths(a, b):
    for name in ("verts", "valid", "sag", "owner", "u0", "u1", "node"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert a.elements == b.elements


def _program(rng):
    """Curves joined and not, lines between them (sharing the reader's arrays or not), arcs,
    a non-cubic and a rational curve (the numpy code always)."""
    items = []
    curves = _curves(rng, 40)
    pos = np.zeros(6)
    for k, c in enumerate(curves):
        if k % 4 == 0:
            end = np.concatenate([c.start, np.zeros(3)])
            items.append((pos, end))              # a line to the curve's start
            pos = end
        items.append(c)
        if k % 5 == 0:
            e = np.concatenate([c.end, np.zeros(3)])   # from the curve's end: joined
            f = e + 0.5
            items.append((e, f))
            pos = f
    items.append(NurbsCurve(2, [0, 0, 0, 1, 1, 1], [[0, 0, 0], [1, 1, 0], [2, 0, 0]]))
    items.append(NurbsCurve(3, [0, 0, 0, 0, 1, 1, 1, 1], [[2, 0, 0], [3, 1, 0], [4, 1, 0],
                                                          [5, 0, 0]], [1, 2, 1, 1]))
    items.append(Arc(np.array([5.0, 0, 0]), np.array([7.0, 0, 0]), np.array([6.0, 0, 0])))
    a = np.array([7.0, 0, 0, 0, 0, 0])
    items.append((a, a + 1.0))
    return items


def test_path_builder_same_path(monkeypatch):
    rng = np.random.default_rng(3)
    items = _program(rng)
    fast = _build(items)
    monkeypatch.setattr(sk, "ENABLED", False)
    slow = _build(items)
    _same_paths(fast, slow)
    assert fast.node.sum() > 80 and not fast.valid.all()      # joins and gaps both met
    monkeypatch.setattr(sk, "ENABLED", True)
    # batches of 3 (and a line's join test against a curve's end before it is sampled)
    monkeypatch.setattr(sampled, "BATCH", 3)
    _same_paths(_build(items), slow)
    # a curve the batch flags goes to the numpy code
    real = sk.sample_cubics

    def flagged(tcks, tol, max_points=1_000_000):
        r = real(tcks, tol, max_points)
        r[4][::2] = True
        return r

    monkeypatch.setattr(sk, "sample_cubics", flagged)
    _same_paths(_build(items), slow)


def test_path_builder_background_same_path(monkeypatch):
    """Batches sampled in another thread while the builder goes on (verify's fitted read):
    the same path, array for array, and the batches really went there."""
    from concurrent.futures import ThreadPoolExecutor

    from nurbspost.pipeline.beside import in_thread

    items = _program(np.random.default_rng(5))
    here = _build(items)
    monkeypatch.setattr(sampled, "BACKGROUND_BATCH", 4)
    started = []
    with ThreadPoolExecutor(1) as ex:
        def submit(fn):
            started.append(fn)
            return ex.submit(fn).result

        _same_paths(_build(items, background=submit), here)
    assert len(started) >= 8
    _same_paths(_build(items, background=in_thread), here)
