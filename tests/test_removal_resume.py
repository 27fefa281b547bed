"""Knot removal's resumed batches (core/knots.py remove_knots(resume=True)): a round starts at
the batch the round before removed."""

import numpy as np
import pytest

import nurbspost.core.fit as fit
import nurbspost.core.knot_placement as placement
import nurbspost.core.knots as knots
from nurbspost.core.fit_problem import Quantizer

from test_refine_creases import _ridge_pass


@pytest.mark.parametrize("y", [0.5, 2.0])
def test_resumed_rounds_refit_less_for_the_same_curve_size(monkeypatch, y):
    pts = _ridge_pass(n=200, y=y)
    refits = {"n": 0, "in": False}
    fit_with_knots = knots._fit_with_knots

    def counted(prob, interior):
        refits["n"] += refits["in"]
        return fit_with_knots(prob, interior)

    monkeypatch.setattr(knots, "_fit_with_knots", counted)
    out = {}
    for resume in (False, True):
        def remove(prob, written, _resume=resume):
            refits["in"] = True
            try:
                return knots.remove_knots(prob, written, resume=_resume)
            finally:
                refits["in"] = False
        monkeypatch.setattr(fit, "remove_knots", remove)
        refits["n"] = 0
        piece = fit.fit_region(pts, 0.005, quantizer=Quantizer(decimals=3))
        assert piece.curve is not None and piece.max_error <= 0.005
        out[resume] = (refits["n"], piece.curve.n_control, piece.stats["knots_removed"])
    (old_refits, old_ctrl, old_removed), (new_refits, new_ctrl, new_removed) = out[False], out[True]
    assert new_removed >= 1 and new_refits < 0.8 * old_refits
    assert new_ctrl <= old_ctrl


def _count_refits(monkeypatch):
    n = {"n": 0}
    fit_with_knots = knots._fit_with_knots

    def counted(prob, interior):
        n["n"] += 1
        return fit_with_knots(prob, interior)

    monkeypatch.setattr(knots, "_fit_with_knots", counted)
    monkeypatch.setattr(placement, "_fit_with_knots", counted)
    return n


def test_redistribution_leaves_two_knots_alone(monkeypatch):
    from test_refine_creases import _problem
    x = np.arange(94) * 0.05
    pts = np.round(np.c_[x, np.zeros_like(x), 0.3 * np.sin(x / 2.3)], 3)
    prob = _problem(pts)
    start = prob.quantizer.curve(knots._fit_with_knots(prob, prob.u[[31, 62]]))
    assert prob.written_passes(start, prob.tol)
    n = _count_refits(monkeypatch)
    same, moved = placement.redistribute_knots(prob, start)
    assert same is start and moved == 0 and n["n"] == 0
    placement.redistribute_knots(prob, start, min_knots=1)  # the rule before: it tries
    assert n["n"] >= 1


def test_short_region_whose_interpolant_fails_is_not_refined(monkeypatch):
    # a faceted arc: 12 points on a 5 mm radius, chords 0.45 mm, sagitta 5 um; at 1 um no
    # curve through the points stays in the band of the facets
    s = np.linspace(0.0, 1.0, 12)
    pts = np.round(np.c_[5 * np.cos(s), 5 * np.sin(s), np.zeros_like(s)], 3)
    n = _count_refits(monkeypatch)
    q = Quantizer(decimals=3)
    piece = fit.fit_region(pts, 0.001, quantizer=q, contour_tol=0.002)
    assert piece.curve is None and piece.stats.get("interpolant_fails") and n["n"] == 0
    monkeypatch.setattr(fit, "INTERPOLANT_FIRST", 0)  # the rule before: refined, in vain
    before = fit.fit_region(pts, 0.001, quantizer=q, contour_tol=0.002)
    assert before.curve is None and n["n"] > 0
    # a short region that can be fitted is fitted as before
    s = np.linspace(0.0, 0.5, 30)
    fine = np.round(np.c_[20 * np.cos(s), 20 * np.sin(s), np.zeros_like(s)], 3)
    monkeypatch.setattr(fit, "INTERPOLANT_FIRST", 40)
    now = fit.fit_region(fine, 0.005, quantizer=q)
    monkeypatch.setattr(fit, "INTERPOLANT_FIRST", 0)
    old = fit.fit_region(fine, 0.005, quantizer=q)
    assert now.curve is not None and np.array_equal(now.curve.control_points,
                                                     old.curve.control_points)


def test_removal_does_not_refit_what_the_refinement_rejected(monkeypatch):
    # a 60-point ridge: the refinement goes 0 -> 1 interior knot; removing that knot gives
    # back the refinement's first curve, which violated
    from test_refine_creases import _problem
    pts = _ridge_pass(n=60, y=0.0)
    out = {}
    for skip in (False, True):
        monkeypatch.setattr(knots, "REMOVE_SKIPS_REFINED", skip)
        prob = _problem(pts)
        res = knots.refine_by_median(prob, np.array([0, len(pts) - 1]))
        assert res is not None and len(prob._refined) >= 1
        n = _count_refits(monkeypatch)
        curve, removed = knots.remove_knots(prob, res[0])
        monkeypatch.undo()
        out[skip] = (n["n"], curve, removed)
        assert prob.written_passes(curve, prob.tol)
    (old_refits, old_curve, old_removed), (new_refits, new_curve, new_removed) = out[False], out[True]
    assert new_refits < old_refits and old_removed == new_removed == 0  # it was rejected
    assert np.array_equal(old_curve.control_points, new_curve.control_points)
