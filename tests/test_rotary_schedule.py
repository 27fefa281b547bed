"""The feed schedule keeps to the machine's rotary-axis limits ([axes.A] ... in the TOML):
core.controller_rotary.rotary_schedule_limits / rotary_join_speed, pipeline.analyze.run_rotary."""

import sys
from pathlib import Path

import numpy as np
import pytest

from nurbspost.core.controller_rotary import rotary_join_speed
from nurbspost.core.machine import machine_from_dict
from nurbspost.pipeline.analyze import Settings, analyze_text

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from five_axis_synthetic import adaptive_samples, program_text  # noqa: E402


@pytest.fixture(scope="module")
def program():
    return program_text(adaptive_samples(0.05))


@pytest.mark.parametrize("lim", [
    {"velocity": 5.0, "acceleration": 200.0, "jerk": 1e5},     # the velocity binds
    {"velocity": 1000.0, "acceleration": 20.0, "jerk": 1e5},   # the acceleration binds
])
def test_schedule_respects_rotary_limits(program, lim):
    axes = {"A": lim, "C": {"velocity": 1000.0, "acceleration": 1e5, "jerk": 1e7}}
    m = machine_from_dict({"axes": axes})
    free = analyze_text(program, "syn.nc", m, Settings(rotary_limits=False)).metrics
    held = analyze_text(program, "syn.nc", m, Settings()).metrics
    a_free, a = free["rotary"]["axes"]["A"], held["rotary"]["axes"]["A"]
    assert a_free["within_limits"] is False            # the tip schedule alone exceeds them
    assert a["within_limits"] is True
    assert a["peak_velocity_deg_s"] <= lim["velocity"] and a["peak_accel_deg_s2"] <= lim["acceleration"]
    assert held["cycle_time_s"] > free["cycle_time_s"]
    # nothing left to stretch: the reported rotary cycle time is the schedule's
    assert held["rotary"]["cycle_time_rotary_s"] == pytest.approx(held["cycle_time_s"])
    assert held["within_limits"]                        # the tip is still within its own


def test_rotary_join_speed_closed_form_and_superposition():
    A, J, Tj = np.array([100.0, np.inf, np.inf]), np.full(3, np.inf), 0.01
    # an isolated step of 0.5 deg/mm: v 0.5 / Tj <= A -> v <= A Tj / 0.5 = 2 mm/s
    v = rotary_join_speed([10.0], [[0.5, 0, 0]], A, J, Tj, [1e3])
    assert v[0] == pytest.approx(2.0, rel=1e-6)
    # 0.001 deg/mm steps every 0.01 mm (a smooth rotary motion, q'' = 0.1 deg/mm^2): the
    # superposed steps tend to v^2 q'' <= A, v = sqrt(1000) = 31.6, not A Tj / 0.001 = 1000
    s = np.arange(0.0, 50.0, 0.01)
    v = rotary_join_speed(s, np.c_[np.full(s.size, 1e-3), np.zeros((s.size, 2))], A, J, Tj,
                          np.full(s.size, 1e3))
    mid = v[s.size // 2]
    assert mid == pytest.approx(np.sqrt(100.0 / 0.1), rel=0.05)


def test_cli_one_block_turning_a_and_the_tip_only_switch(tmp_path):
    """G1 X10 A30 at F600 with A limited to 5 deg/s: 3 deg/mm, so the tip may move 5/3 mm/s
    and the block takes at least 10 / (5/3) = 6 s; --no-rotary-limits schedules the tip alone
    (10 mm at 10 mm/s: about 1 s) and reports the excess."""
    import json

    from click.testing import CliRunner

    from nurbspost.cli.main import cli

    prog = tmp_path / "a.nc"
    prog.write_text("G21 G90 G94\nG43.4 H1\nG0 X0 Y0 Z0 A0\nG1 X10 A30 F600\nM30\n")
    mf = tmp_path / "m.toml"
    mf.write_text("[axes.A]\nvelocity = 5.0\nacceleration = 200.0\njerk = 1e5\n")
    out = {}
    for flag in ([], ["--no-rotary-limits"]):
        r = CliRunner().invoke(cli, ["analyze", str(prog), "--machine", str(mf), "--json",
                                     "--no-exact-stop"] + flag)
        assert r.exit_code == 0, r.output
        out[bool(flag)] = json.loads(r.output)
    held, free = out[False], out[True]
    assert 6.0 <= held["cycle_time_s"] <= 6.3
    assert held["rotary"]["axes"]["A"]["within_limits"] is True
    assert free["cycle_time_s"] < 1.3 and free["rotary"]["axes"]["A"]["within_limits"] is False


def test_rotary_schedule_limits_closed_form():
    from nurbspost.core.controller_rotary import rotary_schedule_limits

    m = machine_from_dict({"axes": {"A": {"velocity": 10.0, "acceleration": 100.0, "jerk": 500.0}}})
    slope = np.array([[2.0, 0.0, 0.0], [0.5, 0.0, 0.0]])    # deg/mm, two G01 blocks
    feeds, acc, caps = rotary_schedule_limits([5.0, 5.0], (slope, slope, slope), m, 0.1,
                                              [6000.0, 6000.0])
    # feed: 10 / 2 = 5 mm/s, 10 / 0.5 = 20 mm/s
    assert feeds == pytest.approx([300.0, 1200.0], rel=1e-8)
    # speed changes: min(A / 2 / |q'|, J Tj / |q'|) = min(25, 25) and min(100, 100)
    assert acc == pytest.approx([25.0, 100.0])
    # the join: the step 1.5 deg/mm within A / 2 = 50 deg/s^2 and J: v <= min(50 * 0.1,
    # 500 * 0.01) / 1.5 = 3.33 mm/s
    assert caps[0] == pytest.approx([5.0]) and caps[1] == pytest.approx([5.0 / 1.5], rel=1e-6)
