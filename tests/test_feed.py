"""Machine model and feed scheduler against closed-form answers."""

import math

import numpy as np
import pytest

from nurbspost.core import machine as machine_mod
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.feed import (
    Limit, curve_profile, junction_speed, polyline_profile, profile_metrics, schedule_feed,
    static_limits)
from nurbspost.core.machine import Machine, MachineError, load_machine, machine_from_dict
from nurbspost.core.path import Arc, Line

V, A, J = 100.0, 1000.0, 10000.0  # the default machine


def trapezoid_time(L, v, a):
    """Rest-to-rest time over L with speed v and acceleration a."""
    if L >= v * v / a:
        return L / v + v / a
    return 2.0 * math.sqrt(L / a)


def scurve_time(L, v, a, j):
    """Time-optimal jerk-limited rest-to-rest time when v >= a^2/j and cruise exists."""
    assert v >= a * a / j and L >= v * (v / a + a / j)
    return L / v + v / a + a / j


def rational_circle(R):
    w = math.sqrt(0.5)
    cp = R * np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]],
                      dtype=float)
    kn = [0, 0, 0, .25, .25, .5, .5, .75, .75, 1, 1, 1]
    return NurbsCurve(2, kn, cp, [1, w, 1, w, 1, w, 1, w, 1])


# ----------------------------------------------------------------------------------------------
# machine
# ----------------------------------------------------------------------------------------------
def test_machine_defaults_and_derived_limits():
    m = Machine()
    assert m.velocity == (V, V, V) and m.acceleration == (A, A, A) and m.jerk == (J, J, J)
    assert m.period == 0.001 and m.chord_error == 0.001
    m2 = Machine(acceleration=(800, 1200, 500), jerk=(9000, 8000, 20000))
    assert m2.a_tangential == m2.a_normal == 500  # minimum over the axes
    assert m2.j_tangential == m2.j_normal == 8000
    m3 = Machine(acceleration=(800, 1200, 500), normal_acceleration=700)
    assert m3.a_normal == 700 and m3.a_tangential == 500
    assert np.allclose(m2.A, [800, 1200, 500])


def test_machine_validation_names_value():
    with pytest.raises(MachineError, match=r"velocity\[Y\].*-5"):
        Machine(velocity=(100, -5, 100))
    with pytest.raises(MachineError, match=r"period.*0"):
        Machine(period=0)
    with pytest.raises(MachineError, match="one value per axis"):
        Machine(jerk=(1, 2))
    with pytest.raises(MachineError, match="velocity"):
        Machine(velocity=math.inf)


def test_load_machine_toml(tmp_path):
    f = tmp_path / "mill.toml"
    f.write_text(
        'period = 0.002\nchord_error = 0.005\n'
        '[axes]\nacceleration = 2000.0\n'
        '[axes.X]\nvelocity = 250\n'
        '[axes.Z]\njerk = 5000.0\nacceleration = 800\n'
        '[path]\nnormal_acceleration = 1500\n')
    m = load_machine(f)
    assert m.name == "mill"
    assert m.period == 0.002 and m.chord_error == 0.005
    assert m.velocity == (250, V, V)
    assert m.acceleration == (2000, 2000, 800)
    assert m.jerk == (J, J, 5000)
    assert m.a_tangential == 800 and m.a_normal == 1500 and m.j_normal == 5000
    assert machine_from_dict(m.to_dict()) == m


@pytest.mark.parametrize("text, match", [
    ("[axes.X]\nvelocty = 3\n", r"unknown key 'velocty' in \[axes.X\]"),
    ("[axes.Y]\nacceleration = -3\n", r"acceleration\[Y\].*-3"),
    ("period = true\n", "period must be a number"),
    ("[axes.W]\nvelocity = 3\n", r"unknown key 'W' in \[axes\]"),
    ("period = = 1\n", "invalid TOML"),
])
def test_load_machine_errors(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(MachineError, match=match) as e:
        load_machine(f)
    assert str(f) in str(e.value)


def test_load_machine_without_toml_reader(tmp_path, monkeypatch):
    monkeypatch.setattr(machine_mod, "_toml", None)  # what Python 3.10 without tomli sees
    with pytest.raises(MachineError, match="tomli"):
        load_machine(tmp_path / "x.toml")


# ----------------------------------------------------------------------------------------------
# straight lines: trapezoid and S-curve closed forms
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("L", [100.0, 10.0, 2.0, 0.3])
def test_line_trapezoid_time(L):
    m = Machine()
    p = polyline_profile([[0, 0, 0], [L, 0, 0]], 6000, m, jerk="none")
    assert p.cycle_time == pytest.approx(trapezoid_time(L, V, A), rel=1e-6)
    assert p.v.max() <= V * (1 + 1e-12)
    assert p.v[0] == 0 and p.v[-1] == 0
    # the same on a plain uniform grid through schedule_feed, and a diagonal (axis limit)
    s = np.linspace(0, L, 2001)
    q = schedule_feed(s, np.zeros_like(s), np.tile([1.0, 0, 0], (s.size, 1)), 6000, m, jerk="none")
    assert q.cycle_time == pytest.approx(trapezoid_time(L, V, A), rel=1e-5)


def test_line_feed_below_axis_limit_and_diagonal_axis_limit():
    m = Machine()
    p = polyline_profile([[0, 0], [50, 0]], 3000, m, jerk="none")  # F = 50 mm/s
    assert p.cycle_time == pytest.approx(trapezoid_time(50, 50, A), rel=1e-6)
    # along the diagonal each axis allows 100 mm/s, so the path may go 100*sqrt(2)
    d = 100 / math.sqrt(2)
    p = polyline_profile([[0, 0], [d, d]], 60000, m, jerk="none")
    assert p.v.max() == pytest.approx(100 * math.sqrt(2), rel=1e-9)
    assert p.cycle_time == pytest.approx(trapezoid_time(100, 100 * math.sqrt(2), A), rel=1e-6)
    mid = p.s.size // 2
    assert p.binding[mid] == Limit.AXIS


def test_line_binding_codes():
    p = polyline_profile([[0, 0], [20, 0]], 6000, Machine(), jerk="none")
    assert p.binding[0] == p.binding[-1] == Limit.ENDPOINT
    assert p.binding[p.s.size // 2] == Limit.FEED
    assert p.binding[np.searchsorted(p.s, 2.0)] == Limit.ACCEL_RAMP  # ramp is 5 mm long


@pytest.mark.parametrize("mode, extra", [("fir", A / J), ("fir-strict", 2 * A / J)])
def test_line_scurve_time_and_jerk(mode, extra):
    m = Machine()
    L = 100.0
    p = polyline_profile([[0, 0], [L, 0]], 6000, m, jerk=mode)
    expect = trapezoid_time(L, V, A) + extra
    if mode == "fir":
        assert expect == pytest.approx(scurve_time(L, V, A, J))  # the 7-phase optimum
    assert p.cycle_time == pytest.approx(expect, abs=1e-9)
    assert p.jerk_time == pytest.approx(extra)
    T = m.period
    acc = np.diff(p.v_time) / T
    jerk = np.diff(p.v_time, 2) / T ** 2
    assert np.max(np.abs(acc)) <= A * (1 + 1e-9)
    assert np.max(np.abs(jerk)) <= J * (1 + 1e-6)
    assert p.v.max() == pytest.approx(V)


def test_short_move_fir_is_trapezoid_plus_filter():
    # dv = 30 < A^2/J = 100: no constant-acceleration phase; the FIR adds Tj to the trapezoid
    m = Machine()
    p = polyline_profile([[0, 0], [40, 0]], 1800, m, jerk="fir")
    assert p.cycle_time == pytest.approx(trapezoid_time(40, 30, A) + A / J, abs=1e-9)
    jerk = np.diff(p.v_time, 2) / m.period ** 2
    assert np.max(np.abs(jerk)) <= J * (1 + 1e-6)


# ----------------------------------------------------------------------------------------------
# circles: constant speed at the binding limit
# ----------------------------------------------------------------------------------------------
def _cruise(p):
    on = np.flatnonzero(~np.isin(p.binding, [Limit.ACCEL_RAMP, Limit.JERK_FILTER, Limit.ENDPOINT]))
    return slice(on[0], on[-1] + 1)


@pytest.mark.parametrize("kw, feed, expect, kind", [
    ({}, 60000, math.sqrt(A * 20), Limit.CURVATURE_ACCEL),
    ({}, 3000, 50.0, Limit.FEED),
    ({"period": 0.004}, 60000, (2 / 0.004) * math.sqrt(2 * 20 * 0.001 - 0.001 ** 2), Limit.CHORD),
    ({"jerk": 2000.0}, 60000, (2000 * 20 ** 2) ** (1 / 3), Limit.CURVATURE_JERK),
])
@pytest.mark.parametrize("element", ["arc", "nurbs"])
@pytest.mark.parametrize("mode", ["none", "fir"])
def test_circle_constant_feed(kw, feed, expect, kind, element, mode):
    R = 20.0
    m = Machine(velocity=1000.0, **kw)
    e = Arc([R, 0, 0], [R, 0, 0], [0, 0, 0]) if element == "arc" else rational_circle(R)
    p = curve_profile([e], feed, m, jerk=mode)
    assert p.length == pytest.approx(2 * math.pi * R, rel=1e-9)
    assert np.allclose(p.kappa, 1 / R, rtol=1e-9)
    c = _cruise(p)
    assert np.all(p.binding[c] == kind)
    assert np.allclose(p.v[c], expect, rtol=1e-3)  # "on a limit" means within 0.1 %
    assert p.s[c.stop - 1] - p.s[c.start] > 0.5 * p.length
    mid = (p.s > 0.3 * p.length) & (p.s < 0.7 * p.length)
    assert np.allclose(p.v[mid], expect, rtol=1e-9)


def test_table2_curvature_feed_ratio():
    """Paper, Table 2: radius 53.984 -> 121.025 mm raises the curvature-limited feed 1.50x."""
    m = Machine(velocity=1000.0)
    v = {}
    for R in (53.984, 121.025):
        s = np.linspace(0, 400, 40001)
        tg = np.tile([1.0, 0, 0], (s.size, 1))
        p = schedule_feed(s, np.full(s.size, 1 / R), tg, 60000, m)
        mid = s.size // 2
        assert p.binding[mid] == Limit.CURVATURE_ACCEL
        v[R] = p.v[mid]
        assert v[R] == pytest.approx(math.sqrt(A * R), rel=1e-9)
    assert round(v[121.025] / v[53.984], 2) == 1.50
    assert v[121.025] / v[53.984] == pytest.approx(math.sqrt(121.025 / 53.984), rel=1e-9)


def test_static_limit_formulas():
    m = Machine(velocity=(100, 50, 100))
    k = np.array([0.0, 0.1, 2000.0])
    tg = np.array([[1.0, 0, 0], [0, 1.0, 0], [0.6, 0.8, 0]])
    vlim, kind, tab = static_limits(k, tg, 6000, m)
    assert np.all(tab[0] == 100)
    assert tab[1][0] == np.inf and tab[1][1] == pytest.approx(math.sqrt(1000 / 0.1))
    assert tab[2][1] == pytest.approx((1e4 / 0.01) ** (1 / 3))
    rho, d = 10.0, 0.001
    assert tab[3][1] == pytest.approx(2000 * math.sqrt(2 * rho * d - d * d))
    assert tab[3][2] == pytest.approx(2 * (1 / 2000.0) / 0.001)  # rho < delta: chord = diameter
    assert tab[4][0] == 100 and tab[4][1] == 50 and tab[4][2] == pytest.approx(min(100 / .6, 50 / .8))
    assert kind[0] == Limit.FEED and kind[1] == Limit.AXIS


# ----------------------------------------------------------------------------------------------
# corners: exact stop and junction deviation
# ----------------------------------------------------------------------------------------------
def test_right_angle_exact_stop():
    m = Machine()
    L = 20.0
    pts = [[0, 0], [L, 0], [L, L]]
    p = polyline_profile(pts, 6000, m, 0.01, model="exact-stop", jerk="none")
    corner = np.flatnonzero(p.s == L)
    assert corner.size == 2 and np.all(p.v[corner] == 0)
    assert np.all(p.binding[corner] == Limit.JUNCTION)
    assert p.cycle_time == pytest.approx(2 * trapezoid_time(L, V, A), rel=1e-6)
    # with the jerk filter each leg is an S-curve; the stop dwells one filter length + 1 period
    q = polyline_profile(pts, 6000, m, 0.01, model="exact-stop", jerk="fir")
    assert np.all(q.v[np.flatnonzero(q.s == L)] == 0)
    assert q.cycle_time == pytest.approx(2 * scurve_time(L, V, A, J) + m.period, abs=1e-9)
    # the filtered motion is at rest at the corner: no axis moves while passing it
    k = np.argmin(np.abs(q.s_time - L) + (q.v_time > 1e-9))
    assert q.v_time[k] == pytest.approx(0, abs=1e-9) and q.s_time[k] == pytest.approx(L, abs=1e-9)


@pytest.mark.parametrize("deflection_deg", [10.0, 45.0, 90.0, 135.0])
def test_junction_speed_formula(deflection_deg):
    phi = math.radians(deflection_deg)
    d_in = np.array([1.0, 0, 0])
    d_out = np.array([math.cos(phi), math.sin(phi), 0])
    dev = 0.01
    theta = math.pi - phi  # grbl's angle between reversed incoming and outgoing directions
    sh = math.sin(theta / 2)
    expect = math.sqrt(A * dev * sh / (1 - sh))
    assert junction_speed(d_in, d_out, dev, A) == pytest.approx(expect, rel=1e-12)
    # grbl's per-axis junction acceleration along the junction vector
    u = (d_out - d_in) / np.linalg.norm(d_out - d_in)
    a_j = min(A / abs(x) for x in u if abs(x) > 0)
    assert junction_speed(d_in, d_out, dev, np.full(3, A)) == pytest.approx(
        math.sqrt(a_j * dev * sh / (1 - sh)), rel=1e-12)
    # the scheduled speed at the vertex of long segments is the junction speed
    L = 30.0
    pts = [[0, 0], [L, 0], [L + L * math.cos(phi), L * math.sin(phi)]]
    for mode in ("none", "fir"):
        p = polyline_profile(pts, 6000, Machine(), dev, jerk=mode)
        vv = p.v[np.flatnonzero(p.s == L)]
        assert np.allclose(vv, min(expect, V), rtol=1e-6)


def test_fir_corner_is_held_at_the_junction_speed():
    # the filter would carry speed into the corner: the accel-limited motion is held at v_j for
    # v_j Tj on both sides of it (2 Tj in time), so the filtered speed is v_j at the corner and
    # the tangential jerk stays within J there
    m = Machine()
    L = 30.0
    p = polyline_profile([[0, 0], [L, 0], [L, L]], 6000, m, 0.01, jerk="fir")
    vj = junction_speed([1, 0, 0], [0, 1, 0], 0.01, m.a_normal)
    Tj = p.jerk_time
    assert Tj == pytest.approx(A / J)
    assert np.allclose(p.v[p.s == L], vj, rtol=1e-9)
    held = p.binding == Limit.JERK_FILTER
    assert p.s[held].min() >= L - vj * Tj - 0.02 and p.s[held].max() <= L + vj * Tj + 0.02
    assert np.any(p.binding == Limit.ACCEL_RAMP) and np.any(p.binding == Limit.FEED)
    jerk = np.diff(p.v_time, 2) / m.period ** 2
    assert np.max(np.abs(jerk)) <= J * (1 + 1e-6)
    # closed form: trapezoid legs 0 -> V -> v_j, the hold, then the filter delay Tj
    leg = (V / A + (V - vj) / A + Tj
           + (L - vj * Tj - V * V / (2 * A) - (V * V - vj * vj) / (2 * A)) / V)
    # the hold is snapped outwards to the grid (ds = 0.01 mm each side, at v_j)
    assert 2 * leg + Tj <= p.cycle_time <= 2 * leg + Tj + 4 * 0.01 / vj


def test_junction_speed_limits():
    assert junction_speed([1, 0, 0], [1, 0, 0], 0.01, A) == np.inf
    assert junction_speed([1, 0, 0], [-1, 0, 0], 0.01, A) == 0.0
    # 90 deg: v^2 = A dev (1 + sqrt 2)
    assert junction_speed([1, 0, 0], [0, 1, 0], 0.01, A) == pytest.approx(math.sqrt(A * 0.01 * (1 + math.sqrt(2))))
    # vectorised
    v = junction_speed(np.tile([1.0, 0, 0], (3, 1)), np.array([[1.0, 0, 0], [0, 1, 0], [-1, 0, 0]]), 0.01, A)
    assert v.shape == (3,) and v[0] == np.inf and v[2] == 0


def test_reversal_stops_and_segment_time_cap():
    m = Machine()
    p = polyline_profile([[0, 0], [10, 0], [0, 0]], 6000, m, 0.01, jerk="fir")
    assert np.all(p.v[np.flatnonzero(p.s == 10)] == 0)
    # 0.05 mm segments: v <= 0.05 / (1.02 T) = 49 mm/s on the straight run
    x = np.arange(0, 20.0001, 0.05)
    p = polyline_profile(np.c_[x, np.zeros_like(x)], 6000, m, jerk="none")
    assert p.v.max() == pytest.approx(0.05 / (1.02 * m.period), rel=1e-6)
    assert p.binding[p.s.size // 2] == Limit.SEGMENT_TIME


def test_filtered_profile_stays_under_caps():
    rng = np.random.default_rng(3)
    n = 400
    L = rng.uniform(0.2, 3.0, n)
    ang = np.cumsum(rng.normal(0, 0.6, n))
    pts = np.vstack([[0, 0], np.cumsum(np.c_[L * np.cos(ang), L * np.sin(ang)], axis=0)])
    m = Machine()
    for mode in ("none", "fir", "fir-strict"):
        p = polyline_profile(pts, 6000, m, 0.01, jerk=mode)
        assert p.info["max_v_over_cap"] <= 1 + 1e-6
        assert np.all(p.v <= p.vcap * (1 + 1e-6) + 1e-9)
        assert np.all(np.diff(p.t) >= -1e-12)
        acc = np.diff(p.v_time) / m.period
        assert np.max(np.abs(acc)) <= A * (1 + 1e-6)
        if mode == "fir-strict":
            jerk = np.diff(p.v_time, 2) / m.period ** 2
            assert np.max(np.abs(jerk)) <= J * (1 + 1e-6)
        elif mode == "fir":
            jerk = np.diff(p.v_time, 2) / m.period ** 2
            assert np.max(np.abs(jerk)) <= 2 * J * (1 + 1e-6)


def test_smooth_curve_filtered_under_caps():
    rng = np.random.default_rng(1)
    n = 40
    cp = np.c_[np.arange(n) * 3.0, rng.normal(0, 2, n)]
    kn = np.r_[[0] * 3, np.linspace(0, 1, n - 2), [1] * 3]
    c = NurbsCurve(3, kn, cp)
    m = Machine()
    t = {}
    for mode in ("none", "fir", "fir-strict"):
        p = curve_profile([c], 12000, m, jerk=mode)
        assert p.length == pytest.approx(c.length(64), rel=1e-12)
        assert np.all(p.v <= p.vcap * (1 + 1e-6) + 1e-9)
        t[mode] = p.cycle_time
    assert t["none"] < t["fir"] < t["fir-strict"]


def test_per_segment_feed_and_tiny_paths():
    m = Machine()
    # 2 legs of 20 mm at F 3000 and 6000 mm/min, exact stop between
    p = polyline_profile([[0, 0], [20, 0], [40, 0]], [3000, 6000], m, model="exact-stop", jerk="none")
    assert p.cycle_time == pytest.approx(trapezoid_time(20, 50, A) + trapezoid_time(20, 100, A), rel=1e-6)
    assert p.feed == 100 and p.programmed[0] == 50 and p.programmed[-1] == 100
    met = profile_metrics(p, m)
    assert met["mean_feed_ratio"] == pytest.approx((20 / 50 + 20 / 100) / p.cycle_time)
    with pytest.raises(ValueError, match="one value per segment"):
        polyline_profile([[0, 0], [20, 0], [40, 0]], [3000], m)
    with pytest.raises(ValueError, match="positive"):
        polyline_profile([[0, 0], [20, 0]], 0, m)
    # paths shorter than the grid step still move (triangle profile, capped by the block time)
    for mode in ("none", "fir"):
        p = polyline_profile([[0, 0], [0.004, 0]], 6000, m, jerk=mode)
        assert np.isfinite(p.cycle_time) and p.cycle_time > 0
        p = curve_profile([Line([0, 0, 0], [0.004, 0, 0])], 6000, m, jerk=mode)
        assert np.isfinite(p.cycle_time)
    p = polyline_profile([[0, 0], [0.004, 0], [0.004, 0.004]], 6000, m, model="exact-stop", jerk="none")
    assert p.cycle_time == pytest.approx(2 * trapezoid_time(0.004, 0.004 / (1.02 * m.period), A), rel=1e-6)


def test_curvature_rate_lowers_the_jerk_limit():
    # a cubic with varying curvature: the dkappa/ds term can only lower the limit
    c = NurbsCurve(3, [0, 0, 0, 0, 1, 1, 1, 1], [[0, 0], [10, 0], [20, 10], [30, 30]])
    m = Machine(velocity=1000)
    a = curve_profile([c], 60000, m, jerk="none")
    b = curve_profile([c], 60000, m, jerk="none", curvature_rate=True)
    assert np.all(b.vlim <= a.vlim * (1 + 1e-12))
    assert np.any(b.vlim < a.vlim * 0.999)
    assert b.cycle_time >= a.cycle_time


# ----------------------------------------------------------------------------------------------
# element paths
# ----------------------------------------------------------------------------------------------
def test_curve_profile_corner_matches_polyline():
    m = Machine()
    els = [Line([0, 0, 0], [20, 0, 0]), Line([20, 0, 0], [20, 20, 0])]
    for model in ("junction", "exact-stop"):
        a = curve_profile(els, 6000, m, junction_deviation=0.01, model=model)
        b = polyline_profile([[0, 0, 0], [20, 0, 0], [20, 20, 0]], 6000, m, 0.01, model=model)
        assert a.cycle_time == pytest.approx(b.cycle_time, rel=1e-9)
        assert a.info["corners"] == 1


def test_curve_profile_tangent_join_has_no_cap():
    R = 10.0
    els = [Line([-30, -R, 0], [0, -R, 0]), Arc([0, -R, 0], [0, R, 0], [0, 0, 0]),
           Line([0, R, 0], [-30, R, 0])]
    m = Machine(velocity=1000)
    p = curve_profile(els, 60000, m, jerk="none")
    assert p.info["corners"] == 0
    assert not np.any(p.cap_kind == Limit.JUNCTION)
    assert p.length == pytest.approx(60 + math.pi * R)
    on_arc = (p.s > 30 + 3) & (p.s < 30 + math.pi * R - 3)
    assert np.allclose(p.v[on_arc], math.sqrt(A * R), rtol=1e-9)


def test_curve_profile_gap_raises():
    with pytest.raises(ValueError, match="gap"):
        curve_profile([Line([0, 0, 0], [1, 0, 0]), Line([1.5, 0, 0], [2, 0, 0])], 1000, Machine())


def test_helix_curvature():
    # one turn of radius 5 rising 10 mm: kappa = r / (r^2 + h^2), h = 10 / (2 pi)
    e = Arc([5, 0, 0], [5, 0, 10], [0, 0, 0])
    p = curve_profile([e], 1000, Machine())
    h = 10 / (2 * math.pi)
    assert np.allclose(p.kappa, 5 / (25 + h * h))
    assert p.length == pytest.approx(math.hypot(2 * math.pi * 5, 10))


# ----------------------------------------------------------------------------------------------
# metrics
# ----------------------------------------------------------------------------------------------
def test_metrics_constant_speed_circle():
    R = 20.0
    m = Machine(velocity=1000.0)
    for e in (Arc([R, 0, 0], [R, 0, 0], [0, 0, 0]), rational_circle(R)):
        p = curve_profile([e], 6000, m)  # F = 100 mm/s < sqrt(A R) = 141
        met = profile_metrics(p, m, span="cruise")
        v = 100.0
        assert met["feed_cv"] < 1e-6
        assert met["feed_dips"] == 0
        for ax in ("X", "Y"):
            assert met["peak_accel"][ax] == pytest.approx(v * v / R, rel=1e-3)
            assert met["peak_jerk"][ax] == pytest.approx(v ** 3 / R ** 2, rel=1e-3)
        assert met["peak_accel"]["Z"] == 0
        # a_x^2 + a_y^2 = (v^2/R)^2 at every sample, so the rms values add up the same way
        assert math.hypot(met["rms_accel"]["X"], met["rms_accel"]["Y"]) == pytest.approx(v * v / R, rel=1e-3)
        assert met["min_radius_mm"] == pytest.approx(R)
        assert met["curvature_limited_share"] == 0
        assert met["binding_share"]["FEED"] == pytest.approx(1.0)
        whole = profile_metrics(p, m)
        assert whole["cycle_time_s"] == p.cycle_time
        assert whole["mean_feed_ratio"] == pytest.approx(2 * math.pi * R / p.cycle_time / v)
        assert 0 < whole["feed_cv"] < 0.5
    # at the curvature limit the share is the cruise
    p = curve_profile([Arc([R, 0, 0], [R, 0, 0], [0, 0, 0])], 60000, m)
    met = profile_metrics(p, m, span="cruise")
    assert met["curvature_limited_share"] == pytest.approx(1.0)
    assert met["peak_accel"]["X"] == pytest.approx(A, rel=1e-3)


def test_metrics_dips_count_corners():
    # a zig-zag with 6 sharp corners and long legs: one dip per corner, none elsewhere
    pts = [[10 * i, 10 * (i % 2)] for i in range(8)]
    m = Machine()
    for mode in ("none", "fir"):
        p = polyline_profile(pts, 6000, m, 0.01, jerk=mode)
        met = profile_metrics(p, m)
        assert met["feed_dips"] == 6
        assert met["min_radius_mm"] == math.inf
        assert met["peak_accel"]["Y"] > A  # the corners: the junction model jumps direction
    straight = profile_metrics(polyline_profile([[0, 0], [50, 0]], 6000, m), m)
    assert straight["feed_dips"] == 0


# ----------------------------------------------------------------------------------------------
# a long random polyline (timings: bench/feed_compare.py; here only what can be checked)
# ----------------------------------------------------------------------------------------------
def test_long_random_polyline_keeps_the_limits():
    rng = np.random.default_rng(0)
    n = 20_000
    L = rng.uniform(0.1, 0.5, n)
    ang = np.cumsum(rng.normal(0, 0.05, n))
    pts = np.vstack([[0, 0], np.cumsum(np.c_[L * np.cos(ang), L * np.sin(ang)], axis=0)])
    m = Machine()
    length = float(L.sum())
    for mode in ("none", "fir"):
        p = polyline_profile(pts, 6000, m, 0.01, jerk=mode)
        met = profile_metrics(p, m)
        # independent of the scheduler's own figures: the programmed feed (100 mm/s) is never
        # exceeded, the profile covers the whole path, and no schedule can beat length / F
        assert p.v.max() <= 100.0 * (1 + 1e-9)
        assert p.s[-1] == pytest.approx(length, rel=1e-9)
        assert p.cycle_time >= length / 100.0
        assert 0 < met["mean_feed_ratio"] <= 1.0


def test_axis_jerk_measurement_follows_the_curve_not_the_sampling():
    """The axis jerk of a tight curve of varying curvature (ellipse 1 x 0.2 mm, tip radius
    0.04 mm, sampled every 0.01 mm like ``analyze``'s grid) at constant speed: the tangent of
    the profile's cubic Hermite gives the exact jerk within 10 %; the tangent linear between
    samples jumps its rate of turn at every sample (2.7x the peak)."""
    from types import SimpleNamespace

    from nurbspost.core.feed_metrics import _tangent_at

    a, b, ds, v, T = 1.0, 0.2, 0.01, 3.0, 1e-3
    u = np.linspace(0, np.pi, 200001)
    dense = np.c_[a * np.cos(u), b * np.sin(u)]
    arc = np.r_[0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]

    def on_curve(sq):
        uu = np.interp(sq, arc, u)
        d = np.c_[-a * np.sin(uu), b * np.cos(uu), 0 * uu]
        return np.c_[a * np.cos(uu), b * np.sin(uu), 0 * uu], d / np.linalg.norm(d, axis=1)[:, None]

    def jerk(tangent):
        acc = np.diff(v * tangent, axis=0) / T
        return np.linalg.norm(np.diff(acc, axis=0) / T, axis=1)

    s = np.arange(0, arc[-1], ds)
    pts, tg = on_curve(s)
    sq = np.arange(0.1, s[-1] - 0.1, v * T)
    exact = jerk(on_curve(sq)[1])
    measured = jerk(_tangent_at(SimpleNamespace(s=s, tangents=tg, points=pts), sq))
    assert np.abs(measured - exact).max() < 0.1 * exact.max()
    linear = jerk(_tangent_at(SimpleNamespace(s=s, tangents=tg, points=None), sq))
    assert linear.max() > 2 * exact.max()
