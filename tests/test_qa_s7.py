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
