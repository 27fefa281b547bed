"""``nurbspost analyze``: cutting runs, the scheduler's closed forms, fitted vs G01, JSON, errors."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import g01_program
from nurbspost.pipeline import analyze as an
from nurbspost.pipeline.fit import fit_program
from nurbspost.pipeline.options import FitOptions
from nurbspost.cli.main import cli
from nurbspost.core.feed import profile_metrics
from nurbspost.core.machine import Machine
from nurbspost.gcode.reader import read_program

V, A, J = 100.0, 1000.0, 10000.0  # the default machine
TJ = A / J                        # FIR jerk filter length, s


def strict_loads(text):
    def bad(const):
        raise ValueError(f"non-strict JSON constant {const}")
    return json.loads(text, parse_constant=bad)


def circle_points(R, n, decimals):
    s = np.linspace(0, 2 * np.pi, n + 1)
    return np.round(np.c_[R * np.cos(s), R * np.sin(s), np.zeros_like(s)], decimals)


def fitted_pair(tmp_path, points, feed, decimals):
    text = g01_program(points, feed=feed, decimals=decimals)
    run = fit_program(read_program(text, "circle.nc"), FitOptions(tol=0.005))
    a, b = tmp_path / "circle.nc", tmp_path / "circle_fit.nc"
    a.write_text(text)
    b.write_text(run.text)
    return a, b, run


def analyze_json(*args):
    res = CliRunner().invoke(cli, ["analyze", *map(str, args), "--json"])
    assert res.exit_code == 0, res.output
    return strict_loads(res.output)


# ----------------------------------------------------------------------------------------------
# fitted vs G01 on a finely segmented circle
# ----------------------------------------------------------------------------------------------
def test_fitted_circle_is_faster_than_g01(tmp_path):
    """R = 20 mm in 0.05 mm chords at F6000 (100 mm/s): the G01 blocks are capped by the block
    time (L / 1.02 T = 49 mm/s), the fitted curve runs at the feed."""
    a, b, run = fitted_pair(tmp_path, circle_points(20.0, 2513, 4), 6000.0, 4)
    assert run.report["nurbs_curves"] >= 1
    d = analyze_json(a, "--compare", b, "--controller", "junction")
    assert d["controller"] == "junction"
    assert set(d) >= {"original", "fitted", "ratio"}
    for side in ("original", "fitted"):
        m = d[side]
        for k in an.JSON_KEYS:
            assert k in m, k
        for k in ("peak_accel", "peak_jerk", "rms_accel", "rms_jerk"):
            assert set(m[k]) == {"X", "Y", "Z"}
    o, f = d["original"], d["fitted"]
    assert o["min_radius_mm"] is None  # G01 segments have no curvature: inf -> null
    # three-point radius of the G01 vertices: 20 mm, lowered by the 4-decimal rounding noise
    assert 2.0 < o["min_vertex_radius_mm"] < 20.0
    assert 5.0 < f["min_radius_mm"] < 20.5  # the fit follows some of the rounding noise
    assert f["cycle_time_s"] < 0.7 * o["cycle_time_s"]
    assert d["ratio"]["cycle_time_s"] == pytest.approx(f["cycle_time_s"] / o["cycle_time_s"])
    assert o["binding_share"]["SEGMENT_TIME"] + o["binding_share"]["JERK_FILTER"] > 0.5
    assert f["mean_feed_ratio"] > o["mean_feed_ratio"]
    assert f["cycle_time_exact_stop_s"] >= f["cycle_time_s"] * 0.9
    assert o["cycle_time_exact_stop_s"] > 10 * o["cycle_time_s"]
    assert o["length_mm"] == pytest.approx(f["length_mm"], rel=1e-4)


def test_fitted_circle_is_faster_than_g01_three_decimals(tmp_path):
    a, b, _ = fitted_pair(tmp_path, circle_points(20.0, 2513, 3), 6000.0, 3)
    d = analyze_json(a, "--compare", b, "--no-exact-stop")
    assert d["fitted"]["cycle_time_s"] < d["original"]["cycle_time_s"]


# ----------------------------------------------------------------------------------------------
# closed forms of the scheduler
# ----------------------------------------------------------------------------------------------
def trapezoid_time(L, v, a):
    if L >= v * v / a:
        return L / v + v / a
    return 2.0 * math.sqrt(L / a)


LINE_PROGRAM = """G21 G90 G94
G0 X0 Y0 Z0
G1 X60 F3000
X100 (collinear: no junction cap)
M30
"""


@pytest.mark.parametrize("jerk, extra", [("fir", TJ), ("none", 0.0)])
def test_straight_line_matches_closed_form(tmp_path, jerk, extra):
    """A straight G01 run at 50 mm/s is a trapezoid (the FIR filter adds its length Tj)."""
    p = tmp_path / "line.nc"
    p.write_text(LINE_PROGRAM)
    d = analyze_json(p, "--jerk", jerk)
    expect = trapezoid_time(100.0, 50.0, A) + extra
    assert d["cycle_time_s"] == pytest.approx(expect, rel=1e-6)
    assert d["cycle_time_exact_stop_s"] == pytest.approx(
        trapezoid_time(60.0, 50.0, A) + trapezoid_time(40.0, 50.0, A)
        + (2 * TJ + 1e-3 if jerk == "fir" else 0.0), rel=1e-6)
    assert d["cutting_runs"] == 1 and d["rapid_moves"] == 1
    assert d["mean_feed_ratio"] == pytest.approx((100.0 / 50.0) / expect, rel=1e-6)
    assert d["feed_dips"] == 0
    assert d["min_radius_mm"] is None and d["min_vertex_radius_mm"] is None
    # the FIR filter spreads the 0.05 s ramp over Tj = 0.1 s: peak acceleration v / Tj
    peak_a = min(A, 50.0 / TJ) if jerk == "fir" else A
    assert d["peak_accel"]["Y"] == 0.0 and d["peak_accel"]["X"] == pytest.approx(peak_a, rel=1e-3)
    if jerk == "fir":
        assert d["peak_jerk"]["X"] == pytest.approx(J, rel=1e-3)


def test_rapids_and_stops_split_runs_and_are_not_timed(tmp_path):
    text = """G21 G90 G94
G0 X0 Y0
G1 X40 F3000
(comment: no stop)
S1000
X80
G0 X100 Y50
G1 Y90
M8
G1 Y130
G4 P0.5
G1 X140
"""
    prog = read_program(text, "runs.nc")
    path = an.cutting_path(prog)
    assert [len(r.elements) for r in path.runs] == [2, 1, 1, 1]
    assert path.rapid_moves == 2
    a = an.analyze_program(prog, Machine(), an.Settings())
    m = a.metrics
    expect = trapezoid_time(80, 50, A) + 3 * trapezoid_time(40, 50, A) + 4 * TJ
    assert m["cycle_time_s"] == pytest.approx(expect, rel=1e-6)
    assert m["rapid_length_mm"] == pytest.approx(math.hypot(20, 50))  # G0 X0 Y0 does not move
    assert m["length_mm"] == pytest.approx(200.0)


def test_g06_2_curve_is_one_element_and_arcs_are_scheduled(tmp_path):
    text = """G21 G90 G94
G0 X0 Y0
G1 X10 F1200
G06.2 P4 K0 X10 Y0 Z0
K0 X20 Y0 Z0
K0 X30 Y10 Z0
K0 X30 Y20 Z0
K1
K1
K1
K1
G3 X10 Y20 I-10 J0
G1 X0 Y20
"""
    prog = read_program(text, "mixed.nc")
    path = an.cutting_path(prog)
    assert len(path.runs) == 1
    assert path.counts == {"lines": 2, "arcs": 1, "nurbs": 1}
    m = an.analyze_program(prog, Machine(), an.Settings()).metrics
    assert m["min_radius_mm"] <= 10.0 + 1e-9
    # the jerk controller takes the isolated sharp corner (G1 -> G3) as an exact stop
    assert m["cycle_time_s"] > 0 and m["cycle_time_exact_stop_s"] >= m["cycle_time_s"]


@pytest.mark.parametrize("fmt", ["g5.2", "bspline", "g5", "g06.2"])
def test_multi_block_curves_do_not_split_the_run(tmp_path, fmt):
    """qa s8-7: every G5.2 curve began a new cutting run (an exact stop the control never
    makes): its control-point blocks carry no element, which ended the run for every curve
    kind but G06.2. A fitted profile is one run in every dialect, as its G01 original is."""
    t = np.linspace(0, 1.5 * np.pi, 301)
    pts = np.c_[30 * np.cos(t), 20 * np.sin(t), np.zeros_like(t)]
    src = tmp_path / "e.nc"
    src.write_text(g01_program(pts))
    out = tmp_path / f"e.{fmt}"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "--format", fmt, "-q"])
    assert r.exit_code == 0, r.output
    fitted = read_program(out.read_text(), out.name)
    assert sum(b.element is not None and b.motion != "G1" and b.motion != "G0"
               for b in fitted.blocks) >= 1             # curves were written
    assert len(an.cutting_path(read_program(src.read_text(), "e.nc")).runs) == 1
    assert len(an.cutting_path(fitted).runs) == 1


def test_combined_figures_match_profile_metrics_on_one_run():
    pts = circle_points(15.0, 300, 3)
    prog = read_program(g01_program(pts, feed=4000.0), "c.nc")
    m = Machine()
    a = an.analyze_program(prog, m, an.Settings(), keep_profiles=True)
    assert len(a.profiles) == 1
    ref = profile_metrics(a.profiles[0], m)
    for k in ("cycle_time_s", "mean_feed_ratio", "feed_dips", "curvature_limited_share"):
        assert a.metrics[k] == pytest.approx(ref[k], rel=1e-9, abs=1e-12), k
    assert a.metrics["feed_cv"] == pytest.approx(ref["feed_cv"], rel=1e-6)
    for k in ("peak_accel", "peak_jerk", "rms_accel"):
        for ax in "XYZ":
            assert a.metrics[k][ax] == pytest.approx(ref[k][ax], rel=1e-9, abs=1e-9), (k, ax)


def test_exact_stop_in_pieces_equals_one_schedule(monkeypatch):
    rng = np.random.default_rng(1)
    L = rng.uniform(0.05, 2.0, 120)
    ang = np.cumsum(rng.normal(0, 0.3, 120))
    pts = np.vstack([[0, 0], np.cumsum(np.c_[L * np.cos(ang), L * np.sin(ang)], axis=0)])
    prog = read_program(g01_program(np.c_[pts, np.zeros(len(pts))], feed=3000.0), "r.nc")
    run = an.cutting_path(prog).runs[0]
    m = Machine()
    for jerk in ("fir", "none"):
        s = an.Settings(jerk=jerk)
        whole = an.run_profile(run, m, s, model="exact-stop").cycle_time
        monkeypatch.setattr(an, "EXACT_STOP_CHUNK", 17)
        assert an.exact_stop_time(run, m, s) == pytest.approx(whole, rel=1e-12)
        monkeypatch.undo()


# ----------------------------------------------------------------------------------------------
# CLI behaviour
# ----------------------------------------------------------------------------------------------
def test_malformed_program_exit_1_with_file_and_line(tmp_path):
    p = tmp_path / "bad.nc"
    p.write_text("G21 G90\nG1 X1 F100\nG1 X1.2.3\n")
    res = CliRunner().invoke(cli, ["analyze", str(p)])
    assert res.exit_code == 1
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and f"{p}:3:" in lines[0]
    # also when it is the fitted program of a comparison
    q = tmp_path / "ok.nc"
    q.write_text(LINE_PROGRAM)
    res = CliRunner().invoke(cli, ["analyze", str(q), "--compare", str(p)])
    assert res.exit_code == 1 and f"{p}:3:" in res.output


def test_feed_move_without_feed_is_an_error(tmp_path):
    p = tmp_path / "nof.nc"
    p.write_text("G21 G90 G94\nG0 X0\nG1 X10\n")
    res = CliRunner().invoke(cli, ["analyze", str(p)])
    assert res.exit_code == 1 and f"{p}:3:" in res.output and "feed" in res.output


def test_bad_machine_file_is_one_line_error(tmp_path):
    p = tmp_path / "line.nc"
    p.write_text(LINE_PROGRAM)
    mf = tmp_path / "m.toml"
    mf.write_text("period = -1\n")
    res = CliRunner().invoke(cli, ["analyze", str(p), "--machine", str(mf)])
    assert res.exit_code == 1 and "period" in res.output
    mf.write_text("[axes]\nacceleration = 500.0\n")
    d = analyze_json(p, "--machine", mf, "--jerk", "none")
    assert d["cycle_time_s"] == pytest.approx(trapezoid_time(100.0, 50.0, 500.0), rel=1e-6)
    assert d["machine"] == "m"


def test_human_table_and_compare_table(tmp_path):
    p = tmp_path / "line.nc"
    p.write_text(LINE_PROGRAM)
    res = CliRunner().invoke(cli, ["analyze", str(p)])
    assert res.exit_code == 0
    assert "cycle time" in res.output and "peak jerk X" in res.output
    # compared with the same line at half the feed: the ratio column is fitted / original,
    # each figure as analyze gives it for that program alone (a trapezoid twice as slow)
    slow = tmp_path / "slow.nc"
    slow.write_text(LINE_PROGRAM.replace("F3000", "F1500"))
    res = CliRunner().invoke(cli, ["analyze", str(p), "--compare", str(slow)])
    assert res.exit_code == 0 and "ratio" in res.output
    row = next(line for line in res.output.splitlines() if line.startswith("cycle time  "))
    t_fast, t_slow = analyze_json(p)["cycle_time_s"], analyze_json(slow)["cycle_time_s"]
    assert t_slow > 1.5 * t_fast
    assert row.split()[-1] == f"{t_slow / t_fast:.3f}"


def test_strict_json_helpers():
    out = an.to_json({"a": math.inf, "b": [math.nan, 1.0], "c": {"X": np.float64(2.0)}, "d": np.int64(3)})
    assert strict_loads(out) == {"a": None, "b": [None, 1.0], "c": {"X": 2.0}, "d": 3}
    r = an.ratios({k: 0.0 for k in an.RATIO_KEYS} | {"peak_jerk": {"X": 2.0}, "cycle_time_s": 2.0},
                  {k: 0.0 for k in an.RATIO_KEYS} | {"peak_jerk": {"X": 1.0}, "cycle_time_s": 1.0})
    assert r["cycle_time_s"] == 0.5 and r["peak_jerk"] == {"X": 0.5} and r["feed_cv"] is None


def test_empty_program_has_null_figures(tmp_path):
    p = tmp_path / "empty.nc"
    p.write_text("G21 G90\nG0 X10\nM30\n")
    d = analyze_json(p)
    assert d["cycle_time_s"] == 0.0 and d["cutting_runs"] == 0
    assert d["mean_feed_ratio"] is None and d["peak_jerk"] == {"X": None, "Y": None, "Z": None}


def test_axis_the_fitted_path_never_moves_has_no_motion(tmp_path):
    """A circle in the XZ plane at Y = 0.15: its NURBS evaluates Y within ~1e-16 mm, which the
    period's second differences used to turn into jerks of ~1e-5 mm/s^3; a still axis is 0."""
    xz = circle_points(20.0, 2513, 4)[:, [0, 2, 1]] + [0.0, 0.15, 0.0]
    a, b, run = fitted_pair(tmp_path, xz, 6000.0, 4)
    assert run.report["nurbs_curves"] >= 1
    f = analyze_json(b)
    assert f["peak_accel"]["Y"] == 0 and f["peak_jerk"]["Y"] == 0 and f["rms_jerk"]["Y"] == 0
    assert f["peak_jerk"]["X"] > 0 and f["peak_jerk"]["Z"] > 0
