"""Knots moved, not only removed (issue 8, item 4): :func:`nurbspost.core.fit.redistribute_knots`.

Chord-error sampled designs (10 um, rounded to 1 um, as bench/compare_methods.py makes them) are
fitted at 5 um as ``nurbspost fit`` does; with the redistribution they take fewer control points
than with knot removal alone, and no more than FITPACK's ``splprep`` tuned to the same
tolerance, while every promise holds: cutter points within tol (independent Newton measure),
the design within tol of the curve, no more curvature extrema and at most 1.2 times the
curvature variation.
"""

from __future__ import annotations

import numpy as np
import pytest

import nurbspost.core.fit as core_fit
from bench_scripts import load_script
from nurbspost.core.fit import fit_chain
from nurbspost.core.knot_placement import curvature_shape

_BENCH = load_script("bench/compare_methods.py")
TOL = _BENCH.TOL


def _fit(pts):
    return fit_chain(pts, TOL, quantizer=_BENCH.MM, feed=_BENCH.FEED)


def _path(name):
    fn = {"clothoid": _BENCH.clothoid(), "helix": _BENCH.helix(), "ellipse": _BENCH.ellipse()}
    return _BENCH.analytic_path(name, fn[name])


@pytest.fixture(scope="module")
def fits():
    out = {}
    for name in ("clothoid", "helix", "ellipse"):
        path = _path(name)
        pts, feed = path.chains[0]
        out[name] = (path, pts, feed, _fit(pts))
    return out


@pytest.mark.parametrize("name", ["clothoid", "helix", "ellipse"])
def test_moved_knots_beat_removal_alone_and_keep_every_promise(name, fits, monkeypatch):
    path, pts, _, fit = fits[name]
    assert len(fit.pieces) == 1 and fit.pieces[0].curve is not None
    curve = fit.pieces[0].curve
    assert fit.pieces[0].stats.get("knots_redistributed", 0) >= 1
    # every cutter point within tol (an upper bound of the true distance), the design too
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    a, b = curve.domain
    dev = np.minimum(curve.deviation(pts), curve.project(pts, u0=a + (b - a) * s / s[-1])[1])
    assert dev.max() <= TOL
    dense, _ = path.design.dense(4000)
    assert curve.deviation(dense).max() <= TOL
    # against knot removal alone: fewer control points, no worse curvature shape
    monkeypatch.setattr(core_fit, "redistribute_knots", lambda prob, written, **kw: (written, 0))
    removal = _fit(pts).pieces[0].curve
    monkeypatch.undo()
    assert curve.n_control < removal.n_control   # clothoid 21 vs 27, helix 30 vs 35, ellipse 23 vs 25
    tv, extrema = curvature_shape(curve)
    tv0, extrema0 = curvature_shape(removal)
    assert extrema <= extrema0 and tv <= 1.2 * tv0


@pytest.mark.parametrize("name", ["clothoid", "helix", "ellipse"])
def test_no_more_control_points_than_splprep(name, fits):
    _, pts, feed, fit = fits[name]
    splprep = _BENCH.METHODS["splprep"](pts, feed, _BENCH.MM)   # bisection on s, same tol
    # clothoid 21 vs 33, helix 30 vs 38, ellipse 23 vs 23 (24 before the curvature placement)
    assert fit.pieces[0].curve.n_control <= sum(c.n_control for _, _, c in splprep if c is not None)
