"""Line ends of the streamed fit's output: a file of classic Mac lines (CR only) gets CR-only
output in every format (qa finding s5-1: the curve lines were written with LF, and our own
verify refused the mixed file)."""

from __future__ import annotations

import math

import pytest

from nurbspost.pipeline.fit import fit_path
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.verify import verify_files


def _arc_program(nl: str) -> str:
    lines = ["%", "(CR ONLY)", "G21 G90 G94 G17", "G0 X20. Y0. Z1.", "G1 Z-0.5 F300"]
    for i in range(1, 120):
        t = i * math.pi / 119
        lines.append(f"G1 X{20 * math.cos(t):.3f} Y{20 * math.sin(t):.3f}"
                     + (" F1500" if i == 1 else ""))
    lines += ["G0 Z5.", "M30", "%"]
    return nl.join(lines) + nl


@pytest.mark.parametrize("fmt", ["g06.2", "g5", "bspline"])
def test_cr_only_input_gives_cr_only_output(tmp_path, fmt):
    src, out = tmp_path / "cr.nc", tmp_path / "out.nc"
    src.write_bytes(_arc_program("\r").encode())
    rep = fit_path(str(src), str(out), FitOptions(tol=0.005, format=fmt), jobs=1)
    data = out.read_bytes()
    assert rep["nurbs_curves"] >= 1
    assert b"\n" not in data and data.endswith(b"%\r")
    assert data.count(b"\r") == rep["output_lines"]
    assert verify_files(str(src), str(out), 0.005).ok
