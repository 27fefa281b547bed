"""Smooth joins written as one curve (issue 8): :func:`nurbspost.core.fit.join_curves` and the
chain-wide never-bigger choice :func:`nurbspost.core.joins._decide_runs` (``join_smooth``).

A knot of multiplicity ``degree`` at the join makes one curve that *is* the two curves (checked
by evaluation, not assumed); a chain split into tangent-continuous pieces is written as one
curve, five G06.2 blocks fewer per join, with the same deviation figures; the dynamic
programme is checked against brute force on random costs.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nurbspost.core.fit import FitPiece, Quantizer, fit_chain
from nurbspost.core.joins import _decide_runs, _pay_for_runs, g06_2_line_cost, join_curves, joinable
from nurbspost.core.lsq import clamped_knots
from nurbspost.core.curve import NurbsCurve

Q = Quantizer(3)


def spiral(n=4000):
    t = np.linspace(0, 6 * np.pi, n)
    r = 40 + 2 * t
    return np.round(np.c_[r * np.cos(t), r * np.sin(t), 0.05 * t], 3)


@pytest.fixture(scope="module")
def split_fits():
    pts = spiral()
    return pts, fit_chain(pts, 0.005, quantizer=Q), fit_chain(pts, 0.005, quantizer=Q,
                                                              join_smooth=True)


def test_a_joined_curve_is_exactly_its_parts(split_fits):
    _, apart, _ = split_fits
    first, second = apart.pieces[0].curve, apart.pieces[1].curve
    assert apart.pieces[1].join == "smooth" and joinable(first, second)
    both = join_curves(first, second)
    assert both.n_control == first.n_control + second.n_control - 1
    (a, b), (c, d) = first.domain, second.domain
    assert int(np.sum(both.knots == b)) == 3            # the join: multiplicity = degree
    u1, u2 = np.linspace(a, b, 500), np.linspace(c, d, 500)
    assert np.abs(both(u1) - first(u1)).max() < 1e-9
    assert np.abs(both(u2 - c + b) - second(u2)).max() < 1e-9


def test_a_smoothly_split_chain_becomes_one_curve(split_fits):
    pts, apart, joined = split_fits
    assert [p.join for p in apart.pieces] == ["start", "smooth", "smooth"]   # 1500-point pieces
    assert len(joined.pieces) == 1 and joined.pieces[0].stats["joined_regions"] == 3
    curve = joined.pieces[0].curve
    lines_apart = sum(g06_2_line_cost(p.curve) for p in apart.pieces)
    assert g06_2_line_cost(curve) == lines_apart - 2 * 5                     # 59 vs 69
    assert curve.n_control == sum(p.curve.n_control for p in apart.pieces) - 2
    assert curve.deviation(pts).max() <= 0.005
    # not joinable: a start that is not the end point, a rational curve
    c = apart.pieces[1].curve
    moved = NurbsCurve(3, c.knots, c.control_points + [0.001, 0, 0])
    assert not joinable(apart.pieces[0].curve, moved)
    assert not joinable(apart.pieces[0].curve,
                        NurbsCurve(3, c.knots, c.control_points, np.r_[2.0, np.ones(c.n_control - 1)]))


def _pieces(spec):
    """Pieces from (G01 lines, control points or None, join) with line-shaped curves that
    meet end to start, so that every smooth pair is joinable."""
    out, x, start = [], 0.0, 0
    for lines, n, join in spec:
        curve = None
        if n is not None:
            cp = np.c_[np.linspace(x, x + 1, n), np.zeros(n)]
            curve = NurbsCurve(3, clamped_knots(np.linspace(0, 1, n - 2)[1:-1], 0.0, 1.0), cp)
        out.append(FitPiece(start, start + lines, curve, 0.0, join, {"lines_g01": lines}))
        x, start = x + 1, start + lines
    return out


def _cost(pieces, run_lines):
    total, prev = 0, None
    for p in pieces:
        if p.curve is None:
            total += p.end - p.start
        else:
            total += g06_2_line_cost(p.curve) + (run_lines if prev is None else 0)
        prev = p.curve
    return total


def test_a_short_region_pays_as_part_of_its_smooth_neighbours_curve():
    # alone, 6 lines would take a curve of 8 (4 control points + 4 knots): G01 by the old rule;
    # joined to the 30-line region before it, it adds 3 blocks
    out = _decide_runs(_pieces([(30, 10, "start"), (6, 4, "smooth")]), g06_2_line_cost, 1)
    assert len(out) == 1 and out[0].curve.n_control == 13 and out[0].stats["lines_curve"] == 17
    # at a corner it is not joined, and stays G01
    out = _decide_runs(_pieces([(30, 10, "start"), (6, 4, "corner")]), g06_2_line_cost, 1)
    assert [p.curve is not None for p in out] == [True, False]
    # nothing pays: everything stays G01 (ties go to G01)
    out = _decide_runs(_pieces([(8, 4, "start"), (3, 4, "corner")]), g06_2_line_cost, 1)
    assert all(p.curve is None for p in out)


def test_the_chain_wide_choice_is_the_cheapest():
    rng = np.random.default_rng(8)
    for _ in range(150):
        n = int(rng.integers(1, 7))
        spec = [(int(rng.integers(1, 25)), None if rng.random() < 0.2 else int(rng.integers(4, 14)),
                 "start" if i == 0 else str(rng.choice(["smooth", "corner"]))) for i in range(n)]
        pieces = _pieces(spec)
        run_lines = int(rng.integers(1, 3))
        chosen = _pay_for_runs(_decide_runs(pieces, g06_2_line_cost, run_lines), run_lines)
        best = None
        for keep in itertools.product([False, True], repeat=n):   # every choice, joined greedily
            if any(k and p.curve is None for k, p in zip(keep, pieces)):
                continue
            sel = [p if k else FitPiece(p.start, p.end, None, 0.0, p.join, p.stats)
                   for k, p in zip(keep, pieces)]
            merged = []
            for p in sel:
                if merged and p.curve is not None and p.join == "smooth" and \
                        merged[-1].curve is not None and joinable(merged[-1].curve, p.curve):
                    last = merged[-1]
                    merged[-1] = FitPiece(last.start, p.end, join_curves(last.curve, p.curve),
                                          0.0, last.join, {})
                else:
                    merged.append(p)
            c = _cost(merged, run_lines)
            best = c if best is None else min(best, c)
        assert _cost(chosen, run_lines) == best
        assert best <= sum(lines for lines, _, _ in spec)          # never bigger
        assert [p.start for p in chosen][0] == 0 and chosen[-1].end == pieces[-1].end


def test_fit_writes_the_split_chain_as_one_g06_2_curve_and_verify_passes():
    from nurbspost.pipeline.hooks import fit_text
    from nurbspost.pipeline.verify import verify_texts

    pts = spiral()
    text = "G21 G90 G94\nG0 X%.3f Y%.3f Z%.3f\nG1 F2000\n" % tuple(pts[0]) + "".join(
        "X%.3f Y%.3f Z%.3f\n" % tuple(p) for p in pts[1:]) + "M30\n"
    out, report = fit_text(text, tol=0.005)
    assert report["nurbs_curves"] == 1 and out.count("G06.2") == 1
    assert report["regions"][0]["joined_regions"] == 3
    assert report["output_lines"] == 4 + 59 + 1                 # header, curve, G01, M30
    v = verify_texts(text, out, 0.005)
    assert v.ok and v.nurbs_curves == 1 and v.max_point_deviation_mm <= 0.005
    # the other formats keep one curve per piece (BSPLINE takes no repeated interior knot)
    _, bsp = fit_text(text, tol=0.005, format="bspline")
    assert bsp["nurbs_curves"] == 3
