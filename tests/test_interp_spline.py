"""lsq.interpolating_spline: its direct steps (not-a-knot knots, banded collocation, gbsv)
give make_interp_spline's curve bit for bit, and every case those steps leave to it (other
degrees, repeated or decreasing parameters, non-finite points) behaves as it does."""

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline

from nurbspost.core import lsq
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.lsq import interpolating_spline


def _reference(u, q, k=3):
    k = min(k, len(u) - 1)
    spl = make_interp_spline(np.asarray(u, float), np.asarray(q, float), k=k)
    return NurbsCurve(k, spl.t, spl.c)


def test_direct_steps_are_make_interp_spline():
    assert lsq._SCIPY_INTERP is not None  # the direct path is the one under test
    rng = np.random.default_rng(4)
    for trial in range(40):
        m = int(rng.integers(4, 400))
        d = int(rng.integers(1, 4))
        scale = 10.0 ** rng.integers(-3, 5)
        q = np.round(rng.normal(size=(m, d)).cumsum(axis=0) * scale, 3)
        u = np.cumsum(rng.uniform(1e-3, 2.0, m)) * (1.0 if trial % 3 else 1e-4)
        got = interpolating_spline(u, q)
        want = _reference(u, q)
        assert got.degree == want.degree == 3
        assert np.array_equal(got.knots, want.knots), trial
        assert np.array_equal(got.control_points, want.control_points), trial
        assert np.array_equal(got(u), want(u)), trial
        assert np.max(np.abs(got(u) - q)) <= 1e-6 * max(1.0, np.abs(q).max())  # interpolates
        assert lsq._interp_cubic(u, q) is not None


@pytest.mark.parametrize("case", ["short", "repeated", "decreasing", "nan"])
def test_cases_left_to_make_interp_spline(case):
    u = np.array([0.0, 1.0, 2.5, 3.0, 4.0, 5.5])
    q = np.c_[u, np.sin(u)]
    if case == "short":                      # 3 points: a quadratic, as before
        got, want = interpolating_spline(u[:3], q[:3]), _reference(u[:3], q[:3])
        assert got.degree == want.degree == 2
        assert np.array_equal(got.control_points, want.control_points)
        return
    if case == "repeated":
        u = u.copy()
        u[3] = u[2]
    elif case == "decreasing":
        u = u[::-1].copy()
    else:
        q = q.copy()
        q[2, 1] = np.nan
    assert lsq._interp_cubic(u, q) is None
    with pytest.raises(ValueError) as a:
        interpolating_spline(u, q)
    with pytest.raises(ValueError) as b:
        _reference(u, q)
    assert str(a.value) == str(b.value)
