"""Noise-aware fitting (issue 8, item 4): points that zig-zag more than their rounding explains
(a gentle curve sampled at 0.01 mm with 1 um noise) have their bends and features judged at the
noise they show (:func:`nurbspost.core.vertices.noise_offset`), so the fit follows the curve,
not the noise; points that carry only their rounding are judged as before."""

from __future__ import annotations

import numpy as np
import pytest

import nurbspost.core.fit as core_fit
from nurbspost.core.discretize import discretize_element
from nurbspost.core.fit import Quantizer, fit_chain
from nurbspost.core.path import Arc
from nurbspost.core.vertices import ROUNDING_OFFSET, noise_offset

TOL = 0.005
MM = Quantizer(3, 1.0, 4)


def _design(x):
    return np.c_[x, 3 * np.sin(x / 5), 0.5 * np.cos(x / 7)]


def _noisy_points():
    x = np.arange(0.0, 10.0, 0.01)
    noise = np.random.default_rng(11).integers(-1, 2, (len(x), 2)) * 0.001
    pts = np.round(_design(x), 3)
    pts[:, 1:] += noise
    return np.round(pts, 3)


def _fit(pts):
    return fit_chain(pts, TOL, quantizer=MM, feed=1500.0, join_smooth=True)


def test_noise_offset_tells_noise_from_rounding():
    arc = Arc([150.0, 0.0, 0.0], [150.0 * np.cos(1.2), 150.0 * np.sin(1.2), 0.0], [0.0, 0.0, 0.0])
    cam = discretize_element(arc, 0.010, 3).points          # chord-error sampling, 1 um grid
    assert noise_offset(cam) / ROUNDING_OFFSET <= 0.001     # judged on the grid, as before
    assert noise_offset(_noisy_points()) / ROUNDING_OFFSET > 0.002


@pytest.fixture(scope="module")
def noisy_fit():
    pts = _noisy_points()
    return pts, _fit(pts)


def test_a_noisy_gentle_curve_takes_few_control_points(noisy_fit):
    pts, fit = noisy_fit
    curves = [p for p in fit.pieces if p.curve is not None]
    covered = sum(p.end - p.start + 1 for p in curves)
    assert covered >= len(pts) - 2                         # all but a 1-line start piece
    ctrl = sum(p.curve.n_control for p in curves)
    assert ctrl <= 0.03 * len(pts)                         # 6 control points for 1000 points
    design = _design(np.linspace(pts[0, 0], pts[-1, 0], 5000))
    for p in curves:
        c, q = p.curve, pts[p.start:p.end + 1]
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
        a, b = c.domain
        dev = np.minimum(c.deviation(q), c.project(q, u0=a + (b - a) * s / s[-1])[1])
        assert dev.max() <= TOL                            # every cutter point within tol
        inside = design[(design[:, 0] >= q[0, 0]) & (design[:, 0] <= q[-1, 0])]
        assert c.deviation(inside).max() <= TOL            # and the curve it samples


def test_without_noise_awareness_the_fit_follows_the_noise(noisy_fit, monkeypatch):
    pts, fit = noisy_fit
    ctrl = sum(c.n_control for c in fit.curves)
    monkeypatch.setattr(core_fit, "NOISE_AWARE", False)
    blind = sum(c.n_control for c in _fit(pts).curves)
    assert blind > 5 * ctrl                                # 165 against 6
