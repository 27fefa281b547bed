"""The certified bounds of the compiled kernels (core/kernels_guards.py, band_verdict in
core/kernels_band.py): what a bound proves, sampling confirms; every verdict is the one of
the sampled checks. Skipped where numba is not installed (it is in the test extra)."""

import numpy as np
import pytest

pytest.importorskip("numba")

from nurbspost.core import kernels  # noqa: E402

from test_kernels import _random_candidate  # noqa: E402


def test_bounded_guards_prove_only_what_sampling_confirms():
    """The bounds of kernels.guards_bound on tight allowances: a segment the bounds prove
    has every sampled bow value (the 1/4, 1/2, 3/4 samples of the numpy code) within its
    allowance, and every segment whose samples exceed it gets exactly the sampled excess;
    allowances set just above the sampled bows leave some segments to sampling."""
    from nurbspost.core.distance import segment_distances

    rng = np.random.default_rng(5)
    proven_total = 0
    exceeded = 0
    for trial in range(30):
        got = _random_candidate(rng, 120, 6)
        if got is None:
            continue
        prob, written = got
        uf = prob.foot_points(written)[1]
        lo, h = uf[:-1], np.diff(uf)
        p = prob.points
        bow = np.max([segment_distances(written(lo + f * h), p[:-1], p[1:])
                      for f in (0.25, 0.5, 0.75)], axis=0)
        # allowances from 0.5x to 3x the sampled bow: both sides of every margin
        allowance = np.ascontiguousarray(bow * rng.uniform(0.5, 3.0, bow.size))
        out, sure, proven = kernels.guards_bound(*written.kernel_tck(), p, uf, True, False,
                                                 allowance, np.inf)
        assert sure
        over = bow > allowance
        assert np.array_equal(out[over], bow[over] - allowance[over]), trial
        assert np.all(out[~over] <= 0.0), trial
        proven_total += proven
        exceeded += int(over.sum())
    assert proven_total > 50 and exceeded > 50, (proven_total, exceeded)


def test_band_verdict_is_the_band_bounds_verdict():
    """kernels.band_verdict (certified interval bounds, samples where they do not decide,
    libm's power with a margin): PASS only where every bound of segment_band_bounds is within
    contour_tol, FAIL only where one is beyond it, a tolerance set exactly on the largest
    bound left to the bounds (NUMPY); all three occur, and candidates pass without samples."""
    from nurbspost.core.distance import BAND_SAGITTA, segment_band_bounds

    rng = np.random.default_rng(8)
    seen = {kernels.BAND_PASS: 0, kernels.BAND_FAIL: 0, kernels.BAND_NUMPY: 0}
    for trial in range(30):
        got = _random_candidate(rng, 160, 6)
        if got is None:
            continue
        prob, written = got
        uf = np.ascontiguousarray(prob.foot_points(written)[1])
        bounds = segment_band_bounds(written, prob.points, uf)
        top = float(bounds.max())
        for ct in (top * 4.0, top * 1.05, top, top * 0.95, top * 0.5):
            v = kernels.band_verdict(*written.kernel_tck(), prob.points, uf, BAND_SAGITTA, ct)
            exact = bool(np.all(bounds <= ct))
            assert v == kernels.BAND_NUMPY or (v == kernels.BAND_PASS) == exact, (trial, ct)
            seen[v] += 1
        if np.any(np.diff(uf) < 0):  # foot parameters out of order: the bounds decide
            assert kernels.band_verdict(*written.kernel_tck(), prob.points, uf, BAND_SAGITTA,
                                        top * 4.0) == kernels.BAND_NUMPY
    assert all(n > 10 for n in seen.values()), seen
