"""The per-region measurements' compiled paths (core/kernels_features.py, kernels_points'
noise offset, kernels_fit.between_points) against their numpy code: the same indices and
the same floats bit for bit, and the same errors. Skipped where numba is not installed."""

import numpy as np
import pytest

pytest.importorskip("numba")

from nurbspost.core import features, kernels, vertices  # noqa: E402
from nurbspost.core.fit_problem import _RegionProblem  # noqa: E402
from nurbspost.core.knots import _between_reference_of  # noqa: E402
from nurbspost.core.smoothing import three_point_radius  # noqa: E402


@pytest.fixture
def both(monkeypatch):
    """``both(f)``: ``(f() with the kernels, f() with the numpy code)``."""
    assert kernels.ENABLED, "numba is importable but the kernels are off (NURBSPOST_JIT=0?)"

    def run(f):
        on = f()
        monkeypatch.setattr(kernels, "ENABLED", False)
        try:
            off = f()
        finally:
            monkeypatch.setattr(kernels, "ENABLED", True)
        return on, off
    return run


def _chains(rng, n):
    """Chains as the fitter sees them (rounded to 1 um, 2-D and 3-D, ridges, ties of equal
    curvature on a circle, random walks) and some exact ones; no consecutive duplicates."""
    for i in range(n):
        m = int(rng.integers(2, 260))
        nd = 2 + i % 2
        kind = i % 5
        if kind == 0:
            p = rng.normal(size=(m, nd))
        elif kind == 1:
            s = np.sort(rng.uniform(0, 10, m))
            p = np.round(np.c_[s, np.sin(s * rng.uniform(0.2, 3)), np.cos(s)][:, :nd] * 20, 3)
        elif kind == 2:
            s = np.arange(m) * 0.05
            p = np.round(np.c_[s, np.abs(np.sin(s)) * 3, 0 * s][:, :nd], 3)
        elif kind == 3:
            s = np.linspace(0, 2 * np.pi, m)
            p = np.c_[np.cos(s), np.sin(s), s][:, :nd] * 10
        else:
            p = np.round(np.cumsum(rng.integers(-2, 3, size=(m, nd)), axis=0) * 0.001
                         + 100 * rng.normal(size=nd), 3)
        p = p[np.r_[True, np.any(p[1:] != p[:-1], axis=1)]]
        if len(p) >= 2:
            yield p


def test_feature_points_by_the_kernel_are_the_numpy_code(both):
    rng = np.random.default_rng(11)
    found = {"inflections": 0, "maxima": 0, "presets": 0}
    for p in _chains(rng, 250):
        mask = rng.random(len(p)) < 0.05
        radius = three_point_radius(p)
        for res, nf, mp in ((0.001, 1.0, 0.5), (0.0, 1.0, None), (0.004, 2.0, 0.2)):
            calls = (
                lambda: features.feature_points(p, mask, resolution=res, noise_factor=nf,
                                                min_prominence=mp, radius=radius),
                lambda: features.feature_points(p, resolution=res, noise_factor=nf, min_prominence=mp),
                lambda: features.inflection_points(p, resolution=res, noise_factor=nf),
                lambda: features.curvature_maxima(p, resolution=res, noise_factor=nf, min_prominence=mp),
                lambda: features.curvature_maxima(p, [len(p) // 2], resolution=res, radius=radius))
            for f in calls:
                on, off = both(f)
                assert on.dtype == off.dtype == np.int64 and np.array_equal(on, off), (p.shape, res, nf, mp)
            found["inflections"] += both(calls[2])[0].size > 0
            found["maxima"] += both(calls[3])[0].size > 0
            found["presets"] += mask.any()
    assert min(found.values()) > 50, found  # the comparisons saw real features


def test_feature_kernels_leave_bad_input_to_the_numpy_errors(both):
    for pts, kw in (([[0, 0], [1, 0], [2, 1], [2, 1], [3, 3]], {}),
                    ([[0, 0], [1, 0], [np.nan, 1], [3, 3], [4, 4]], {}),
                    ([[0, 0], [1, 0], [2, 1], [3, 3], [4, 4]], {"resolution": -1}),
                    ([[0, 0], [1, 0], [2, 1], [3, 3], [4, 4]], {"min_prominence": 2})):
        for f in (features.feature_points, features.curvature_maxima):
            msgs = []
            for on in (True, False):
                kernels.ENABLED = on
                try:
                    with pytest.raises(ValueError) as err:
                        f(pts, **kw)
                finally:
                    kernels.ENABLED = True
                msgs.append(str(err.value))
            assert msgs[0] == msgs[1]


def test_noise_offset_by_the_kernel_is_the_numpy_float(both):
    rng = np.random.default_rng(12)
    nonzero = 0
    for p in _chains(rng, 250):
        if rng.random() < 0.3:  # repeated points: left out by both
            p = np.repeat(p, rng.integers(1, 3, len(p)), axis=0)
        on, off = both(lambda: vertices.noise_offset(p))
        assert type(on) is float and np.float64(on).tobytes() == np.float64(off).tobytes()
        nonzero += on > 0
    assert nonzero > 150
    on, off = both(lambda: vertices.noise_offset([[0, 0], [1, 0], [1, 0], [2, 1], [3, 1]]))
    assert on == off == 0.0  # 4 distinct points
    with pytest.raises(ValueError, match="not finite"):
        vertices.noise_offset([[0, 0], [1, 0], [np.inf, 0], [2, 1], [3, 1], [4, 4]])


@pytest.mark.parametrize("gbsv", [True, False])
def test_between_reference_by_the_kernel_is_the_numpy_floats(both, monkeypatch, gbsv):
    if not gbsv:  # scipy without the dgbsv export: the interpolant by scipy, points compiled
        monkeypatch.setattr(kernels, "GBSV", 0)
    rng = np.random.default_rng(13)
    for p in _chains(rng, 60):
        if len(p) < 4:
            continue
        u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
        prob = _RegionProblem(p, p, u, 0.005, None, np.zeros(0, dtype=np.int64), None)
        on, off = both(lambda: _between_reference_of(prob))
        assert len(on) == len(off) == 3 and on[0].size > 0
        for a, b in zip(on, off):
            assert a.shape == b.shape and a.tobytes() == b.tobytes()


def test_between_reference_leaves_what_it_cannot_solve_to_the_numpy_code(both):
    p = np.c_[np.arange(8.0), np.sin(np.arange(8.0))]
    for u in (np.r_[0.0, 1, 2, 2, 4, 5, 6, 7],          # a repeated parameter
              np.r_[0.0, 1, 2, 3, np.nan, 5, 6, 7]):    # not finite
        prob = _RegionProblem(p, p, u, 0.005, None, np.zeros(0, dtype=np.int64), None)
        on, off = both(lambda: _between_reference_of(prob))
        assert on is None and off is None
    assert kernels.GBSV  # scipy's dgbsv was found: the one-call path was the one compared


def test_solve_is_numpys_solve_bit_for_bit():
    from nurbspost.core.fit_problem import _solve_gufunc
    assert kernels.GESV  # numpy's dgesv was found: the refits take it
    rng = np.random.default_rng(14)
    singular = 0
    for trial in range(300):
        n = int(rng.integers(1, 121))
        d = int(rng.integers(1, 5))
        K = rng.normal(size=(n, n))
        K = K + K.T if trial % 2 else K
        if trial % 5 == 0:
            K[n // 2] = 0.0  # a zero row: singular
        rhs = rng.normal(size=(n, d)) * 10 ** rng.uniform(-3, 3)
        try:
            with np.errstate(invalid="raise", over="ignore", divide="ignore", under="ignore"):
                ref = _solve_gufunc(K, rhs, signature="dd->d")
        except FloatingPointError:
            ref = None
        ok, sol = kernels.solve(K, rhs, kernels.GESV)
        assert ok == (ref is not None), trial
        singular += not ok
        if ok:
            assert sol.tobytes() == ref.tobytes(), trial
    assert 40 < singular < 100
