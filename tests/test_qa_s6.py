"""QA regression tests (session 6): bugs found by the independent checker (qa) and fixed by
their owners. Each test checks the written bytes and exit codes itself."""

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
