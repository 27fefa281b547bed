"""Controller models (nurbspost.core.controller): FIR corner smoothing in closed form, the same
limits for G01 and curves, within_limits, the shipped hsm profile and the TOML key."""

import math

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli
from nurbspost.core.controller import limit_check, naive_cam_merge, schedule_run
from nurbspost.core.feed import (axis_kinematics, curvature_jump_speed, fir_corner_speed,
                                 polyline_profile)
from nurbspost.core.feed_schedule import _jerk_time
from nurbspost.core.machine import Machine, MachineError, load_machine, machine_from_dict
from nurbspost.core.path import Line

M = Machine()  # V 100, A 1000, J 10000, T 1 ms -> Tj = 0.1 s


def test_fir_corner_speed_closed_form():
    Tj, _ = _jerk_time("fir", M)
    assert Tj == pytest.approx(0.1)
    for deg in (5.0, 30.0, 90.0, 150.0):
        phi = math.radians(deg)
        d_in = np.array([[1.0, 0, 0]])
        d_out = np.array([[math.cos(phi), math.sin(phi), 0]])
        dd = np.abs(d_out - d_in)[0]
        for dev in (0.005, 10.0):
            v, Tb = (x[0] for x in fir_corner_speed(d_in, d_out, dev, M, Tj, return_time=True))

            def at(T):  # the bounds for a blend time T (T >= Tj): rounding, axis accel, the
                # blend's acceleration vector within a_normal (as a curve's normal accel), jerk
                return min(3 * dev / (T * math.sin(phi / 2)), *(1000 * T / x for x in dd if x > 0),
                           1000 * T / (2 * math.sin(phi / 2)),
                           *(10000 * T ** 2 / x for x in dd if x > 0))
            # brute force over blend times: the largest corner speed, at Tb
            grid = Tj * np.logspace(0, 3, 30001)
            best = max(at(T) for T in grid)
            assert v == pytest.approx(best, rel=1e-3) and v == pytest.approx(at(Tb), rel=1e-9)
            assert Tb >= Tj
        if deg == 90:  # small tolerance: the filter time itself is the longest blend allowed
            v, Tb = (x[0] for x in fir_corner_speed(d_in, d_out, 0.005, M, Tj, return_time=True))
            assert Tb == Tj and v == pytest.approx(3 * 0.005 / (Tj * math.sin(phi / 2)))
    # reversal stops, straight on is free
    assert fir_corner_speed(np.array([[1.0, 0, 0]]), np.array([[-1.0, 0, 0]]), 0.005, M, Tj)[0] == 0
    assert np.isinf(fir_corner_speed(np.array([[1.0, 0, 0]]), np.array([[1.0, 0, 0]]), 0.005, M, Tj)[0])


def test_two_stage_fir_blend_rounding_acceleration_jerk_numerically():
    """Pass a sharp corner crossed at constant speed through two box filters of Tj (numerical
    convolution, independent of the code): rounding v Tj sin(phi/2) / 3, peak axis
    acceleration v |dd_i| / Tj, peak jerk v |dd_i| / Tj^2."""
    v, Tj, h = 50.0, 0.1, 1e-4
    phi = math.radians(60)
    d_in, d_out = np.array([1.0, 0.0]), np.array([math.cos(phi), math.sin(phi)])
    t = np.arange(-0.5, 0.5, h)
    X = np.where(t[:, None] < 0, v * t[:, None] * d_in, v * t[:, None] * d_out)
    n = int(round(Tj / h))
    box = np.ones(n) / n
    Y = np.column_stack([np.convolve(np.convolve(X[:, i], box, "same"), box, "same") for i in range(2)])
    mid = slice(int(0.2 / h), int(0.8 / h))
    rounding = np.min(np.linalg.norm(Y[mid], axis=1))  # distance of the blend from the vertex
    assert rounding == pytest.approx(v * Tj * math.sin(phi / 2) / 3, rel=2e-3)
    acc = np.diff(Y[mid], 2, axis=0) / h ** 2
    assert np.abs(acc).max(axis=0) == pytest.approx(v * np.abs(d_out - d_in) / Tj, rel=2e-3)
    jrk = np.diff(Y[mid], 3, axis=0) / h ** 3
    assert np.abs(jrk).max(axis=0) == pytest.approx(v * np.abs(d_out - d_in) / Tj ** 2, rel=2e-2)


def test_corner_crossed_at_the_limit_shows_the_limit():
    """90 deg corner, generous tolerance: the blend's acceleration vector v (d_out - d_in) / Tb
    has magnitude sqrt(2) v / Tb, within A = 1000 at v_c = A Tj / sqrt(2) = 70.7 mm/s; the
    rounding 6 dev / (Tj sqrt(2)) binds just below (dev 1.66: 70.43 mm/s, blend time Tj).
    Crossed at v_c, the modelled axis acceleration and jerk at the corner reach the blend's
    v_c / Tb per axis and J, not the v / T spikes."""
    pts = np.array([[0.0, 0, 0], [200, 0, 0], [200, 200, 0]])
    dev = 1.66  # the corner's best blend time is then just the filter time
    vc, Tb = (x[0] for x in fir_corner_speed(np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]),
                                             dev, M, 0.1, return_time=True))
    assert vc == pytest.approx(6 * dev / (0.1 * math.sqrt(2)), rel=1e-9) and Tb == pytest.approx(0.1)
    assert math.sqrt(2) * vc / Tb <= 1000 * 1.0001
    F = 60 * vc  # crossed at cruise, no ramp after the corner
    p = polyline_profile(pts, F, M, dev, model="fir", ds=0.05)
    k = axis_kinematics(p)
    # crossed at vc: the Y acceleration is the blend's alone, its triangle peak v |dd_y| / Tb
    # (sampled at T: within T / (2 Tb) of the apex); X also has the start ramp (A)
    assert vc / Tb * (1 - 0.001 / (2 * Tb)) * 0.999 <= k["amax"][1] <= vc / Tb * 1.001
    assert k["amax"][0] <= 1000 * 1.001
    assert np.all(k["jmax"][:2] <= 2 * 10000 * 1.001)  # the FIR guarantee (ramps), corner at J
    j = polyline_profile(pts, F, M, dev, model="junction", ds=0.05)
    kj = axis_kinematics(j)
    assert kj["amax"].max() > 5 * 1000  # the junction model's direction jump


def test_curvature_jump_speed():
    dK = np.array([[0.0, 0.05, 0.0], [0.01, 0.0, 0.0]])
    v = curvature_jump_speed(dK, M, 0.1)
    assert v == pytest.approx([math.sqrt(10000 * 0.1 / 0.05), math.sqrt(10000 * 0.1 / 0.01)])


def _smooth(n=101, R=60.0):
    s = np.linspace(0, 1.2, n)
    return np.round(np.c_[R * np.cos(s), R * np.sin(s), np.zeros(n)], 3)


def test_within_limits_jerk_vs_junction():
    hsm = load_machine("hsm")
    els = [Line(a, b) for a, b in zip(_smooth()[:-1], _smooth()[1:])]
    feeds = np.full(len(els), 20000.0)
    out = {}
    for ctl in ("jerk", "junction"):
        p = schedule_run(els, feeds, hsm, ctl, tol=0.005, ds=0.02)
        out[ctl] = limit_check(axis_kinematics(p), hsm, ctl)
    assert out["jerk"]["within_limits"], out["jerk"]
    assert not out["junction"]["within_limits"]
    assert out["junction"]["worst_excess"]["ratio"] > 1.5


def test_hsm_profile_and_controller_key(tmp_path):
    m = load_machine("hsm")
    assert (m.name, m.controller, m.velocity[0], m.acceleration[0], m.jerk[0], m.period,
            m.chord_error) == ("hsm", "jerk", 500.0, 1000.0, 10000.0, 0.001, 0.001)
    assert machine_from_dict({"controller": "linuxcnc"}).controller == "linuxcnc"
    with pytest.raises(MachineError, match="controller"):
        machine_from_dict({"controller": "fanuc"})
    f = tmp_path / "m.toml"
    f.write_text('controller = "junction"\n[axes]\nvelocity = 200\n')
    assert load_machine(f).controller == "junction"
    assert machine_from_dict(m.to_dict()) == m


def test_analyze_json_names_controller_and_limits(tmp_path):
    from conftest import g01_program

    p = tmp_path / "a.nc"
    p.write_text(g01_program(_smooth(), feed=20000.0))
    for ctl in ("jerk", "linuxcnc", "junction"):
        res = CliRunner().invoke(cli, ["analyze", str(p), "--json", "--machine", "hsm",
                                       "--controller", ctl, "--no-exact-stop"])
        assert res.exit_code == 0, res.output
        import json

        d = json.loads(res.output)
        assert d["controller"] == ctl and d["machine"] == "hsm"
        lim = d["limits"]
        assert lim["max_axis_accel_mm_s2"] > 0 and "worst_excess" in lim
        assert d["within_limits"] == lim["within_limits"]
    res = CliRunner().invoke(cli, ["analyze", str(p), "--controller", "nope"])
    assert res.exit_code == 2


def test_naive_cam_merge():
    s = np.linspace(0, math.pi / 2, 200)
    P = np.c_[20 * np.cos(s), 20 * np.sin(s), np.zeros_like(s)]
    keep = naive_cam_merge(P, 0.005)
    assert keep[0] == 0 and keep[-1] == 199
    for a, b in zip(keep[:-1], keep[1:]):  # every absorbed point within tol of its line
        B, M_ = P[a], P[b] - P[a]
        t0 = np.clip((P[a:b + 1] - B) @ M_ / (M_ @ M_), 0, 1)
        assert np.linalg.norm(P[a:b + 1] - (B + t0[:, None] * M_), axis=1).max() <= 0.005
    assert len(keep) == 41  # sagitta 0.005 on R20: lines of 5 chords (0.79 mm; 6 would bow 5.6 um)
    line = np.c_[np.linspace(0, 10, 300), np.zeros(300), np.zeros(300)]
    assert len(naive_cam_merge(line, 0.005)) == 4  # at most 101 points per merged line


def test_rotary_axis_limits_in_the_toml(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text("[axes.C]\nvelocity = 3600\nacceleration = 20000\n[axes.A]\njerk = 1e6\n")
    m = load_machine(f)
    assert m.rotary_limits("C") == (3600.0, 20000.0, math.inf)
    assert m.rotary_limits("A") == (math.inf, math.inf, 1e6) and m.rotary_limits("B") is None
    assert machine_from_dict(m.to_dict()) == m
    f.write_text("[axes.C]\nvelocty = 3600\n")
    with pytest.raises(MachineError, match="velocty"):
        load_machine(f)
    f.write_text("[axes.C]\nvelocity = -1\n")
    with pytest.raises(MachineError, match="axes.C.velocity"):
        load_machine(f)


def test_triangle_sum_matches_brute_force():
    from nurbspost.core.feed import triangle_sum

    rng = np.random.default_rng(3)
    x = np.sort(rng.uniform(-2, 12, 400))
    c, w, h = rng.uniform(0, 10, 30), rng.uniform(0.01, 3, 30), rng.uniform(0, 5, 30)
    brute = (h[None, :] * np.clip(1 - np.abs(x[:, None] - c[None, :]) / w[None, :], 0, None)).sum(1)
    assert np.allclose(triangle_sum(x, c, w, h), brute, atol=1e-9)


def test_g01_and_curve_under_the_same_acceleration_budget_on_a_stiff_machine():
    """J 1e6 (Tj = T = 1 ms), R20 circle: as 0.1 mm G01 chords and as four G3 arcs under `jerk`.
    The corner blends of the chords add up to the arc's centripetal acceleration, and both share
    the acceleration vector's budget A with the speed changes (the blends' acceleration counts in
    ``sqrt(A^2 - a_n^2)`` as a curve's does): both stay within the axis limits, and the chords do
    not cruise faster than the arcs' sqrt(0.866 A R) (before, they ran 7 % faster with the axis
    acceleration 47 % over A on the golden example), and stay within the axis limits where the
    speed changes too."""
    m = machine_from_dict({"axes": {"velocity": 500.0, "acceleration": 1000.0, "jerk": 1e6},
                           "period": 0.001, "chord_error": 0.001})
    R, n = 20.0, 1257
    t = 2 * math.pi * np.arange(n + 1) / n
    P = np.c_[R * np.cos(t), R * np.sin(t), np.zeros(n + 1)]
    lines = [Line(a, b) for a, b in zip(P[:-1], P[1:])]
    from nurbspost.core.path import Arc

    arcs = [Arc([R * math.cos(a), R * math.sin(a), 0], [R * math.cos(a + math.pi / 2),
                R * math.sin(a + math.pi / 2), 0], [0, 0, 0]) for a in np.arange(4) * math.pi / 2]
    out = {}
    for name, els in (("g01", lines), ("arcs", arcs)):
        p = schedule_run(els, np.full(len(els), 20000.0), m, "jerk", tol=0.005)
        chk = limit_check(axis_kinematics(p, m), m, "jerk")
        assert chk["within_limits"], (name, chk)
        out[name] = p
    v_arc = math.sqrt(0.866 * 1000 * R)
    assert out["arcs"].v.max() == pytest.approx(v_arc, rel=2e-3)
    assert out["g01"].v.max() <= v_arc * 1.01
    # where the speed changes along the chords (a spiral r = R (1 + t / 4 pi): the curvature
    # limit falls all the way), the blends' acceleration and the speed change share A
    # (without that: 1025 mm/s^2, 2.5 % over A)
    r = R * (1 + 0.5 * t / (2 * math.pi))
    S = np.c_[r * np.cos(t), r * np.sin(t), np.zeros(n + 1)]
    spiral = [Line(a, b) for a, b in zip(S[:-1], S[1:])]
    p = schedule_run(spiral, np.full(n, 20000.0), m, "jerk", tol=0.005)
    chk = limit_check(axis_kinematics(p, m), m, "jerk")
    assert chk["within_limits"] and chk["max_axis_accel_mm_s2"] <= 1000.0, chk
