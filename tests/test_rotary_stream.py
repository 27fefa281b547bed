"""Programs with rotary (tool) chains, streamed segment by segment (pipeline/rotary_stream.py):
the same bytes and report as the whole-program path, without reading the program whole."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from nurbspost.gcode.reader import read_program
from nurbspost.pipeline import rotary_stream
from nurbspost.pipeline.fit import fit_path, fit_program_whole
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.rotary_stream import fit_rotary_blocks

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from five_axis_synthetic import adaptive_samples  # noqa: E402

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus"


def _program(nl="\n") -> str:
    """Tool chains under G43.4 (XYZAC), a G93 chain, three-axis arcs (one in inch, one in
    G91) and a 3+2 chain (A and C written, constant), separated by rapids, comments, M codes
    and a path-control statement, so that a small segment cuts it in many places."""
    pts = adaptive_samples(0.002)
    lines = ["%", "(rotary stream test)", "G21 G90 G17 G94", "G64 P0.01", "G43.4 H1"]

    def rot(p, feed=None):
        return "G01 X{:.3f} Y{:.3f} Z{:.3f} A{:.3f} C{:.3f}".format(*p) + \
            (f" F{feed}" if feed else "")

    lines.append("G00 X{:.3f} Y{:.3f} Z{:.3f} A{:.3f} C{:.3f}".format(*pts[0]))
    lines += [rot(p, 2000 if i == 0 else None) for i, p in enumerate(pts[1:160])]
    lines += ["G00 Z20.", "(arc pass)", "M08"]
    for j, (units, dist) in enumerate((("G21", "G90"), ("G20", "G90"), ("G21", "G91"))):
        s = 25.4 if units == "G20" else 1.0
        r = 20.0 / s
        lines += [f"{units} {dist}" if dist == "G90" else f"{units} G90", f"G00 X{r:.4f} Y0. Z1."]
        if dist == "G91":
            lines.append("G91")
        prev = (r, 0.0)
        for i in range(1, 90):
            t = i * math.pi / 89
            x, y = r * math.cos(t), r * math.sin(t) * (1 + 0.1 * j)
            if dist == "G91":
                lines.append(f"G01 X{x - prev[0]:.4f} Y{y - prev[1]:.4f}"
                             + (" F900" if i == 1 else ""))
            else:
                lines.append(f"G01 X{x:.4f} Y{y:.4f}" + (" F900" if i == 1 else ""))
            prev = (float(f"{x:.4f}"), float(f"{y:.4f}")) if dist == "G90" else (x, y)
        lines += ["G90 G21", "G00 Z20."]
    # G93 chain at a constant implied tip feed
    q = pts[160:260]
    lines.append("G00 X{:.3f} Y{:.3f} Z{:.3f} A{:.3f} C{:.3f}".format(*q[0]))
    lines.append("G93")
    for a, b in zip(q[:-1], q[1:]):
        L = float(np.linalg.norm(b[:3] - a[:3]))
        lines.append(rot(b) + f" F{1500.0 / L:.4f}")
    lines += ["G94", "G00 Z30."]
    # an input G06.2 curve of 40 control points, a chain straight after it (a dialect's
    # context line goes before the curve, never between its lines: no segment ends inside it)
    n = 40
    knots = [0] * 4 + list(range(1, n - 3)) + [n - 3] * 4
    cps = [(2.0 * i, -10.0 + 3 * math.sin(i / 4), 1.0) for i in range(n)]
    lines.append("G00 X0. Y-10. Z1.")
    lines.append(f"G06.2 P4 K{knots[0]} X{cps[0][0]:.3f} Y{cps[0][1]:.3f} Z1. F800")
    for k, c in zip(knots[1:n], cps[1:]):
        lines.append(f"K{k} X{c[0]:.3f} Y{c[1]:.3f}")
    lines += [f"K{k}" for k in knots[n:]]
    x0, y0 = cps[-1][0], float(f"{cps[-1][1]:.3f}")
    lines += [f"G01 X{x0 + 0.3 * i:.3f} Y{y0 + math.sin(0.3 * i / 3):.3f}" for i in range(1, 60)]
    lines += ["G00 Z30.", "(3+2)"]
    lines.append("G00 X0. Y0. Z2. A30. C45.")
    for i in range(1, 80):
        x = 0.4 * i
        lines.append(f"G01 X{x:.3f} Y{3 * math.sin(x / 5):.3f} Z2. A30. C45."
                     + (" F1200" if i == 1 else ""))
    lines += ["G00 Z50.", "G49", "M30", "%"]
    return nl.join(lines) + nl


def _untimed(regions):
    return [{k: v for k, v in r.items() if not k.endswith("_us")} for r in regions]


@pytest.mark.parametrize("fmt,nl,kw", [
    ("g06.2", "\n", {}),
    ("g06.2", "\r\n", {"five_axis_nurbs": True, "g93_to_g94": True}),
    ("bspline", "\n", {"g93_to_g94": True}),
    ("g5", "\n", {}),
])
def test_segments_give_the_bytes_and_report_of_the_whole_path(fmt, nl, kw, monkeypatch):
    prog = read_program(_program(nl), "r.nc")
    opts = FitOptions(tol=0.005, format=fmt, **kw)
    whole = fit_program_whole(prog, opts)
    cuts = []
    real = rotary_stream._cuts
    monkeypatch.setattr(rotary_stream, "_cuts",
                        lambda b, prev: real(b, prev) and not cuts.append(b))
    out = []
    rep, fits = fit_rotary_blocks(iter(prog.blocks), "r.nc", opts, out.append, segment=30,
                                  units=lambda: prog.units, keep_fits=True)
    assert len(cuts) >= 4                     # cut into many segments
    assert "".join(out) == whole.text
    wr = whole.report
    assert wr["nurbs_curves"] >= (3 if fmt != "g5" else 2)
    if fmt in ("g06.2", "bspline"):
        assert any(t["decision"] != "keep" for t in wr["tool_chains"])
    for k in wr:
        if k in ("seconds", "regions"):
            continue
        if k in ("max_deviation_mm", "max_path_deviation_mm", "max_angle_deviation_deg"):
            # the whole path sweeps the whole output where its curves do not pair with the
            # fitted pieces (g5; the input's own G06.2 curve here), the stream measures each
            # chain's: both bounds within the promise, a few nm apart
            limit = {"max_deviation_mm": opts.tol, "max_path_deviation_mm": opts.band,
                     "max_angle_deviation_deg": opts.angle_tol}[k]
            assert 0 <= rep[k] <= limit and abs(rep[k] - wr[k]) <= 0.02 * limit, k
            continue
        assert rep[k] == wr[k], k
    assert _untimed(rep["regions"]) == _untimed(wr["regions"])
    # the chains of the stream are those of the whole program (indices in the whole program)
    assert [(c.first, c.last) for c, _ in fits] == [(c.first, c.last) for c, _ in whole.fits]


def test_fit_path_streams_a_rotary_program(tmp_path, monkeypatch):
    """fit_path on a program with tool chains gives the whole path's bytes and never reads
    the program whole."""
    import nurbspost.pipeline.fit as pfit

    text = _program()
    src = tmp_path / "r.nc"
    src.write_text(text)
    opts = FitOptions(tol=0.005, five_axis_nurbs=True)
    whole = fit_program_whole(read_program(text, str(src)), opts)

    def refuse(*a, **k):
        raise AssertionError("read whole")

    monkeypatch.setattr(pfit, "read_program", refuse)
    monkeypatch.setattr(pfit, "fit_program_whole", refuse)
    monkeypatch.setattr(rotary_stream, "SEGMENT", 50)
    sizes = []
    real_report = pfit.fit_report

    def counting(seg, *a):
        sizes.append(len(seg.blocks))
        return real_report(seg, *a)

    monkeypatch.setattr(pfit, "fit_report", counting)
    out, rj = tmp_path / "o.nc", tmp_path / "o.json"
    rep = fit_path(str(src), str(out), opts, report=str(rj))
    assert len(sizes) >= 4 and max(sizes) < len(text.splitlines())   # segments, not whole
    assert out.read_text() == whole.text
    assert rep["tool_chains"] == whole.report["tool_chains"]
    assert _untimed(list(rep["regions"])) == _untimed(whole.report["regions"])


@pytest.mark.skipif(not (CORPUS / "linuxcnc__impeller-7bl-xyzac.ngc").exists(),
                    reason="corpus absent")
def test_corpus_impeller_streamed_equals_whole():
    path = CORPUS / "linuxcnc__impeller-7bl-xyzac.ngc"
    prog = read_program(path.read_text(), str(path))
    opts = FitOptions(tol=0.005, five_axis_nurbs=True, g93_to_g94=True)
    whole = fit_program_whole(prog, opts)
    out = []
    rep, _ = fit_rotary_blocks(iter(prog.blocks), str(path), opts, out.append, segment=500,
                               units=lambda: prog.units)
    assert whole.report["nurbs_curves"] >= 1
    assert "".join(out) == whole.text
    assert rep["tool_chains"] == whole.report["tool_chains"]
    assert rep["max_deviation_mm"] == whole.report["max_deviation_mm"]


def _first_statement_program(letter: str, at: int) -> str:
    """Three passes of 120 G1 moves after a 3-axis start (no rotary word); the rotary axis
    ``letter`` is first written, as 0, on move ``at`` of the first pass and on every move
    after it (qa s6-2)."""
    lines = ["G21 G90 G94"]
    k = 0
    for p in range(3):
        lines += ["G0 Z1.", f"G0 X0. Y{p}.", "G1 Z-0.5 F300"]
        for i in range(1, 121):
            k += 1
            x = 0.05 * i
            word = f" {letter}0." if k >= at else ""
            lines.append(f"G1 X{x:.3f} Y{p + 0.5 * math.sin(x / 2):.3f}{word}"
                         + (" F1500" if i == 1 else ""))
    return "\n".join(lines + ["M30"]) + "\n"


@pytest.mark.parametrize("letter, at", [("A", 1), ("C", 60)])
def test_the_first_statement_of_a_rotary_axis_is_kept(letter, at):
    """The reader starts a rotary axis at an assumed 0: the block that first states it
    (``A0.`` from wherever the machine is) stays as written (the fit once dropped it: the axis
    looked constant, the curves wrote no rotary word), in the whole path and in segments (the
    later passes' first blocks are chain blocks: the axis is stated by then)."""
    text = _first_statement_program(letter, at)
    prog = read_program(text, "r.nc")
    opts = FitOptions(tol=0.005)
    whole = fit_program_whole(prog, opts)
    first = text.splitlines()[3 + at]
    assert f"{letter}0." in first and first + "\n" in whole.text.splitlines(keepends=True)
    assert whole.report["nurbs_curves"] >= 3 and len(whole.text.splitlines()) < 120
    out = []
    fit_rotary_blocks(iter(prog.blocks), "r.nc", opts, out.append, segment=20,
                      units=lambda: prog.units)
    assert "".join(out) == whole.text       # the stated axes carried from segment to segment
