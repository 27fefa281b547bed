"""The self-check's read-back of a G06.2 window (pipeline.window_check.read_back) by the reader's
items (curve bodies and G01 runs read at once) gives the line path's curves and kept lines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nurbspost.core.errors import FitCheckError
from nurbspost.gcode.model import ModalState
from nurbspost.gcode.reader import read_program
from nurbspost.pipeline import window_check
from nurbspost.pipeline.fit import fit_program
from nurbspost.pipeline.options import FitOptions


def _raster(units="G21", n=120, runs_of_g01=True):
    s = 1 / 25.4 if units == "G20" else 1.0
    lines = [f"{units} G90 G94 G17", "G00 X0 Y0 Z5"]
    for j in range(3):
        for i in range(n):
            x = 0.05 * i
            z = 1.1 * math.sin(x / 1.4 + j) + 0.5 * abs(math.sin(x / 2.2))
            if i == 0:
                lines += ["G00 Z5", f"G00 X{x * s:.4f} Y{0.5 * j * s:.4f}",
                          f"G01 Z{z * s:.4f} F1200"]
            else:
                lines.append(f"X{x * s:.4f} Z{z * s:.4f}")
        if runs_of_g01:            # a sharp zigzag the fitter keeps as G01 lines
            lines += [f"X{(6 + 0.5 * k) * s:.4f} Z{(1 + (k % 2)) * s:.4f}" for k in range(24)]
    return "\n".join(lines + ["M30"]) + "\n"


def _reference(lines, first_block, state):
    """The read-back as it was: the whole window read by read_program, block by block."""
    nl = "\r" if lines and lines[0][-1:] == "\r" else "\n"
    out = window_check.read_window(window_check.prefix(first_block, state, nl), lines, "w.nc")
    return ([b.element for b in out if b.motion == "G6.2" and b.element is not None],
            [b.text for b in out if b.motion != "G6.2"])


@pytest.mark.parametrize("units", ["G21", "G20"])
def test_read_back_by_items_is_the_line_paths(units):
    text = _raster(units)
    prog = read_program(text, "w.nc")
    out = fit_program(prog, FitOptions(tol=0.005)).text
    lines = out.splitlines(keepends=True)
    first, state = prog.blocks[0], ModalState()
    curves, passed, items = window_check.read_back(lines, first, state, "w.nc")
    ref_curves, ref_passed = _reference(lines, first, state)
    assert len(curves) == len(ref_curves) >= 3
    for a, b in zip(curves, ref_curves):
        assert type(a) is type(b) and a.degree == b.degree
        for f in ("knots", "control_points", "weights"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert passed == ref_passed
    assert any(type(i).__name__ == "CurveRun" for i in items)
    assert sum(1 for t in passed if t.startswith("X")) >= 24       # the kept zigzags


def test_read_back_error_is_a_fit_check_error():
    lines = ["G06.2 P4 K0 X0 Z0 F100\n", "K0 X1 Z1\n", "K0 X2 Z0 Q5\n", "K1\n"] * 1
    with pytest.raises(FitCheckError, match="self-check could not read the output back"):
        window_check.read_back(lines, read_program("G01 X0 Y0 Z0 F100\n", "w.nc").blocks[0],
                               ModalState(), "w.nc")
