"""The fitter's cheaper paths give the answers of the general ones (issue 9: per-region cost).

Each fast path is checked against an independent computation: the dense KKT solve against the
sparse one, the correspondence band bound against brute-force distances, Newton foot points
against a dense search, the cheapest-first verdict of a candidate against every check run.
"""

import numpy as np
import pytest

import nurbspost.core.lsq as lsq
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.distance import piece_band_bound, segment_band_bounds
from nurbspost.core.fit_problem import Quantizer, _RegionProblem, _fit_with_knots
from nurbspost.core.knots import remove_knots
from nurbspost.core.lsq import chord_parameters, clamped_knots, interpolating_spline, lsq_spline


def _brute_segment_distance(q, pts):
    a, b = pts[:-1], pts[1:]
    ab = b - a
    s = np.einsum("kij,ij->ki", q[:, None, :] - a[None], ab) / np.einsum("ij,ij->i", ab, ab)
    foot = a[None] + np.clip(s, 0, 1)[..., None] * ab[None]
    return np.linalg.norm(q[:, None, :] - foot, axis=2).min(axis=1)


def _wavy(m=60, seed=0):
    rng = np.random.default_rng(seed)
    x = np.linspace(0, 6, m)
    pts = np.c_[x, 0.4 * np.sin(1.3 * x), 0.2 * np.cos(0.7 * x)]
    return pts + rng.normal(scale=2e-4, size=pts.shape)


@pytest.mark.parametrize("tangents", [False, True])
def test_dense_kkt_equals_sparse_kkt(monkeypatch, tangents):
    pts = _wavy()
    u = chord_parameters(pts)
    t = clamped_knots(np.linspace(u[0], u[-1], 9)[1:-1], u[0], u[-1])
    kw = dict(interpolate=[10, 31, 47])
    if tangents:
        kw.update(start_tangent=[1.0, 0.5, 0.0], end_tangent=[1.0, -0.2, 0.1])
    dense = lsq_spline(u, pts, t, **kw)
    monkeypatch.setattr(lsq, "DENSE_LIMIT", 0)  # every system through the sparse LU
    sparse = lsq_spline(u, pts, t, **kw)
    assert np.allclose(dense.control_points, sparse.control_points, rtol=0, atol=1e-10)
    # the constraints hold exactly (to rounding)
    assert np.abs(dense(u[kw["interpolate"]]) - pts[kw["interpolate"]]).max() < 1e-12
    if tangents:
        assert np.allclose(dense(u[0], 1), kw["start_tangent"], atol=1e-9)
        assert np.allclose(dense(u[-1], 1), kw["end_tangent"], atol=1e-9)


def test_dense_kkt_singular_is_a_schoenberg_whitney_error():
    u = np.array([0.0, 0.1, 0.2, 0.3, 1.0])
    pts = np.c_[u, u ** 2]
    t = clamped_knots([0.5, 0.6, 0.7], 0.0, 1.0)  # three spans without data
    with pytest.raises(lsq.SchoenbergWhitneyError):
        lsq_spline(u, pts, t, check=False)


def test_segment_band_bounds_bound_brute_force_per_segment():
    s = np.linspace(0, np.pi / 2, 30)
    pts = np.c_[20 * np.cos(s), 20 * np.sin(s), 0.3 * s]
    u = chord_parameters(pts)
    c = interpolating_spline(u, pts)
    per = segment_band_bounds(c, pts, u)
    assert per.shape == (len(pts) - 1,)
    assert float(per.max()) == piece_band_bound(c, pts, u)
    dense_u = np.linspace(*c.domain, 60001)
    q = c(dense_u)
    true = _brute_segment_distance(q, pts)
    seg = np.clip(np.searchsorted(u, dense_u, side="right") - 1, 0, len(u) - 2)
    true_per = np.zeros(len(u) - 1)
    np.maximum.at(true_per, seg, true)
    # an upper bound of every segment's true figure, and a tight one (sagitta target 0.1 um)
    assert np.all(per >= true_per - 1e-9)
    assert np.all(per <= true_per + 5e-4)
    assert true_per.max() > 1e-3  # the arcs really bulge out of the chords


def test_projection_clipped_at_the_domain_end_and_true_minimum():
    rng = np.random.default_rng(3)
    c = NurbsCurve(3, clamped_knots([1.0, 2.0, 3.0], 0.0, 4.0), rng.normal(size=(7, 3)))
    a, b = c.domain
    # a point beyond the end: the foot is the end point, where Newton's step is clipped away
    end, d_end = c(b), c(b, 1)
    far = end + 0.5 * d_end / np.linalg.norm(d_end)
    u, d = c.project(far[None], u0=[b - 0.01])
    assert u[0] == b and d[0] == pytest.approx(np.linalg.norm(far - end), abs=1e-12)
    # random points near the curve: Newton from a nearby start reaches the dense minimum
    us = np.sort(rng.uniform(a, b, 40))
    p = c(us) + rng.normal(scale=0.01, size=(40, 3))
    u, d = c.project(p, u0=us)
    grid = np.linspace(a, b, 200001)
    g = c(grid)
    best = np.array([np.linalg.norm(g - x, axis=1).min() for x in p])
    assert np.all(d <= best + 1e-9)
    assert np.all(d >= best - 1e-6)  # a local minimum below the grid figure is the true one


def test_cheapest_first_verdict_equals_all_checks():
    """Knot-removal candidates: written_passes gives the verdict of measure and the band
    check run in full, and a curve it passes keeps both promises by brute force."""
    pts = np.round(_wavy(120, seed=5), 3)
    u = chord_parameters(pts)
    q = Quantizer(decimals=3)
    u = u * (q.knots(u[-1]) / u[-1])
    prob = _RegionProblem(pts, pts, u, 0.005, q, np.zeros(0, dtype=np.int64),
                          contour_tol=0.015, kappa_allow=50.0)
    knots = np.linspace(u[0], u[-1], 30)[1:-1]
    rng = np.random.default_rng(1)
    verdicts = []
    for k in range(12):
        keep = np.sort(rng.choice(len(knots), size=len(knots) - 2 * k, replace=False))
        written = q.curve(_fit_with_knots(prob, knots[keep]))
        w2, dist, bow, u_foot = prob.measure(written)
        full = bool(dist.max() <= prob.tol and bow.max() <= 0.0
                    and prob.contour_violations(w2, u_foot).size == 0)
        fast = prob.written_passes(written, prob.tol)
        assert fast == full
        verdicts.append(fast)
        if fast:
            dense = written(np.linspace(*written.domain, 40001))
            assert _brute_segment_distance(dense, pts).max() <= prob.contour_tol
            assert written.project(pts, u0=u_foot)[1].max() <= prob.tol
    assert any(verdicts) and not all(verdicts)  # both kinds of candidate were judged


def test_remove_knots_keeps_the_promises():
    pts = np.round(_wavy(150, seed=2), 3)
    u = chord_parameters(pts)
    q = Quantizer(decimals=3)
    u = u * (q.knots(u[-1]) / u[-1])
    prob = _RegionProblem(pts, pts, u, 0.005, q, np.zeros(0, dtype=np.int64), contour_tol=0.015)
    start = q.curve(_fit_with_knots(prob, u[::4][1:-1]))
    assert prob.written_passes(start, prob.tol)
    pruned, removed = remove_knots(prob, start)
    assert removed > 0 and pruned.n_control == start.n_control - removed
    assert prob.written_passes(pruned, prob.tol)
