"""--format g5 / g5.2 / bspline streamed (pipeline/stream.py with pipeline/dialect_output.py):
the same bytes as the whole-program path (fit_program_whole), checked window by window."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import pytest

from nurbspost.gcode.linuxcnc import path_blending_line
from nurbspost.gcode.reader import read_program
from nurbspost.gcode.siemens import CONTEXT_LINE
from nurbspost.gcode.verify import verify_programs
from nurbspost.pipeline.fit import fit_path, fit_program, fit_program_whole
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.stream import fit_blocks

FORMATS = ("g5", "g5.2", "bspline", "g06.2")
CORPUS = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpus"


def _wave(x, j):
    return 1.2 * math.sin(x / 1.3 + j) + 0.5 * abs(math.sin(x / 1.75))


def _program(nl="\n"):
    """XY passes (G5 is XY only) with what the context lines must get right: a path-control
    statement of the program (restored after each chain with curves), comments and an M code
    after the move into a chain (held back until the chain is fitted), a chain with no move
    before it, a short chain (stays G01), an incremental chain and an inch part."""
    ln = ["%", "G21 G90 G94 G17", "G64 P0.02", "G00 X0 Y0 Z1", "G01 Z0 F300"]
    for j in range(3):
        pts = [(0.05 * i, 0.6 * j + 0.3 * _wave(0.05 * i, j)) for i in range(100)]
        ln += [f"G00 X{pts[0][0]:.3f} Y{pts[0][1]:.3f}", "(pass %d)" % j, "M08"]
        ln += [f"G01 X{x:.3f} Y{y:.3f} F1500" if i == 1 else f"X{x:.3f} Y{y:.3f}"
               for i, (x, y) in enumerate(pts) if i]
        if j == 1:
            ln += ["G61", "(exact stop from here)"]
    ln += ["(a chain right after a comment)"]
    ln += [f"X{8 - 0.04 * i:.3f} Y{3 + 0.2 * math.cos(0.04 * i):.3f}" for i in range(1, 120)]
    ln += ["G00 X0 Y5", "G01 X0.5 Y5", "X1 Y5.01", "X1.5 Y5"]          # too short to fit
    ln += ["G91", "G01 X0.05 Y0.01"] + [f"X0.05 Y{0.01 * math.cos(0.1 * i):.4f}"
                                         for i in range(100)] + ["G90"]
    ln += ["G20", "G00 X0 Y0.3", "G01 X0 Y0.3 F40"]
    ln += [f"X{0.002 * i:.4f} Y{0.3 + 0.01 * math.sin(0.01 * i):.4f}" for i in range(1, 150)]
    ln += ["G21", "M30", "%"]
    return nl.join(ln) + nl


@functools.lru_cache(maxsize=None)
def _whole(fmt, nl="\n"):
    prog = read_program(_program(nl), "d.nc")
    return prog, fit_program_whole(prog, FitOptions(tol=0.005, format=fmt))


@pytest.mark.parametrize("fmt,nl", [("g5", "\r\n"), ("g5.2", "\n"), ("bspline", "\n"),
                                    ("g06.2", "\n")])
def test_streamed_is_the_whole_program_output(fmt, nl):
    prog, whole = _whole(fmt, nl)
    run = fit_program(prog, FitOptions(tol=0.005, format=fmt))    # streamed (fit_blocks)
    streamed, rep = run.text, run.report
    assert streamed == whole.text
    assert rep["nurbs_curves"] == whole.report["nurbs_curves"] >= 4
    for key in ("output_lines", "dialect", "control_points", "points_in", "chains"):
        assert rep[key] == whole.report[key], key
    check = verify_programs(prog, read_program(streamed, "o.nc"), 0.005)
    assert check.ok and check.max_point_deviation_mm <= 0.005
    assert rep["max_deviation_mm"] <= 0.005 + 1e-5
    if fmt in ("g5", "g5.2"):      # the program's G64 P0.02 restored after early chains
        context = path_blending_line(0.005, "G21") + nl
        assert streamed.count(context) >= 2 and streamed.count("G64 P0.02" + nl) >= 2


@pytest.mark.parametrize("fmt", ("g5", "bspline"))
def test_windowed_dialect_chain(fmt, tmp_path):
    """A chain longer than the window: fitted in windows, each checked; the context line once,
    before the first window with a curve, the program's mode restated once after the chain."""
    ln = ["G21 G90 G17", "G64 P0.05", "G00 X0 Y0", "G01 X0 Y0 F1000"]
    ln += [f"X{0.05 * i:.3f} Y{_wave(0.05 * i, 0):.3f}" for i in range(1, 500)]
    ln += ["G00 X0 Y0", "M30"]
    text = "\n".join(ln) + "\n"
    prog = read_program(text, "w.nc")
    opts = FitOptions(tol=0.005, format=fmt)
    out = []
    res = fit_blocks(iter(prog.blocks), "w.nc", opts, out.append, window=120)
    streamed = "".join(out)
    fitted = read_program(streamed, "o.nc")
    check = verify_programs(prog, fitted, 0.005)
    assert check.ok and res.nurbs_curves >= 3
    assert len({r["first_line"] for r in res.regions}) == 1 and len(res.regions) >= 4
    context = (path_blending_line(0.005, "G21") if fmt == "g5" else CONTEXT_LINE) + "\n"
    assert streamed.count(context) == 1
    if fmt == "g5":
        assert streamed.count("G64 P0.05\n") == 2          # the program's, and restored
        assert streamed.index(context) < streamed.index("G5 ") < streamed.rindex("G64 P0.05\n")
    assert res.output_lines == len(streamed.splitlines())


@pytest.mark.parametrize("fmt", ("g5.2", "bspline"))
def test_fit_path_streams_dialects(fmt, tmp_path, monkeypatch):
    """fit_path no longer reads a dialect program whole: the same bytes and report figures."""
    import nurbspost.pipeline.fit as pfit

    src = tmp_path / "d.nc"
    src.write_text(_program())
    whole = _whole(fmt)[1]

    def no_whole(*a, **kw):
        raise AssertionError("read whole")

    monkeypatch.setattr(pfit, "read_program", no_whole)
    rep = fit_path(str(src), str(tmp_path / "o.nc"), FitOptions(tol=0.005, format=fmt),
                   report=str(tmp_path / "r.json"))
    assert (tmp_path / "o.nc").read_text() == whole.text
    for key in ("nurbs_curves", "control_points", "nurbs_blocks", "output_lines", "points_in",
                "chains", "dialect", "input_lines"):
        assert rep[key] == whole.report[key], key


@pytest.mark.skipif(not (CORPUS / "linuxcnc__51MeanderAve.ngc").exists(), reason="no corpus")
@pytest.mark.parametrize("fmt", ("g5", "bspline"))
def test_corpus_file_streamed_as_whole(fmt):
    path = CORPUS / "linuxcnc__51MeanderAve.ngc"
    text = path.read_text()
    prog = read_program(text, str(path))
    opts = FitOptions(tol=0.01, format=fmt)
    streamed, whole = fit_program(prog, opts), fit_program_whole(prog, opts)
    assert streamed.text == whole.text and streamed.report["nurbs_curves"] >= 2
    assert streamed.report["dialect"] == whole.report["dialect"]


def test_orientation_vector_program_still_fitted_whole(tmp_path):
    """A BSPLINE program with orientation vectors (dual curves, gcode/orient.py) is read whole
    by fit_path, as before dialects streamed: the same bytes as fit_program_whole."""
    from test_orient import program, tilting_path

    text = program(*tilting_path())
    src = tmp_path / "v.nc"
    src.write_text(text)
    opts = FitOptions(format="bspline")
    rep = fit_path(str(src), str(tmp_path / "o.nc"), opts)
    whole = fit_program_whole(read_program(text, str(src)), opts)
    assert (tmp_path / "o.nc").read_text() == whole.text
    assert rep["nurbs_curves"] == whole.report["nurbs_curves"] >= 1 and rep["tool_chains"]
