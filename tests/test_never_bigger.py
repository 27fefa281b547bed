"""Never bigger by default: a curve replaces G01 lines only when it takes fewer lines."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli
from nurbspost.core.fit import fit_chain
from nurbspost.gcode.fanuc import line_cost, run_lines

from conftest import g01_program


def wavy_legs(npts, amp, periods, length=6.0, legs=12):
    """Legs of ``npts`` points, each a sine wave across its chord, joined at 90/-60 degree
    corners: short regions whose curves need many control points."""
    out, pos, ang = [np.zeros(3)], np.zeros(3), 0.0
    for k in range(legs):
        t = np.linspace(0, 1, npts)[1:]
        d = np.array([np.cos(ang), np.sin(ang), 0])
        n = np.array([-np.sin(ang), np.cos(ang), 0])
        leg = pos + length * t[:, None] * d + amp * np.sin(periods * np.pi * t)[:, None] * n
        out.extend(leg)
        pos, ang = leg[-1], ang + np.radians(90 if k % 2 else -60)
    return np.round(np.array(out), 3)


def _fit(text, *extra):
    r = CliRunner().invoke(cli, ["fit", "-", "-q", "--report", "-", "-o", "/dev/null", *extra],
                           input=text)
    assert r.exit_code == 0, r.output
    return json.loads(r.output)


def test_program_never_grows_by_default_and_allow_growth_keeps_old_behaviour():
    text = g01_program(wavy_legs(14, 0.05, 4))
    default, grown = _fit(text), _fit(text, "--allow-growth")
    assert grown["output_lines"] > grown["input_lines"]      # the old behaviour: curves anyway
    assert grown["nurbs_curves"] == 12
    assert default["output_lines"] <= default["input_lines"]
    rules = [r["rule"] for r in default["regions"]]
    assert any(r.startswith("G01: the curve takes") for r in rules)
    assert all("rule" in r for r in grown["regions"])
    assert default["allow_growth"] is False and grown["allow_growth"] is True


def test_curves_that_save_lines_are_kept():
    text = g01_program(wavy_legs(14, 0.1, 2))
    rep = _fit(text)
    assert rep["nurbs_curves"] == 12 and rep["output_lines"] < rep["input_lines"]
    for r in rep["regions"]:
        if r.get("control_points") and not r.get("kept_g01"):
            assert r["lines_curve"] < r["lines_g01"]
            assert r["rule"] == f"curve: {r['lines_curve']} lines for {r['lines_g01']}"


def test_line_cost_is_the_writers():
    pts = wavy_legs(14, 0.1, 2)
    fit = fit_chain(pts, 0.005, allow_growth=True)
    c = fit.curves[0]
    assert line_cost(c) == c.n_control + c.order and line_cost(None) == 8
    assert run_lines(False) == 1 and run_lines(True) == 2
    # a writer whose curves cost more keeps the G01 lines
    dear = fit_chain(pts, 0.005, line_cost=lambda c: 8 if c is None else 10 * c.n_control)
    assert dear.curves == []
    assert all(p.stats["rule"].startswith("G01") for p in dear.pieces)


def test_a_run_that_only_pays_its_restated_line_goes_back_to_g01():
    pts = wavy_legs(14, 0.1, 2, legs=1)
    plain = fit_chain(pts, 0.005)
    (piece,) = [p for p in plain.pieces if p.curve is not None]
    saved = piece.stats["lines_g01"] - piece.stats["lines_curve"]
    again = fit_chain(pts, 0.005, run_lines=saved)
    assert again.curves == [] and "run of curves" in again.pieces[-1].stats["rule"]


def _flanks(n_flanks=60, npts=16, terse=False):
    """Half-ellipse flanks (2 x 1.5 mm) of ``npts`` points, each starting with a corner one
    millimetre on from the last, plain ``X.. Y..`` lines (``terse``: ``x.076y.574``, the
    hobby style): few points per curve, so a curve of fewer lines may still take more bytes
    than they do (qa s8-12, p8/flankstd_16.nc)."""
    t = np.linspace(0, np.pi, npts)[1:]
    lines = ["G21 G90 G17 G94", "G0 X0 Y0 Z1", "G1 Z0 F500"]
    for k in range(n_flanks):
        sign = 1 if k % 2 == 0 else -1
        for x, y in np.round(np.c_[k + 1 - np.cos(t), sign * 1.5 * np.sin(t)], 3):
            word = f"X{x:.3f} Y{y:.3f}"
            if terse:
                word = word.replace(" ", "").replace("X0.", "X.").replace("Y0.", "Y.") \
                           .replace("Y-0.", "Y-.").lower()
            lines.append(word)
    return "\n".join(lines + ["G0 Z5", "M30"]) + "\n"


@pytest.mark.parametrize("fmt", ["g06.2", "g5", "g5.2", "bspline"])
@pytest.mark.parametrize("terse", [False, True])
def test_never_bigger_in_bytes(tmp_path, fmt, terse):
    """qa s8-12: the never-bigger rule counted lines only: short curved flanks came out up to
    13 % bigger in bytes. A run of curves is written only where its text is shorter."""
    text = _flanks(terse=terse)
    src = tmp_path / "f.nc"
    src.write_text(text)
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", "--format", fmt])
    assert r.exit_code == 0, r.output
    assert len(r.output.encode()) <= len(text.encode())
    assert r.output.count("\n") <= text.count("\n")


@pytest.mark.parametrize("fmt", ["g06.2", "g5", "g5.2", "bspline"])
def test_the_byte_bound_is_an_upper_bound(tmp_path, fmt, monkeypatch):
    """never_bigger skips writing a run out when its bound is below the G01 bytes: the bound
    must exceed the text the writer makes, for every run of every format."""
    from types import SimpleNamespace

    import nurbspost.pipeline.never_bigger as nb
    from nurbspost.core.fit import ChainFit
    from nurbspost.core.joins import curve_runs
    from nurbspost.gcode.dialects import writer_for
    from nurbspost.gcode.program import chain_lines

    calls = []
    real = nb.drop_bigger_runs

    def recording(points, fit, texts, state, feed, **kw):
        calls.append((points, fit, texts, state, feed, kw))
        return real(points, fit, texts, state, feed, **kw)

    monkeypatch.setattr(nb, "drop_bigger_runs", recording)
    text = _flanks(n_flanks=12, npts=40)
    src = tmp_path / "f.nc"
    src.write_text(text)
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", "--format", fmt, "--jobs", "1"])
    assert r.exit_code == 0 and calls
    runs = 0
    for points, fit, texts, state, feed, kw in calls:
        blocks = [SimpleNamespace(state=state, text=t) for t in texts]
        pieces = list(fit.pieces)
        for i, j in curve_runs(pieces):
            run = tuple(pieces[i:j])
            written = sum(len(line) for line in chain_lines(
                blocks, points, feed, ChainFit(run), nl="\n", decimals=kw["decimals"] + 2,
                knot_decimals=kw["knot_decimals"], writer=writer_for(fmt, kw["tol"])))
            bound = nb._written_bound(run, kw["decimals"], kw["knot_decimals"], feed, "\n")
            assert written <= bound, (written, bound)
            runs += 1
    assert runs > 0
