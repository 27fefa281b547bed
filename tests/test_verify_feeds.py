"""verify compares feeds and motion kinds (core/sweep_feeds.py), and coordinates far beyond any
machine's range are checked or refused with their line, never cast into garbage."""

import json
import math
import re
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli as main
from nurbspost.core.distance import PIECES_BUDGET, Segments
from nurbspost.core.errors import FitCheckError, InputError
from nurbspost.core.sweep_anchors import _keys
from nurbspost.gcode.verify import COORDINATE_LIMIT_MM
from nurbspost.pipeline.verify import verify_texts
from nurbspost.pipeline.window_check import check_feeds, read_window_items


def _arc(cx=0.0, n=120, sgn=1, r=10.0):
    return [f"X{cx + r * math.cos(i / n * math.pi):.3f} Y{sgn * r * math.sin(i / n * math.pi):.3f}"
            for i in range(n)]


def _program(excursion=None, feed=500):
    lines = ["G21 G90 G17", "G0 X10 Y0 Z5", f"G1 Z-1 F{feed}"] + _arc()
    if excursion is not None:
        lines += [f"X{excursion} Y5", f"X{excursion} Y6", "X0 Y7"]
    lines += _arc(sgn=-1) + ["G0 Z5", "M30"]
    return "\n".join(lines) + "\n"


def _fit(tmp_path, text, name="p.nc"):
    src = tmp_path / name
    src.write_text(text)
    out = tmp_path / (name + ".out")
    r = CliRunner().invoke(main, ["fit", str(src), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    return src, out


def _verify(orig, fitted, *extra):
    return CliRunner().invoke(main, ["verify", str(orig), str(fitted), *extra])


# --- coordinates of 20+ digits -------------------------------------------------------------

def test_keys_of_huge_and_tiny_coordinates_are_exact_and_silent():
    v = np.array([[1234567890123456789012.5, 0.0, -0.0], [1e300, -1e300, 5e-324],
                  [1234567890123456789012.5, 0.0, 0.0], [np.inf, np.nan, 1.0], [1e-7, 0, 0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        k = _keys(v)
    assert k[0] == k[2]                      # equal points (and -0.0 == 0.0): equal keys
    assert len({k[0], k[1], k[4]}) == 3
    small = np.array([[1.0, 2.0, 3.0]])
    assert _keys(small)[0] == (1000000 * 1000003) ^ (2000000 * 998244353) ^ 3000000


def test_segments_of_huge_length_are_cut_within_the_budget_and_exact():
    a = np.array([[0.0, 0.0, 0.0], [1e14, 0.0, 0.0], [1e14, 1.0, 0.0]])
    s = Segments([a])
    assert len(s) <= 2 + PIECES_BUDGET
    d, j = s.nearest(np.array([[5e13, 3.0, 0.0], [1e14, 0.5, 2.0]]))
    assert d[0] == pytest.approx(3.0) and j[0] == 0
    assert d[1] == pytest.approx(2.0) and j[1] == 1


@pytest.mark.parametrize("far", ["1234567890123456789012.5", "1000000000000000.0"])
def test_verify_refuses_coordinates_beyond_the_limit_with_their_line(tmp_path, far):
    text = _program(excursion=far)
    line = text.splitlines().index(f"X{far} Y5") + 1
    src, out = _fit(tmp_path, text)              # fit passes the lines through
    for fitted in (src, out):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            r = _verify(src, fitted)
        assert r.exit_code == 1
        msg = r.output.strip().splitlines()[-1]
        assert msg.startswith(f"Error: {src}:{line}: coordinate X")
        assert "beyond what verify can check" in msg


def test_verify_checks_large_coordinates_below_the_limit(tmp_path):
    far = f"{0.9 * COORDINATE_LIMIT_MM:.3f}"
    src, out = _fit(tmp_path, _program(excursion=far))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for fitted in (src, out):
            v = verify_texts(src.read_text(), fitted.read_text(), 0.005, jobs=1)
            assert v.ok, v
            assert v.points_global == 0      # the anchors held: no global fallback
    assert "G06.2" in out.read_text()


# --- feeds and motion kinds ----------------------------------------------------------------

def test_fit_output_passes_the_feed_check(tmp_path):
    src, out = _fit(tmp_path, _program())
    r = _verify(src, out, "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["schema"] == "1.1.0"
    assert d["feeds"]["mismatches"] == 0 and d["feeds"]["checked"] == d["points_checked"]


def test_a_curve_at_another_feed_fails_with_both_lines(tmp_path):
    src, out = _fit(tmp_path, _program())
    text = out.read_text()
    opening = next(i for i, t in enumerate(text.splitlines()) if t.startswith("G06.2"))
    bad = tmp_path / "bad.nc"
    bad.write_text(re.sub(r"(G06\.2[^\n]*)F500\.?", r"\1F5000.", text, count=1))
    r = _verify(src, bad, "--json")
    assert r.exit_code == 1
    d = json.loads(r.output[:r.output.rindex("}") + 1])
    assert d["ok"] is False and d["feeds"]["mismatches"] > 0
    m = d["feeds"]["first"][0]
    assert m["kind"] == "feed" and m["fitted_line"] == opening + 1
    assert m["fitted_feed"] == 5000.0 and m["original_feed"] == 500.0
    assert 4 <= m["original_line"] <= 3 + 120
    r = _verify(src, bad)
    assert f"fitted line {opening + 1}: feed F5000 mm/min" in r.output
    assert f"{bad}:{opening + 1}: feed 5000 mm/min" in r.output.splitlines()[-1]


def test_restated_feed_in_another_spelling_is_legitimate(tmp_path):
    src, out = _fit(tmp_path, _program())
    text = out.read_text()
    same = tmp_path / "same.nc"
    same.write_text(re.sub(r"(G06\.2[^\n]*)F500\.?", r"\1F500.0004", text))
    assert _verify(src, same).exit_code == 0
    off = tmp_path / "off.nc"
    off.write_text(re.sub(r"(G06\.2[^\n]*)F500\.?", r"\1F500.01", text))
    assert _verify(src, off).exit_code == 1


def test_the_modal_feed_after_a_curve_is_checked(tmp_path):
    # a kept line after a curve that states its own feed: without that F it would run at the
    # curve's feed, which the original does not have there
    text = ("G21 G90\nG0 X0 Y0 Z0\nG1 F500 X0.1\n" + "\n".join(_arc(cx=20.0)[::-1][:-1])
            + "\nX40 Y5 F800\nX45 Y5\nG0 Z5\nM30\n")
    src, out = _fit(tmp_path, text)
    fitted = out.read_text().splitlines()
    assert any(t.startswith("G06.2") for t in fitted)
    kept = fitted.index("X40 Y5 F800") + 1
    bad = tmp_path / "bad.nc"
    bad.write_text(out.read_text().replace("X40 Y5 F800", "X40 Y5"))
    r = _verify(src, bad, "--json")
    assert r.exit_code == 1
    d = json.loads(r.output.split("\nError")[0])
    got = {(m["fitted_line"], m["fitted_feed"], m["original_feed"]) for m in d["feeds"]["first"]}
    assert (kept, 500.0, 800.0) in got and (kept + 1, 500.0, 800.0) in got


def test_a_rapid_turned_into_a_feed_move_fails():
    # two passes over the same line: the rapid back lies on the cut path, so the geometry
    # of a program that cuts it passes; the feed check does not
    orig = "G21 G90\nG0 X0 Y0 Z0\nG1 F500 X1\nX2\nX3\nG0 X0\nG1 X1 F700\nX2\nX3\nG0 Z5\nM30\n"
    cut = orig.replace("G0 X0\n", "G1 X0\n")
    assert verify_texts(orig, orig, 0.005, jobs=1).ok
    v = verify_texts(orig, cut, 0.005, jobs=1)
    assert v.point_ok and v.path_ok
    assert not v.ok
    kinds = {(m["kind"], m["fitted_line"]) for m in v.feeds["first"]}
    assert ("rapid", 6) in kinds


def test_feed_check_is_the_same_on_two_cores():
    orig = _program()
    cut = orig.replace("G1 Z-1 F500", "G1 Z-1 F501")
    a = verify_texts(orig, cut, 0.005, jobs=1)
    b = verify_texts(orig, cut, 0.005, jobs=2)
    assert a.feeds == b.feeds and a.feeds["mismatches"] > 0


def test_inch_and_g95_feeds_are_compared_as_values():
    inch = "G20 G90\nG0 X0 Y0\nG1 F10 X1\nX2\nG95 G1 X3 F0.01\nM30\n"
    assert verify_texts(inch, inch.replace("F10 ", "F10.0000 "), 0.005, jobs=1).ok
    assert not verify_texts(inch, inch.replace("F0.01", "F0.02"), 0.005, jobs=1).ok
    mm = "G21 G90\nG0 X0 Y0\nG1 F254 X25.4\nX50.8\nG95 G1 X76.2 F0.254\nM30\n"
    v = verify_texts(inch, mm, 0.005, jobs=1)     # the same feeds in mm (other G20/G21 line)
    assert v.point_ok and v.path_ok and v.feeds["mismatches"] == 0 and v.feeds["checked"] == 4


def test_self_check_refuses_a_move_at_another_feed():
    lines = ["G06.2 P4 K0. X0. Y0. F900.\n", "K0. X1. Y1.\n", "K0. X2. Y1.\n", "K0. X3. Y0.\n",
             "K1.\n", "K1.\n", "K1.\n", "K1.\n", "G01 X5 Y0\n"]
    pre = ["G21 G90 G94 G17\n", "G00 X0 Y0 Z0\n", "G01\n"]
    out = read_window_items(pre, lines, "w.nc")
    check_feeds(out, 900.0, "w.nc")                  # the chain's own feed: fine
    with pytest.raises(FitCheckError, match="feed 900 where the lines it replaced have 500"):
        check_feeds(out, 500.0, "w.nc")


_CURVE = ("G06.2 P4 K0. X1. Y0. F500.\nK0. X2. Y0.\nK0. X3. Y0.\nK0. X4. Y0.\nK1.\nK1.\nK1.\n"
          "K1.\nG01\n")


@pytest.mark.parametrize("opener", ["#1=0\nG0 X0 Y0 Z0\nG1 F500 X0.5\nG#1 X1 Y0\n",
                                    "#1=1500\nG0 X0 Y0 Z0\nG1 F500 X0.5\nG1 X1 Y0 F#1\n"])
def test_a_curve_where_the_reader_leaves_the_feed_open_fails(opener):
    # G#1 (#1=0: the lines are rapids) or F#1 (1500, not the 500 read before): the feed of
    # the lines is unknown to the reader, so a curve at a stated feed there cannot be right
    head = "G21 G90 G17 G94\n" + opener
    orig = head + "X2 Y0\nX3 Y0\nX4 Y0\nG0 Z5\nM2\n"
    fitted = head + _CURVE + "G0 Z5\nM2\n"
    assert verify_texts(orig, orig, 0.005, jobs=1).ok
    v = verify_texts(orig, fitted, 0.005, jobs=1)
    assert v.point_ok and v.path_ok and not v.missing_lines
    assert not v.ok
    m = v.feeds["first"][0]
    assert m["fitted_line"] == 6 and m["fitted_feed"] == 500.0 and m["original_feed"] is None
    stated = orig.replace("X2 Y0\n", "G1 X2 Y0 F500\n", 1)   # a numeric F states it again
    assert verify_texts(stated, stated.replace("X3 Y0\nX4 Y0\n", "X4 Y0\n"), 0.005,
                        jobs=1).feeds["mismatches"] == 0


def test_a_cut_move_turned_into_a_rapid_fails():
    # qa s8-11: one cutting move of the original written as a rapid (the modal G01 after a
    # curve written G00): both its ends are cutting points, the geometry passes
    orig = "G21 G90\nG0 X0 Y0 Z0\nG1 F500 X1\nX2\nX3\nX4\nG0 Z5\nM30\n"
    cut = orig.replace("X3\nX4\n", "G0 X3\nG1 X4\n")
    v = verify_texts(orig, cut, 0.005, jobs=1)
    assert v.point_ok and v.path_ok and not v.ok
    m = v.feeds["first"][0]
    assert (m["kind"], m["fitted_line"], m["original_line"]) == ("uncut", 6, 5)
    assert m["fitted_feed"] is None and m["original_feed"] == 500.0
    assert verify_texts(orig, orig.replace("X3\n", "G1 X3\n"), 0.005, jobs=1).ok
