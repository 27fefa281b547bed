"""Redistribution's gate (core/knot_placement.py redistribute_knots, REDISTRIBUTE_NEAR): a count whose
anchored trials all stay far from the between reference is not tried freely, nor by the
curvature placements."""

import numpy as np
import pytest

import nurbspost.core.knot_placement as placement
import nurbspost.core.knots as knots

from test_refine_creases import _problem, _ridge_pass


def _counting(monkeypatch):
    n = {"refits": 0, "curvature": 0}
    fit_with_knots, curvature_knots = placement._fit_with_knots, placement.curvature_knots

    def refit(prob, interior):
        n["refits"] += 1
        return fit_with_knots(prob, interior)

    def curvature(*a, **k):
        n["curvature"] += 1
        return curvature_knots(*a, **k)

    monkeypatch.setattr(placement, "_fit_with_knots", refit)
    monkeypatch.setattr(placement, "curvature_knots", curvature)
    return n


def _removed(n, y):
    """A ridge pass after refinement and knot removal (no knot can go), and a third of its
    knots as the feature points."""
    pts = _ridge_pass(n=n, y=y)
    prob = _problem(pts)
    res = knots.refine_by_median(prob, np.array([0, len(pts) - 1]))
    assert res is not None
    curve, _ = knots.remove_knots(prob, res[0])
    a, b = curve.domain
    t = np.unique(curve.knots[(curve.knots > a) & (curve.knots < b)])
    return prob, curve, t[::3]


def _between_ratio(prob, curve):
    """Largest normal distance from the between reference, in between allowances."""
    us, ref, tangent = knots._between_reference(prob)
    diff = curve(us) - ref
    diff -= np.einsum("ij,ij->i", diff, tangent)[:, None] * tangent
    return np.linalg.norm(diff, axis=1).max() / (knots.BETWEEN_KEEP * prob.tol)


def _first_ratio(prob, curve, anchors):
    a, b = curve.domain
    k = np.unique(curve.knots[(curve.knots > a) & (curve.knots < b)]).size
    first = placement.anchored(placement.equidistributed_knots(curve, k - 1), anchors)
    return _between_ratio(prob, prob.quantizer.curve(knots._fit_with_knots(prob, first)))


@pytest.mark.parametrize("n, y, far", [
    (120, 0.0, True),     # the anchored trial 12x the allowance off
    (120, 3.0, False),    # 5.3x: near enough, every placement tried as before
])
def test_far_trials_skip_the_other_placements(monkeypatch, n, y, far):
    prob, curve, anchors = _removed(n, y)
    ratio = _first_ratio(prob, curve, anchors)
    assert (ratio > placement.REDISTRIBUTE_NEAR) == far
    count = _counting(monkeypatch)
    same, moved = placement.redistribute_knots(prob, curve, anchors=anchors)
    assert same is curve and moved == 0
    gated = dict(count)
    # without the gate (the rule before) the free and curvature placements are tried, and fail
    monkeypatch.setattr(placement, "REDISTRIBUTE_NEAR", np.inf)
    count["refits"] = count["curvature"] = 0
    again, moved = placement.redistribute_knots(prob, curve, anchors=anchors)
    assert again is curve and moved == 0
    assert count["curvature"] == len(placement.CURVATURE_POWERS)
    assert count["refits"] >= 2 + len(placement.CURVATURE_POWERS)
    if far:  # the anchored trial alone
        assert gated == {"refits": 1, "curvature": 0}
    else:
        assert gated == count
