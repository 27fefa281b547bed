"""QA regression tests (session 6): bugs found by the independent checker (qa) and fixed by
their owners. Each test checks the written bytes and exit codes itself."""

import re

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli


def _wave_program(n=300):
    x = np.linspace(0, 30, n)
    lines = ["G21 G90 G94", "G0 X0. Y0. Z1.", "G1 Z-0.5 F300"]
    lines += [f"G1 X{a:.3f} Y{4 * np.sin(a / 5):.3f}" + (" F1500" if i == 0 else "")
              for i, a in enumerate(x[1:])]
    return "\n".join(lines + ["G0 Z5.", "M30"]) + "\n"


@pytest.mark.parametrize("fallback", [False, True])
def test_an_unwritable_report_leaves_the_output_unwritten(tmp_path, fallback):
    """06:06 qa FINDING s6-1: with ``--report`` naming a path that cannot be written, ``fit``
    exited 1 ('cannot write') after it had already written ``-o``: fitting in place (the CAM
    hook's ``-o "$IN"``) replaced the plain program although exit 1 promises 'nothing written,
    the plain program untouched'."""
    text = _wave_program()
    src = tmp_path / "part.nc"
    src.write_bytes(text.encode())
    args = ["fit", str(src), "-o", str(src), "-q", "--report", str(tmp_path / "no" / "r.json")]
    r = CliRunner().invoke(cli, args + (["--fallback-copy"] if fallback else []))
    assert r.exit_code != 0
    assert src.read_bytes() == text.encode()          # the plain program, byte for byte
    out = tmp_path / "other.nc"
    args = ["fit", str(src), "-o", str(out), "-q", "--report", str(tmp_path / "no" / "r.json")]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 1 and not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["part.nc"]    # no temporary left behind


def _rotary_program(first_at):
    """A wave chain whose lines carry ``A0.`` from line ``first_at`` of the chain on; A is stated
    nowhere before (the machine's A is whatever the last job left)."""
    x = np.linspace(0, 20, 301)
    lines = ["G21 G90 G94", "G0 X0. Y0. Z1.", "G1 Z-0.5 F300"]
    for i, a in enumerate(x[1:]):
        s = f"G1 X{a:.3f} Y{0.6 * np.sin(a / 1.1):.3f}"
        lines.append(s + (" A0." if i >= first_at else "") + (" F1500" if i == 0 else ""))
    return lines + ["G0 Z5.", "M30"]


@pytest.mark.parametrize("fmt", ["g06.2", "bspline"])
@pytest.mark.parametrize("first_at", [0, 120])
def test_the_first_word_of_a_rotary_axis_is_not_dropped(tmp_path, fmt, first_at):
    """06:28 qa FINDING s6-2: a rotary axis never stated before was taken as 0, so the chain
    line that first states ``A0.`` was 'constant' and fitted away: the original turns A to 0
    there (from wherever it was), the fitted program never commanded A. The block that first
    states the axis must reach the output byte for byte, after the same kept lines."""
    lines = _rotary_program(first_at)
    src = tmp_path / "a.nc"
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "a.out"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q", "--format", fmt])
    assert r.exit_code == 0, r.output
    got = out.read_text().splitlines()
    first = next(s for s in lines if "A0." in s)
    assert first in got
    # everything the output says before it moves A: the kept lines before, in order
    before = got[:got.index(first)]
    assert not any("A" in s.split("(")[0] for s in before)
    assert [s for s in before if s in lines[:3]] == lines[:3]     # (writers add G64 / G01)
    assert len(got) < len(lines)        # the rest of the chain is still fitted


def _corner_program(decimals):
    """Two 3-decimal passes joined at a corner whose block is written with ``decimals``."""
    x = np.arange(0, 20.0001, 0.05)
    z = 0.5 * np.sin(x / 5)
    lines = ["G21 G90 G94", "G0 X0. Y0. Z1.", "G1 Z0. F300"]
    lines += [f"G1 X{a:.3f} Y0.000 Z{c:.3f}" + (" F2000" if i == 0 else "")
              for i, (a, c) in enumerate(zip(x[1:], z[1:]))]
    lines += [f"G1 X{20:.{decimals}f} Y{0.4:.{decimals}f} Z{0.043415:.{decimals}f}"]
    lines += [f"G1 X{a:.3f} Y0.400 Z{0.043415 + 0.3 * np.sin((20 - a) / 4):.3f}" for a in x[::-1][1:]]
    return lines + ["G0 Z5.", "M30"]


@pytest.mark.parametrize("decimals", [4, 5])
def test_a_curve_after_a_corner_starts_at_the_position(tmp_path, decimals):
    """07:05 qa FINDING s6-3: the writer takes the program's extra decimals at a chain's start
    only; a curve after a corner inside the chain, whose block is written with more decimals,
    started at the chain's 3 decimals ('G1 X20.0000 Y0.4000 Z0.0434' then 'G06.2 .. Z0.043'):
    its first control point was not the position the block before reached."""
    src = tmp_path / "c.nc"
    src.write_text("\n".join(_corner_program(decimals)) + "\n")
    out = tmp_path / "c.out"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    pos, curves, in_curve = {}, 0, False
    for line in out.read_text().splitlines():
        words = dict((k, float(v)) for k, v in re.findall(r"([A-Z])([-+]?[\d.]+)", line))
        if line.startswith("G06.2"):
            curves += 1
            start = {a: words.get(a, pos.get(a)) for a in "XYZ"}
            assert start == {a: pos.get(a) for a in "XYZ"}, (line, pos)
            in_curve = True
        elif in_curve and line.startswith("K"):
            pass
        else:
            in_curve = False
            if re.match(r"G0?[01]\b", line) or line.startswith(("X", "Y", "Z")):
                pos.update({a: words[a] for a in "XYZ" if a in words})
            continue
        pos.update({a: words[a] for a in "XYZ" if a in words})
    assert curves >= 2
