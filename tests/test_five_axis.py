"""Five-axis programs end to end (issue 10): rotary chains, G43.4, G93, verify's rotary check."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from nurbspost.core.errors import FitCheckError  # noqa: F401  (the self-check's error)
from nurbspost.core.rotary import ToolPathCurve
from nurbspost.gcode.reader import read_program
from nurbspost.pipeline.fit import fit_path, fit_program
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.verify import verify_texts

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from five_axis_synthetic import adaptive_samples, program_text  # noqa: E402

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus"
if not CORPUS.is_dir():
    CORPUS = Path("/work/shared/corpus")


@pytest.fixture(scope="module")
def synthetic():
    return program_text(adaptive_samples(0.002))


def _fit(text, **kw):
    return fit_program(read_program(text, "in.nc"), FitOptions(**kw))


def test_synthetic_xyzac_under_g43_4(synthetic):
    run = _fit(synthetic)
    n_in, n_out = len(synthetic.splitlines()), len(run.text.splitlines())
    assert n_in >= 3 * n_out
    assert run.report["tool_chains"][0]["decision"] == "fit"
    # the curve carries A and C in its control-point blocks, read back as one tool path
    curves = [b.element for b in read_program(run.text).blocks if b.motion == "G6.2"
              and b.element is not None]
    assert curves and all(isinstance(c, ToolPathCurve) and c.axes == "AC" for c in curves)
    v = verify_texts(synthetic, run.text, 0.005, angle_tol=0.01)
    assert v.ok and v.max_point_deviation_mm <= 0.005
    assert 0 < v.max_angle_deviation_deg <= 0.01
    # verify measures the rotary axes independently: a control point's A moved by 0.2 deg
    # (tip untouched) is caught
    lines = run.text.splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if s.startswith("K") and " A" in s and i > 8)
    a = float(re.search(r"A(-?[\d.]+)", lines[k]).group(1))
    lines[k] = re.sub(r"A-?[\d.]+", f"A{a + 0.2:.3f}", lines[k])
    bad = verify_texts(synthetic, "".join(lines), 0.005, angle_tol=0.01)
    assert bad.max_angle_deviation_deg > 0.01 and not bad.ok
    # the tool tip alone did not move: a tip-only check would have passed it
    from nurbspost.core.distance import points_to_polylines, path_polylines
    from nurbspost.gcode.verify import cutting_points, feed_elements
    tip_only = points_to_polylines(cutting_points(read_program(synthetic)), path_polylines(
        feed_elements(read_program("".join(lines))), 1e-5))
    assert tip_only.max() <= 0.005


def test_without_tcp_moving_rotary_stays_g01(synthetic):
    no_tcp = synthetic.replace("G43.4 H1", "G43 H1 Z50.")
    run = _fit(no_tcp)
    assert run.text == no_tcp
    chain = run.report["tool_chains"][0]
    assert chain["decision"] == "fit-static" and "G43.4" in chain["reason"]
    forced = _fit(no_tcp, five_axis_nurbs=True)
    assert len(forced.text.splitlines()) * 3 <= len(no_tcp.splitlines())
    assert forced.report["tool_chains"][0]["reason"] == "--five-axis-nurbs"


def _g93_program(feeds_mm_min):
    pts = adaptive_samples(0.002)[:120]
    lengths = np.linalg.norm(np.diff(pts[:, :3], axis=0), axis=1)
    lines = ["G21 G90 G94", "G43.4 H1",
             "G00 X{:.3f} Y{:.3f} Z{:.3f} A{:.3f} C{:.3f}".format(*pts[0]), "G93"]
    for p, L, f in zip(pts[1:], lengths, feeds_mm_min(len(lengths))):
        lines.append("G01 X{:.3f} Y{:.3f} Z{:.3f} A{:.3f} C{:.3f}".format(*p)
                     + f" F{f / L:.4f}")   # inverse time: 1 / minutes of the block
    lines += ["G94", "M30"]
    return "\n".join(lines) + "\n"


def test_g93_constant_implied_feed():
    text = _g93_program(lambda n: np.full(n, 1500.0))
    kept = _fit(text)
    assert kept.text == text
    c = kept.report["tool_chains"][0]
    assert c["decision"] == "keep" and "PS1006" in c["reason"] and c["feed_mode"] == "G93"
    run = _fit(text, g93_to_g94=True)
    c = run.report["tool_chains"][0]
    assert c["decision"] == "fit" and abs(c["implied_feed_median"] - 1500) < 2
    out = run.text.splitlines()
    i = out.index("G94", 4)
    assert out[i + 1].startswith("G06.2") and " F1500" in out[i + 1]
    assert "G93 G01" in out and len(out) * 3 <= len(text.splitlines())
    # every G01 block after the restored G93 still carries its own inverse-time F
    after = out[out.index("G93 G01") + 1:]
    assert all(" F" in s for s in after if s.startswith("G01"))
    assert verify_texts(text, run.text, 0.005).ok
    # the same as Sinumerik BSPLINE: the restated "G93 G01" ends the spline (qa, s3)
    bs = _fit(text, g93_to_g94=True, format="bspline")
    out = bs.text.splitlines()
    i = out.index("G94", 4)
    assert out[i + 1].startswith("BSPLINE") and " F1500" in out[i + 1] and "G93 G01" in out
    fitted = read_program(bs.text)
    k = out.index("G93 G01")
    assert fitted.blocks[k].motion == "BSPLINE" and fitted.blocks[k].state.feed_mode == "G93"
    assert verify_texts(text, bs.text, 0.005).ok


def test_g93_three_axis_chain_converted_too(tmp_path):
    """A 3-axis post that writes G93 everywhere (no rotary words): --g93-to-g94 converts its
    constant-implied-feed chain as it does a tool chain's (qa s5 finding 4), in the streamed
    path too; without the flag it stays as written."""
    pts = adaptive_samples(0.002)[:120, :3]
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    lines = ["G21 G90 G94", "G00 X{:.3f} Y{:.3f} Z{:.3f}".format(*pts[0]), "G93"]
    lines += ["G01 X{:.3f} Y{:.3f} Z{:.3f}".format(*p) + f" F{1500.0 / L:.4f}"
              for p, L in zip(pts[1:], lengths)]
    text = "\n".join(lines + ["G94", "M30"]) + "\n"
    assert _fit(text).text == text
    run = _fit(text, g93_to_g94=True)
    assert len(run.text.splitlines()) * 3 <= len(text.splitlines())
    assert "G93 G01" in run.text and " F1500" in run.text
    assert verify_texts(text, run.text, 0.005).ok
    src, out = tmp_path / "g93.nc", tmp_path / "out.nc"
    src.write_text(text)
    fit_path(str(src), str(out), FitOptions(tol=0.005, g93_to_g94=True))
    assert out.read_text() == run.text


def test_g93_plunge_at_another_feed_only_cuts_the_chain():
    """A G93 chain whose first block runs at another implied feed (a plunge) is cut there:
    the constant part is converted and fitted, the plunge stays G01 with its own F (qa, s3)."""
    text = _g93_program(lambda n: np.r_[300.0, np.full(n - 1, 1500.0)])
    run = _fit(text, g93_to_g94=True)
    chains = run.report["tool_chains"]
    assert [c["decision"] for c in chains] == ["keep", "fit"]
    assert chains[0]["blocks"] == 1 and abs(chains[1]["implied_feed_median"] - 1500) < 2
    assert len(run.text.splitlines()) * 3 <= len(text.splitlines())
    assert verify_texts(text, run.text, 0.005).ok


def test_g93_varying_implied_feed_stays_g01():
    rng = np.random.default_rng(7)
    text = _g93_program(lambda n: 1500.0 * (1 + 0.1 * rng.random(n)))
    run = _fit(text, g93_to_g94=True)
    assert run.text == text
    # the implied feed changes by up to 10 % from block to block: the G93 run is cut wherever
    # it changes by more than 2 %, and no piece is long enough to be worth a curve
    chains = run.report["tool_chains"]
    assert len(chains) > 10 and run.report["nurbs_curves"] == 0
    assert all(c.get("implied_feed_spread", 0.0) <= 0.02 for c in chains)
    assert sum(c["blocks"] for c in chains) == len(text.splitlines()) - 6


def test_rotary_wrap_in_a_program_is_kept_as_written():
    s = np.linspace(0, 1, 150)
    c = 300 + 120 * s
    c = np.where(c >= 360, c - 360, c)
    rows = np.round(np.c_[50 * np.cos(s), 50 * np.sin(s), np.zeros_like(s), 10 * s, c], 3)
    text = "G21 G90 G94\nG43.4 H1\nG00 X50. Y0. Z0. A0. C300.\n" + "".join(
        "G01 X{:.3f} Y{:.3f} Z{:.3f} A{:.3f} C{:.3f}{}\n".format(*r, " F1000" if i == 0 else "")
        for i, r in enumerate(rows[1:])) + "M30\n"
    run = _fit(text)
    g01 = [ln for ln in text.splitlines() if ln.startswith("G01")]
    cval = [float(re.search(r"C(-?[\d.]+)", ln).group(1)) for ln in g01]
    wrap = g01[int(np.flatnonzero(np.diff(cval) < -180)[0]) + 1]
    assert wrap in run.text.splitlines()           # the wrap block, byte for byte
    cs = [float(x) for x in re.findall(r"C(-?[\d.]+)", run.text)]
    assert min(cs) >= 0 and max(cs) < 360           # never unwrapped
    assert verify_texts(text, run.text, 0.005).ok


@pytest.mark.skipif(not (CORPUS / "linuxcnc__impeller-7bl-xyzac.ngc").exists(),
                    reason="corpus absent")
def test_corpus_impeller_g93_chains_listed():
    text = (CORPUS / "linuxcnc__impeller-7bl-xyzac.ngc").read_text()
    run = _fit(text, g93_to_g94=True)
    chains = run.report["tool_chains"]
    assert len(chains) >= 10 and all(c["feed_mode"] == "G93" for c in chains)
    # the CAM's inverse-time feeds imply tip feeds that change from block to block: the 18
    # G93 runs are cut into runs of constant implied feed (most 1-7 blocks); without G43.4
    # the rotary axes may not move in a curve, so all stay G01
    assert all(c.get("implied_feed_spread", 0.0) <= 0.02 for c in chains)
    assert max(c["blocks"] for c in chains) < 50 and run.text == text
    assert {c["decision"] for c in chains} <= {"keep", "fit-static", "fit-xyz"}


@pytest.mark.skipif(not (CORPUS / "ugs__rotation.ngc").exists(), reason="corpus absent")
def test_corpus_rotation_passes_fitted_as_three_axis_curves():
    with open(CORPUS / "ugs__rotation.ngc", newline="") as fh:
        full = fh.read()
    text = "".join(full.splitlines(keepends=True)[:1500])
    run = _fit(text)
    c = run.report["tool_chains"][-1]
    assert c["axes"] == "XYZA" and c["decision"] == "fit-static"
    assert run.report["nurbs_curves"] >= 5
    assert len(run.text.splitlines()) * 5 < len(text.splitlines())
    # no curve turns A (no TCP in this program): the curves are plain three-axis NURBS
    fitted = read_program(run.text)
    assert not any(isinstance(b.element, ToolPathCurve) for b in fitted.blocks)
    assert verify_texts(text, run.text, 0.005).ok


def test_rotary_self_check_fallback_keeps_g01(synthetic, monkeypatch):
    """When the independent rotary check of the whole output fails, the rotary curves stay
    G01 and the program is still written (never refused for hard geometry)."""
    import nurbspost.pipeline.tool_check as tool_check

    real = tool_check.piece_self_check

    def strict(program, fits, fitted, *args):
        out = real(program, fits, fitted, *args)
        if any(isinstance(b.element, ToolPathCurve) for b in fitted.blocks):
            out.max_angle_deviation_deg = 1.0
        return out

    monkeypatch.setattr(tool_check, "piece_self_check", strict)
    run = _fit(synthetic)
    assert run.text == synthetic
    assert any(r.get("kept_g01") == "rotary self-check" for r in run.report["regions"])


def test_rotary_words_with_four_decimals_start_exactly():
    """A program writing A with 4 decimals gets 4-decimal rotary control points: the curve's
    first control point is the position the previous block reached, to the last digit."""
    s = np.linspace(0, 1, 120)
    rows = np.c_[60 * s, 8 * np.sin(3 * s), np.zeros_like(s), 37.1234 + 20 * s ** 2]
    text = "G21 G90 G94\nG43.4 H1\nG00 X0. Y0. Z0. A37.1234\n" + "".join(
        "G01 X{:.3f} Y{:.3f} Z{:.3f} A{:.4f}{}\n".format(*r, " F1500" if i == 0 else "")
        for i, r in enumerate(rows[1:])) + "M30\n"
    run = _fit(text)
    first = next(ln for ln in run.text.splitlines() if ln.startswith("G06.2"))
    assert " A37.1234 " in first + " "
    assert verify_texts(text, run.text, 0.005).ok


def test_steep_rotary_steps_are_not_refused():
    """A random XYZAC chain (made by a random-program run; C turns up to 7 deg per mm of tip
    motion, 1.6 deg per 0.25 mm block typically) whose fitted path is within the band tip-only but far from it in the weighted
    tip-and-rotary space: verify re-measures tip-only, so the program is fitted, not refused."""
    from nurbspost.gcode import rotary

    text = (Path(__file__).parent / "data" / "five_axis_steep_rotary.nc").read_text()
    run = _fit(text)
    assert run.report["nurbs_curves"] > 0
    original, fitted = read_program(text), read_program(run.text)
    weighted = rotary.tool_path_check(original, fitted, 0.005, 0.01, 1e-5, 1e-6)
    assert weighted.max_path_deviation_mm > 0.015          # the weighted figure alone fails
    v = verify_texts(text, run.text, 0.005, angle_tol=0.01)
    assert v.ok and v.max_path_deviation_mm <= v.contour_tol_mm


def test_bspline_with_rotary_axes(synthetic):
    """--format bspline writes the five-axis curve as Sinumerik BSPLINE with A and C in the
    control-point blocks; read back, it is the G06.2 fit's curve (same knots up to the shift
    of the PL spans, same control points), and its rotary words are checked: one A word
    changed by 0.2 degrees fails verify."""
    run = _fit(synthetic, format="bspline")
    assert run.report["tool_chains"][0]["decision"] == "fit"
    assert len(synthetic.splitlines()) >= 3 * len(run.text.splitlines())
    assert run.report["dialect"]["format"] == "bspline"
    back = [b.element for b in read_program(run.text).blocks if b.motion == "BSPLINE"
            and b.element is not None]
    assert back and all(isinstance(c, ToolPathCurve) and c.axes == "AC" for c in back)
    g062 = [b.element for b in read_program(_fit(synthetic).text).blocks
            if b.motion == "G6.2" and b.element is not None]
    assert len(g062) == len(back)
    for a, b in zip(g062, back):
        assert np.allclose(a.knots - a.knots[0], b.knots, atol=1e-9)
        assert np.allclose(a.full().control_points, b.full().control_points, atol=1e-9)
    v = verify_texts(synthetic, run.text, 0.005, angle_tol=0.01)
    assert v.ok and 0 < v.max_angle_deviation_deg <= 0.01
    lines = run.text.splitlines(keepends=True)
    k = next(i for i, t in enumerate(lines) if t.startswith("PL=") and " A" in t)
    lines[k] = re.sub(r"A(-?[\d.]+)", lambda m: f"A{float(m.group(1)) + 0.2:.3f}", lines[k])
    bad = verify_texts(synthetic, "".join(lines), 0.005, angle_tol=0.01)
    assert not bad.ok and bad.max_angle_deviation_deg > 0.01


def test_linuxcnc_formats_keep_rotary_chains(synthetic):
    run = _fit(synthetic, format="g5")
    chain = run.report["tool_chains"][0]
    assert chain["decision"] == "keep" and "--format g5" in chain["reason"]
    assert run.text == synthetic


def test_piece_self_check_against_the_global_verify(synthetic):
    """fit checks programs with tool chains piece by piece (pipeline/tool_check.py): its
    figures bound the whole-program verify's from above (foot points lie on the curve), and
    it sees what verify sees: a changed rotary word, a lost line, an extra move."""
    from nurbspost.gcode.verify import verify_programs
    from nurbspost.pipeline import fit as pfit
    from nurbspost.pipeline.tool_check import piece_self_check

    prog = read_program(synthetic, "in.nc")
    opts = FitOptions()
    fits = pfit.fit_chains(prog, opts)
    text, fitted, chk = pfit._assemble_and_check(prog, fits, opts)
    glob = verify_programs(prog, fitted, opts.tol, opts.band, angle_tol=opts.angle_tol)
    assert chk.ok and glob.ok and chk.nurbs_curves == glob.nurbs_curves >= 1
    assert glob.max_point_deviation_mm - 1e-5 <= chk.max_point_deviation_mm <= opts.tol
    assert chk.max_path_deviation_mm <= opts.band
    assert 0 < chk.max_angle_deviation_deg <= opts.angle_tol
    lines = text.splitlines(keepends=True)
    k = next(i for i, t in enumerate(lines) if t.startswith("K") and " A" in t)

    def check(new_lines):
        return piece_self_check(prog, fits, read_program("".join(new_lines)), opts.tol,
                                opts.band, opts.angle_tol)

    bad = list(lines)
    bad[k] = re.sub(r"A(-?[\d.]+)", lambda m: f"A{float(m.group(1)) + 0.2:.3f}", bad[k])
    assert check(bad).max_angle_deviation_deg > opts.angle_tol
    first_kept = next(i for i, t in enumerate(lines) if t.startswith("G00"))
    lost = lines[:first_kept] + lines[first_kept + 1:]
    assert check(lost).missing_lines
    extra = lines[:k - 1] + ["G01 X0 Y0\n"] + lines[k - 1:]
    assert check(extra) is None or check(extra).missing_lines


def test_traori_counts_as_tool_centre_point_control(synthetic):
    """Sinumerik TRAORI (read by gcode/orient.py) gates rotary chains like G43.4; after
    TRAFOOF it does not."""
    sie = synthetic.replace("G43.4 H1", "TRAORI")
    assert sie != synthetic
    run = _fit(sie, format="bspline")
    c = run.report["tool_chains"][0]
    assert c["decision"] == "fit" and c["reason"] == "under TRAORI"
    assert "TRAORI" in run.text.splitlines() and verify_texts(sie, run.text, 0.005).ok
    off = sie.replace("TRAORI", "TRAORI\nTRAFOOF")
    assert _fit(off).report["tool_chains"][0]["decision"] == "fit-static"
