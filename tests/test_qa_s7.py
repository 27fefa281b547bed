"""QA regression tests (session 7): bugs found by the independent checker (qa) and fixed by
their owners. Each test checks the written bytes and exit codes itself."""

import re

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli

_XY = re.compile(r"X(-?[\d.]+) Y(-?[\d.]+)")


def _curve_ends(text):
    """(first, last) XY control point of every G06.2 curve of a written program."""
    out, cur = [], None
    for line in text.splitlines():
        if line.startswith("G06.2"):
            m = _XY.search(line)
            cur = [(float(m[1]), float(m[2]))] * 2
            out.append(cur)
        elif cur is not None and line.startswith("K"):
            m = _XY.search(line)
            if m:
                cur[1] = (float(m[1]), float(m[2]))
        else:
            cur = None
    return out


def _dwell_program(relative):
    """Two half circles of 80 chords each (R20, 3 decimals) joined by a Fanuc dwell
    ``G04 X0.5`` (0.5 s), in G90 or G91 (increments that add up to the rounded points)."""
    t = np.linspace(0, np.pi, 161)
    pts = np.round(np.c_[20 * np.cos(t), 20 * np.sin(t)] * 1000).astype(int)
    lines = ["G21 G90 G17 G94", "G0 X20. Y0. Z1.", "G1 Z0. F500."]
    if relative:
        lines.append("G91")
    for i in range(1, len(pts)):
        if i == 81:
            lines.append("G04 X0.5")
        p = pts[i] - pts[i - 1] if relative else pts[i]
        lines.append(f"G1 X{p[0] / 1000:.3f} Y{p[1] / 1000:.3f}")
    lines += ["G90 G0 Z5.", "M30"]
    return "\n".join(lines) + "\n", {(a / 1000, b / 1000) for a, b in pts}


@pytest.mark.parametrize("relative", [False, True])
def test_a_fanuc_dwell_x_is_no_move(tmp_path, relative):
    """08:00 qa FINDING s7-1: ``G04 X0.5`` (the Fanuc/Haas dwell, 0.5 s) was read as a move
    to X0.5: the curve after it started at X0.5 while the control stands still, and in G91 the
    whole chain after it was written 0.5 mm off. Every curve must start and end where the
    original program is (the dwell moves nothing), and the dwell line is kept."""
    text, true_points = _dwell_program(relative)
    src = tmp_path / "d.nc"
    src.write_text(text)
    r = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert r.exit_code == 0, r.output
    assert "G04 X0.5" in r.output.splitlines()
    ends = _curve_ends(r.output)
    assert len(ends) >= 2                      # both halves fitted
    for first, last in ends:
        assert first in true_points, first
        assert last in true_points, last


@pytest.mark.parametrize("word", ["Z-#101", "Z-[#101]", "Z+#101", "Z-#<_depth>"])
def test_a_signed_macro_value_is_read_not_refused(tmp_path, word):
    """08:05 qa FINDING s7-2: ``G1 Z-#101 F300.`` (Fanuc macro B and LinuxCNC both run it:
    rs274 gives STRAIGHT_FEED(.., -0.5)) was refused with 'Z word without a number', so the
    whole program went unfitted. The line is kept as written and the chain after it (whose
    every line states X and Y) is still fitted; the line after it stays G01 (Z unknown there is
    not moved, X and Y are restated)."""
    x = np.linspace(0, 30, 301)
    chain = [f"G1 X{a:.3f} Y{4 * np.sin(a / 5):.3f}" + (" F1500." if i == 0 else "")
             for i, a in enumerate(x)]
    lines = ["G21 G90 G94", "#101=0.5", "#<_depth>=0.5", "G0 X0. Y0. Z1.",
             f"G1 {word} F300."] + chain + ["G0 Z5.", "M30"]
    src = tmp_path / "m.nc"
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    assert got[:5] == lines[:5]                       # the macro lines, byte for byte, in order
    assert got[-2:] == lines[-2:]
    assert any(s.startswith("G06.2") for s in got)    # the chain after it is fitted
    assert len(got) < len(lines) // 2


def _sub_program(pre, post):
    """A main program calling O1000 (kept after M30: an R10 arc of 120 chords) under ``pre``."""
    lines = ["%", "O0001", "G21 G90 G17 G94", "G0 X0. Y0. Z5."] + pre + ["M98 P1000"] + post
    lines += ["G0 Z50.", "M30", "O1000 (SUB)", "G90 G0 X10. Y0. Z1.", "G1 Z-0.5 F300."]
    for i in range(1, 121):
        t = i * np.pi / 240
        lines.append(f"G1 X{10 * np.cos(t):.3f} Y{10 * np.sin(t):.3f}" + (" F1200." if i == 1 else ""))
    return lines + ["G0 Z5.", "M99", "%"]


@pytest.mark.parametrize("pre,post,fitted", [([], [], True),
                                             (["G51 X0. Y0. P3."], ["G50"], False),
                                             (["G51 X0. Y0. I2. J1. K1."], ["G50"], False),
                                             (["G16"], ["G15"], False),
                                             (["G68 X0. Y0. R30."], ["G69"], True)])
def test_a_subprogram_called_under_scaling_is_not_fitted(tmp_path, pre, post, fitted):
    """08:20 qa FINDING s7-3: a subprogram body kept after M30 was fitted though its only call
    ran it under ``G51 X0. Y0. P3.``: the control scales the curve, and its 3.86 um (program
    space) became 11.58 um > tol at the machine; under G16 its X/Y are radius and angle. The
    body stays as written under a transform that does not keep distances; a plain call and a
    rotation (rigid) still get it fitted."""
    lines = _sub_program(pre, post)
    src = tmp_path / "s.nc"
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    if fitted:
        assert any(s.startswith("G06.2") for s in got) and len(got) < len(lines) // 2
    else:
        assert got == lines


def _arc_chain(first_extra):
    t = np.linspace(0, np.pi / 2, 81)
    return [f"G1 X{20 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" + (first_extra if i == 1 else "")
            for i, a in enumerate(t) if i]


@pytest.mark.parametrize("word", ["F#1", "F[#1*2]", "F#<_f>"])
@pytest.mark.parametrize("alone", [False, True])
def test_a_feed_from_a_parameter_is_not_replaced_by_the_old_feed(tmp_path, word, alone):
    """08:30 qa FINDING s7-4: after ``G1 X.. Y.. F#1`` (#1=1500.) the curves of the chain were
    written with the feed before it (``F500.``): LinuxCNC runs 1500 there. No curve may state
    a feed the control is not at; the same program with a literal ``F1500.`` is fitted at 1500."""
    head = ["G21 G90 G17 G94", "#1=1500.", "#<_f>=1500.", "G0 X20. Y0. Z1.", "G1 Z0. F500."]
    for w, literal in ((word, False), ("F1500.", True)):
        body = ([w] + _arc_chain("")) if alone else _arc_chain(" " + w)
        lines = head + body + ["G0 Z5.", "M30"]
        src = tmp_path / "f.nc"
        src.write_text("\n".join(lines) + "\n")
        r = CliRunner().invoke(cli, ["fit", str(src), "-q"])
        assert r.exit_code == 0, r.output
        curves = [s for s in r.output.splitlines() if s.startswith("G06.2")]
        if literal:
            assert curves and all(s.endswith("F1500.") for s in curves[:1])
        else:
            assert not any(re.search(r"F500\.?$", s) for s in curves), curves


@pytest.mark.parametrize("g", ["G#1", "G[#1]"])
def test_a_motion_code_from_a_parameter_is_not_taken_for_g1(tmp_path, g):
    """08:31 qa FINDING s7-5: ``G#1 X.. Y..`` with #1=0 and 78 lines ``X.. Y..`` after it (rapids
    at the control: LinuxCNC ran 82 rapids) were fitted into one feed curve at F500. With the
    motion mode unknown nothing is fitted: the program comes out byte for byte."""
    lines = ["G21 G90 G17 G94", "#1=0", "G0 X20. Y0. Z1.", "G1 Z0. F500."]
    chain = [s.replace("G1 ", "") for s in _arc_chain("")]
    lines += [f"{g} {chain[0]}"] + chain[1:] + ["G0 Z5.", "M30"]
    src = tmp_path / "g.nc"
    src.write_text("\n".join(lines) + "\n")
    for fmt in ("g06.2", "g5.2"):
        r = CliRunner().invoke(cli, ["fit", str(src), "-q", "--format", fmt])
        assert r.exit_code == 0, r.output
        assert r.output.splitlines() == lines


def test_an_iso_colon_program_number_is_a_program_start(tmp_path):
    """09:19 qa note (a): Fanuc ISO code writes the program number with a colon (``:1000``
    for ``O1000``); it was refused ('unexpected character :'), so nothing was fitted. It is
    kept as written and the chain after it is fitted."""
    lines = ["%", ":1000 (PART)", "G21 G90 G17 G94", "G0 X20. Y0. Z1.", "G1 Z0. F500."]
    lines += _arc_chain(" F800.") + ["G0 Z5.", "M30", "%"]
    src = tmp_path / "c.nc"
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    assert got[:5] == lines[:5] and got[-3:] == lines[-3:]
    assert any(s.startswith("G06.2") for s in got) and len(got) < len(lines) // 2
