"""The compiled kernels (core/kernels.py, numba) against the numpy code they replace: the
same numbers bit for bit, so the fitter takes the same decisions with or without numba.
Skipped where numba is not installed (it is in the test extra)."""

import numpy as np
import pytest

pytest.importorskip("numba")

from nurbspost.core import kernels  # noqa: E402
from nurbspost.core.curve import NurbsCurve  # noqa: E402
from nurbspost.core.fit import fit_chain  # noqa: E402
from nurbspost.core.fit_problem import Quantizer, _RegionProblem  # noqa: E402
from nurbspost.core.lsq import clamped_knots, lsq_spline  # noqa: E402
from scipy.interpolate import _dierckx  # noqa: E402


@pytest.fixture
def numpy_path(monkeypatch):
    """A function running ``f()`` with the kernels switched off."""
    assert kernels.ENABLED, "numba is importable but the kernels are off (NURBSPOST_JIT=0?)"

    def run(f):
        monkeypatch.setattr(kernels, "ENABLED", False)
        try:
            return f()
        finally:
            monkeypatch.setattr(kernels, "ENABLED", True)
    return run


def _random_curve(rng, d=None, degree=3):
    d = int(rng.integers(2, 5)) if d is None else d
    length = float(rng.uniform(1, 50))
    interior = np.sort(rng.uniform(0, length, int(rng.integers(0, 20))))
    if interior.size > 3 and rng.random() < 0.3:  # a repeated interior knot
        interior[2] = interior[1]
    t = np.r_[[0.0] * (degree + 1), interior, [length] * (degree + 1)]
    n = t.size - degree - 1
    cp = np.cumsum(rng.normal(size=(n, d)), axis=0) * rng.uniform(0.1, 10)
    return NurbsCurve(degree, t, cp), length


def test_evaluate_is_scipys_de_boor_bit_for_bit():
    rng = np.random.default_rng(3)
    for trial in range(60):
        degree = (3, 3, 2, 5)[trial % 4]
        c, length = _random_curve(rng, degree=degree)
        t, cc, p = c._tck
        x = np.r_[np.sort(rng.uniform(0, length, 150)), 0.0, length, c.knots]
        for nu in range(4):
            ref = _dierckx.evaluate_spline(t, cc, p, x, nu, False)[:, :c.ndim]
            got = kernels.evaluate(t, cc, p, x, nu, c.ndim)
            assert np.array_equal(ref, got), (trial, degree, nu)


def test_newton_projection_matches_the_vectorised_code(numpy_path):
    rng = np.random.default_rng(7)
    for trial in range(80):
        c, length = _random_curve(rng)
        m = int(rng.integers(1, 150))
        u0 = np.sort(rng.uniform(-0.1 * length, 1.1 * length, m))
        noise = float(rng.choice([1e-4, 1e-2, 1.0]))
        pts = c(np.clip(u0 + rng.normal(scale=0.02 * length, size=m), 0, length)) \
            + rng.normal(scale=noise, size=(m, c.ndim))
        uk, dk = c.project(pts, u0)
        un, dn = numpy_path(lambda: c.project(pts, u0))
        assert np.array_equal(uk, un) and np.array_equal(dk, dn), trial


def _problem(rng, m=120, d=3):
    s = np.cumsum(rng.uniform(0.02, 0.3, m))
    pts = np.c_[s, 2 * np.sin(s / 3), 0.3 * np.cos(s)][:, :d]
    pts = np.ascontiguousarray(np.round(pts, 3))
    u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    return _RegionProblem(pts, pts, u, 0.005, Quantizer(), np.zeros(0, dtype=np.int64),
                          kappa_allow=0.5, contour_tol=0.015, sagitta_cap=0.005)


def _random_candidate(rng, m_max: int, per_knot: int):
    """``(prob, written)``: a random region (:func:`_problem`, 12 to ``m_max`` points, 2-D or
    3-D) and its written least-squares cubic on random knots (about one per ``per_knot``
    points); None where the knots break the Schoenberg-Whitney condition."""
    from nurbspost.core.lsq import SchoenbergWhitneyError

    prob = _problem(rng, m=int(rng.integers(12, m_max)), d=int(rng.integers(2, 4)))
    a, b = prob.u[0], prob.u[-1]
    nk = int(rng.integers(1, max(2, len(prob.u) // per_knot)))
    t = clamped_knots(np.unique(np.round(np.sort(rng.uniform(a, b, nk)), 4)), a, b)
    try:
        return prob, prob.quantizer.curve(lsq_spline(prob.u, prob.targets, t, 3))
    except SchoenbergWhitneyError:
        return None


def test_candidate_checks_match_the_numpy_code(numpy_path):
    """foot points, bow and curvature guards and the least squares of a region, on good
    and bad candidates (from one interior knot to one per six points): the same arrays either way."""
    rng = np.random.default_rng(11)
    for trial in range(30):
        prob = _problem(rng, m=int(rng.integers(20, 200)), d=int(rng.integers(2, 4)))
        assert prob._kernel_points()  # the compiled path is the one under test
        a, b = prob.u[0], prob.u[-1]
        nk = int(rng.integers(1, max(2, len(prob.u) // 6)))
        knots = np.linspace(a, b, nk + 2)[1:-1] + rng.uniform(-0.2, 0.2, nk) * (b - a) / (nk + 1)
        t = clamped_knots(np.unique(np.round(knots, 4)), a, b)
        tangent = None if trial % 3 else np.r_[1.0, 0.0, 0.0][:prob.points.shape[1]]
        interp = np.unique(rng.integers(0, len(prob.u), 3))
        fits = [lsq_spline(prob.u, prob.targets, t, 3, interpolate=interp,
                           start_tangent=tangent)]
        fits.append(numpy_path(lambda: lsq_spline(prob.u, prob.targets, t, 3,
                                                  interpolate=interp, start_tangent=tangent)))
        assert np.array_equal(fits[0].control_points, fits[1].control_points), trial
        written = prob.quantizer.curve(fits[0])
        got = (prob.foot_points(written), )
        ref = (numpy_path(lambda: prob.foot_points(written)), )
        for (dk, uk), (dn, un) in zip(got, ref):
            assert np.array_equal(dk, dn) and np.array_equal(uk, un), trial
        uf = got[0][1]
        # the guards' contract: the same positive values, <= 0 where the numpy code's are
        assert np.array_equal(np.maximum(prob.guards(written, uf), 0.0),
                              np.maximum(numpy_path(lambda: prob.guards(written, uf)), 0.0)), trial


def test_fit_chain_is_the_same_with_and_without_kernels(numpy_path):
    """A whole chain (presets, refinement, knot removal, redistribution): the same pieces,
    knots and control points."""
    s = np.linspace(0, 30, 700)
    pts = np.round(np.c_[s, np.zeros_like(s), 2 * np.sin(s / 4) + np.abs(np.sin(s / 1.5))], 3)
    q = Quantizer()
    got = fit_chain(pts, 0.005, quantizer=q, feed=1500.0, join_smooth=True)
    ref = numpy_path(lambda: fit_chain(pts, 0.005, quantizer=q, feed=1500.0, join_smooth=True))
    assert [(p.start, p.end) for p in got.pieces] == [(p.start, p.end) for p in ref.pieces]
    assert len(got.curves) >= 2
    for a, b in zip(got.curves, ref.curves):
        assert np.array_equal(a.knots, b.knots)
        assert np.array_equal(a.control_points, b.control_points)


def test_band_bound_matches_the_numpy_code(numpy_path):
    """segment_band_bounds (chords per interval from a pilot, sample curvature, the
    three-segment bound): the same per-segment bounds, also for foot parameters out of order
    or outside the domain."""
    from nurbspost.core.distance import segment_band_bounds

    rng = np.random.default_rng(5)
    for trial in range(60):
        c, length = _random_curve(rng)
        m = int(rng.integers(2, 150))
        uf = np.sort(rng.uniform(-0.05 * length, 1.05 * length, m))
        if trial % 4 == 0:
            uf = uf[rng.permutation(m)]
        pts = c(np.clip(uf, 0, length)) + rng.normal(scale=float(rng.choice([1e-4, 1e-2, 0.3])),
                                                     size=(m, c.ndim))
        got = segment_band_bounds(c, pts, uf)
        assert np.array_equal(got, numpy_path(lambda: segment_band_bounds(c, pts, uf))), trial
        assert got.shape == (m - 1,) and np.all(got >= 0)


def test_schoenberg_whitney_check_matches_the_numpy_code(numpy_path):
    from nurbspost.core.lsq import SchoenbergWhitneyError, check_schoenberg_whitney

    def verdict(u, t):
        try:
            check_schoenberg_whitney(u, t, 3)
        except SchoenbergWhitneyError as exc:
            return str(exc)
        return None

    rng = np.random.default_rng(2)
    outcomes = set()
    for trial in range(300):
        u = np.sort(rng.uniform(0, 1, int(rng.integers(2, 30))))
        u[0], u[-1] = 0.0, 1.0
        interior = np.sort(rng.uniform(0, 1, int(rng.integers(0, 12))))
        t = np.r_[[0.0] * 4, interior, [1.0] * 4]
        got = verdict(u, t)
        assert got == numpy_path(lambda: verdict(u, t)), trial
        outcomes.add(got is None)
    assert outcomes == {True, False}  # both verdicts occur


def test_between_test_matches_the_numpy_code(numpy_path):
    """knot removal's cheapest test (the curve near the points' interpolating spline between
    them): the same verdict; both verdicts occur."""
    from nurbspost.core.knots import _within_between

    rng = np.random.default_rng(9)
    verdicts = []
    for trial in range(80):
        c, length = _random_curve(rng, d=3)
        us = np.sort(rng.uniform(0, length, 90))
        ref = c(us) + rng.normal(scale=0.002, size=(90, 3))
        tangent = c(us, 1)
        tangent = tangent / np.linalg.norm(tangent, axis=1)[:, None]
        tol = float(rng.choice([0.001, 0.003, 0.01]))
        got = _within_between(c, (us, ref, tangent), tol)
        assert got == numpy_path(lambda: _within_between(c, (us, ref, tangent), tol)), trial
        verdicts.append(got)
    assert True in verdicts and False in verdicts


def test_one_kernel_call_builds_every_kernel_in_every_module():
    """core/jit.py: the first kernel call replaces every placeholder by its dispatcher, in
    the face and in each kernels_* module, also the names one module imports from another
    (a compiled kernel finds its callees through its module's globals)."""
    import numba
    from nurbspost.core import jit, kernels_band, kernels_fit, kernels_lsq, kernels_spline

    kernels.schoenberg_whitney(np.linspace(0.0, 1.0, 9), np.r_[[0.0] * 4, 0.5, [1.0] * 4], 3)
    mods = (kernels, kernels_spline, kernels_fit, kernels_lsq, kernels_band)
    lazy = [(m.__name__, k) for m in mods for k, v in vars(m).items() if isinstance(v, jit._Lazy)]
    assert lazy == []
    assert kernels.foot_points is kernels_fit.foot_points
    assert kernels_fit._pos is kernels_spline._pos
    assert isinstance(kernels_band._segdist, numba.core.registry.CPUDispatcher)


@pytest.mark.parametrize("gesv", [True, False])
def test_compiled_refit_is_the_numpy_refit(numpy_path, monkeypatch, gesv):
    """_fit_with_knots by the kernels (knot rounding, KKT system, numpy's solve, residual test,
    end points, the writer's rounding kept with the curve) against the numpy code: the same
    knots and control points, rounded ones too, and the same errors; the compiled path
    decides most refits itself (its verdicts are counted). Both with numpy's dgesv called
    from the kernel and (a numpy build without it) through np.linalg.solve's gufunc."""
    from nurbspost.core import fit_problem

    if gesv:
        assert kernels.GESV
    else:
        monkeypatch.setattr(kernels, "GESV", 0)
    from nurbspost.core.lsq import SchoenbergWhitneyError

    def outcome(prob, knots):
        prob._lsq = None
        try:
            c = fit_problem._fit_with_knots(prob, knots)
        except SchoenbergWhitneyError as exc:
            return str(exc)
        w = prob.quantizer.curve(c)
        return c.knots, c.control_points, w.knots, w.control_points

    compiled = {"done": 0, "numpy": 0}
    real = fit_problem._fit_compiled

    def counting(prob, knots):
        fit = real(prob, knots)
        compiled["done" if fit is not None else "numpy"] += 1
        return fit

    rng = np.random.default_rng(13)
    errors = 0
    for trial in range(60):
        d = int(rng.integers(2, 4))
        prob = _problem(rng, m=int(rng.integers(8, 220)), d=d)
        if trial % 4 == 1:
            prob.start_tangent = rng.normal(size=d)
        if trial % 3 == 2:
            prob.interpolate = np.unique(rng.integers(0, len(prob.u), 4))
        if trial % 5 == 3:
            prob = _RegionProblem(prob.points, prob.targets, prob.u, prob.tol,
                                  Quantizer(decimals=4, unit_mm=25.4, knot_decimals=3),
                                  prob.interpolate)
        a, b = prob.u[0], prob.u[-1]
        nk = int(rng.integers(0, max(1, len(prob.u) // 3)))  # up to too many knots: SW errors
        knots = rng.uniform(a - 0.05 * (b - a), b + 0.05 * (b - a), nk)
        if nk > 2 and trial % 2:
            knots[1] = knots[0]                                 # a repeat
        try:
            fit_problem._fit_compiled = counting
            got = outcome(prob, knots)
        finally:
            fit_problem._fit_compiled = real
        ref = numpy_path(lambda: outcome(prob, knots))
        if isinstance(ref, str):
            errors += 1
            assert got == ref, trial
        else:
            assert all(np.array_equal(x, y) for x, y in zip(got, ref)), trial
    assert errors > 0 and compiled["done"] > 30  # both outcomes, and the kernels did decide


def test_refit_finish_leaves_refinement_and_singular_systems_to_numpy():
    """The residual test: a solution the residual shows inexact (or not finite) is not
    finished by the kernel (numpy refines it, or fails it)."""
    rng = np.random.default_rng(4)
    prob = _problem(rng, m=60)
    t = clamped_knots(np.round(np.linspace(prob.u[0], prob.u[-1], 6)[1:-1], 4), prob.u[0], prob.u[-1])
    idx = np.array([0, 59], dtype=np.int64)
    verdict, t2, K, rhs = kernels.refit_system(prob.u, prob.targets, t[4:-4].copy(), 1e4, idx,
                                               np.zeros(3), False, 120)
    assert verdict == kernels.REFIT_OK and np.array_equal(t2, t)
    sol = np.linalg.solve(K, rhs)
    args = (prob.u, prob.targets, t, 1e4, 1e3, 1.0)
    assert kernels.refit_finish(K, rhs, sol, *args)[0] == kernels.REFIT_OK
    off = sol.copy()
    off[3, 0] += 1e-6 * (1 + abs(off[3, 0]))            # a residual far beyond 1e-12
    assert kernels.refit_finish(K, rhs, off, *args)[0] == kernels.REFIT_NUMPY
    bad = sol.copy()
    bad[0, 1] = np.inf
    assert kernels.refit_finish(K, rhs, bad, *args)[0] != kernels.REFIT_OK


def test_one_call_guards_match_the_numpy_code_and_defer_near_ties(numpy_path):
    """kernels.guards_bound (bow and curvature guards in one call, segments proven by
    certified bounds, curvature verdicts by libm's power with a margin): the numpy code's
    positive values, and <= 0 wherever the numpy code has <= 0; a curvature within the
    margin of kappa_allow is left to the three-stage path (numpy's power)."""
    from nurbspost.core.curve import curvature_of

    rng = np.random.default_rng(21)
    seen = {"sure": 0, "deferred": 0, "marked": 0, "proven": 0, "sampled": 0}
    for trial in range(40):
        got = _random_candidate(rng, 160, 8)
        if got is None:
            continue
        prob, written = got
        uf = prob.foot_points(written)[1]
        h = np.diff(uf)
        kap = np.maximum.reduce([curvature_of(written(uf[:-1] + f * h, 1), written(uf[:-1] + f * h, 2))
                                 for f in (0.0, 0.5, 1.0)])
        # a limit some segments exceed; every third trial exactly one segment's curvature
        prob.kappa_allow = float(kap[len(kap) // 2] if trial % 3 == 0 else np.median(kap) * 1.3)
        prob.bow_check = trial % 5 != 4
        prob.guards(written, uf)                      # fills the bow allowance
        allowance = prob._allowance if prob.bow_check else np.zeros(len(uf) - 1)
        _, sure, proven = kernels.guards_bound(*written.kernel_tck(), prob.points, uf,
                                               prob.bow_check, True, allowance, prob.kappa_allow)
        seen["sure" if sure else "deferred"] += 1
        got = prob.guards(written, uf)
        want = numpy_path(lambda: prob.guards(written, uf))
        assert np.array_equal(np.maximum(got, 0.0), np.maximum(want, 0.0)), trial
        if sure:
            seen["proven"] += proven
            seen["sampled"] += int(np.sum(got == want))
        seen["marked"] += int(np.any(got == 1e-12) or np.any(kap > prob.kappa_allow))
    assert seen["sure"] > 10 and seen["deferred"] > 5 and seen["marked"] > 10, seen
    assert seen["proven"] > 100 and seen["sampled"] > 100, seen


def test_curvature_by_the_kernel_is_curvature_of(numpy_path):
    """NurbsCurve.curvature: the Gram parts compiled, numpy's power: the same floats as
    curvature_of on scipy's derivatives, for parameters outside the domain, at knots, nan,
    and in any array shape."""
    rng = np.random.default_rng(17)
    for trial in range(40):
        c, length = _random_curve(rng)
        u = np.r_[rng.uniform(-0.1 * length, 1.1 * length, 120), 0.0, length, c.knots, np.nan]
        if trial % 2:
            u = u[:120].reshape(8, 15)
        got = c.curvature(u)
        assert got.shape == u.shape
        assert np.array_equal(got, numpy_path(lambda: c.curvature(u))), trial


def test_refits_and_verdicts_are_kept_per_problem_and_dropped_when_it_changes():
    """A region problem refits a knot vector once (the same curve object again) and judges a
    curve once per tolerance; a replaced field (start tangent, curvature limit) is a new
    problem for both."""
    from nurbspost.core import fit_problem

    rng = np.random.default_rng(8)
    prob = _problem(rng, m=150)
    knots = prob.u[3:-3:3]
    c1 = fit_problem._fit_with_knots(prob, knots)
    assert fit_problem._fit_with_knots(prob, np.r_[knots[::-1], knots[:3]]) is c1  # same knots
    w = prob.quantizer.curve(c1)
    v1 = prob.written_passes(w, prob.tol)
    assert v1 is True and prob.written_passes(w, prob.tol) is v1
    prob.kappa_allow = 1e-9                      # nothing this curved passes now
    assert prob.written_passes(w, prob.tol) is False
    prob.start_tangent = np.array([0.0, 1.0, 0.0])
    c2 = fit_problem._fit_with_knots(prob, knots)
    assert c2 is not c1 and not np.array_equal(c2.control_points, c1.control_points)


def test_three_point_radius_kernel_is_the_numpy_code(numpy_path):
    """smoothing.three_point_radius by the kernel: the numpy code's floats in 2-D and 3-D
    (large and tiny coordinates, exactly collinear points), and
    the numpy code's error for a zero-length segment."""
    from nurbspost.core.smoothing import three_point_radius

    rng = np.random.default_rng(3)
    checked = 0
    for trial in range(40):
        d = 2 + trial % 2
        m = int(rng.integers(2, 300))
        scale = 10.0 ** rng.integers(-90, 90) if trial % 4 == 3 else 10.0 ** rng.integers(-3, 4)
        p = np.round(rng.normal(size=(m, d)).cumsum(axis=0) * scale, 3 if trial % 2 else 12)
        if trial % 5 == 0 and m > 4:
            p[2] = 0.5 * (p[1] + p[3])             # collinear (to rounding)
            p[m // 2] = p[m // 2 - 1] + 2.0 * (p[m // 2 - 1] - p[m // 2 - 2])  # straight on
        p = np.ascontiguousarray(p)
        if np.any(np.all(np.diff(p, axis=0) == 0, axis=1)):
            continue
        got = three_point_radius(p)
        want = numpy_path(lambda: three_point_radius(p))
        assert np.array_equal(got, want), trial
        if m > 6:  # every second point: a strided view, as fit.wide_three_point_radius takes
            sub = p[trial % 2::2]
            if not np.any(np.all(np.diff(sub, axis=0) == 0, axis=1)):
                assert np.array_equal(three_point_radius(sub),
                                      numpy_path(lambda: three_point_radius(sub))), trial
        checked += 1
        if trial % 7 == 0 and m > 3:
            q = p.copy()
            q[m // 2] = q[m // 2 - 1]
            with pytest.raises(ValueError) as a:
                three_point_radius(q)
            with pytest.raises(ValueError) as b:
                numpy_path(lambda: three_point_radius(q))
            assert str(a.value) == str(b.value) and "coincide" in str(a.value)
            q[m // 2, 0] = np.nan  # a coordinate not finite: the numpy code's error too
            with pytest.raises(ValueError, match="not finite") as a:
                three_point_radius(q)
            with pytest.raises(ValueError) as b:
                numpy_path(lambda: three_point_radius(q))
            assert str(a.value) == str(b.value)
    assert checked > 30
    # exact collinearity and the ends: inf, as the numpy code has it
    line = np.c_[np.arange(6.0), 2 * np.arange(6.0), np.zeros(6)]
    assert np.all(np.isinf(three_point_radius(line)))
