"""The median refinement's crease rule (core/knots.py: crease_points, refine_by_median's
spill_ratio): a crease's neighbours wait for it."""

import numpy as np

from nurbspost.core.fit_problem import Quantizer, _RegionProblem
from nurbspost.core.knot_placement import redistribute_knots
from nurbspost.core.knots import crease_points, refine_by_median, remove_knots
from nurbspost.core.lsq import chord_parameters
from nurbspost.core.smoothing import three_point_radius


def _ridge_pass(n=284, y=0.0, step=0.05):
    """One pass of bench_fit's raster: smooth waves plus abs(sin) ridges (creases below the
    corner threshold), 3 decimals."""
    x = np.arange(n) * step
    z = (2.0 * np.sin(x / 7.0) * np.cos(y / 11.0) + 0.3 * np.sin(x / 2.3)
         + np.abs(np.sin(x / 1.5 + y / 5.0)))
    return np.round(np.c_[x, np.full(n, y), z], 3)


def _problem(pts, tol=0.005):
    q = Quantizer(decimals=3)
    u = chord_parameters(pts)
    u = u * (q.knots(u[-1]) / u[-1])
    return _RegionProblem(pts, pts, u, tol, q, np.zeros(0, dtype=np.int64),
                          contour_tol=tol + 0.010, kappa_allow=50.0)


def test_crease_points_find_kinks_not_fillets_or_noise():
    pts = _ridge_pass()
    x = pts[:, 0]
    ridges = np.flatnonzero(crease_points(pts))
    # the ridges of |sin(x / 1.5)| at x = 1.5 k pi: each found at its vertex (or beside it)
    want = 1.5 * np.pi * np.arange(1, 4)
    assert len(ridges) >= 3
    assert np.abs(x[ridges][:, None] - want[None, :]).min(axis=1).max() <= 0.051
    assert all(np.abs(x[ridges] - w).min() <= 0.051 for w in want)
    # the radii fit_region already has give the same mask
    assert np.array_equal(crease_points(pts, radius=three_point_radius(pts)), crease_points(pts))
    # the same waves without the ridges (|sin| -> sin^2 is smooth): none
    smooth = pts.copy()
    smooth[:, 2] = np.round(2.0 * np.sin(x / 7.0) + 0.3 * np.sin(x / 2.3)
                            + np.sin(x / 1.5) ** 2, 3)
    assert not crease_points(smooth).any()
    # a tight fillet sampled by a dozen points between two lines, with rounding noise
    s = np.linspace(0.0, np.pi / 2, 12)
    fillet = np.r_[np.c_[np.linspace(-5, 0, 101), np.zeros(101)][:-1],
                   np.c_[0.2 * np.sin(s), 0.2 - 0.2 * np.cos(s)],
                   np.c_[np.full(101, 0.2), np.linspace(0.2, 5.2, 101)][1:]]
    assert not crease_points(np.round(fillet, 3)).any()


def test_crease_rule_refines_fewer_knots_and_keeps_the_promises():
    pts = _ridge_pass()
    prob = _problem(pts)
    ends = np.array([0, len(pts) - 1])
    old = refine_by_median(prob, ends, spill_ratio=None)
    new = refine_by_median(_problem(pts), ends)
    assert old is not None and new is not None
    # the rule defers the intervals the ridges' error spills into: fewer knots to remove
    assert len(new[2]) < 0.85 * len(old[2])
    for written, err, _, _ in (old, new):
        assert err <= prob.tol and prob.written_passes(written, prob.tol)
    # and what knot removal and redistribution leave from it is no bigger (here: smaller)
    def finish(res):
        p = _problem(pts)
        curve, _ = remove_knots(p, res[0])
        curve, _ = redistribute_knots(p, curve)
        assert p.written_passes(curve, p.tol)
        return curve.n_control
    assert finish(new) <= finish(old)


def test_crease_rule_changes_nothing_without_creases():
    x = np.arange(284) * 0.05
    pts = np.round(np.c_[x, np.zeros_like(x), 2.0 * np.sin(x / 7.0) + 0.3 * np.sin(x / 2.3)
                         + np.sin(x / 1.5) ** 2], 3)
    assert not crease_points(pts).any()
    ends = np.array([0, len(pts) - 1])
    old = refine_by_median(_problem(pts), ends, spill_ratio=None)
    new = refine_by_median(_problem(pts), ends)
    assert np.array_equal(old[2], new[2])
    assert np.array_equal(old[0].control_points, new[0].control_points)


def test_guards_only_where_they_decide(monkeypatch):
    # a smooth wave (no crease): the first fits violate at points in every interval, where the
    # guards cannot change which intervals split; they are computed in the later rounds only
    x = np.arange(300) * 0.05
    pts = np.round(np.c_[x, 0.8 * np.sin(x / 1.1), 0.2 * np.cos(x / 0.7)], 3)
    assert not crease_points(pts).any()
    prob = _problem(pts)
    calls = {"guards": 0}
    guards = type(prob).guards

    def counted(self, written, u_foot):
        calls["guards"] += 1
        return guards(self, written, u_foot)

    monkeypatch.setattr(type(prob), "guards", counted)
    res = refine_by_median(prob, np.array([0, len(pts) - 1]))
    assert res is not None
    written, err, f, rounds = res
    assert 1 <= calls["guards"] < rounds
    # the curve it returns was judged by every promise
    calls["guards"] = 0
    assert err <= prob.tol and prob._written_passes(written, prob.tol) and calls["guards"] == 1
