"""``nurbspost plot``: four PNG files with deterministic names; a clear error without matplotlib."""

import sys

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import g01_program
from nurbspost.pipeline.fit import fit_program
from nurbspost.pipeline.options import FitOptions
from nurbspost.cli.main import cli
from nurbspost.cli.plot import output_names
from nurbspost.gcode.reader import read_program

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def programs(tmp_path):
    s = np.linspace(0, 1.5 * np.pi, 300)
    r = 30 + 5 * np.sin(3 * s)
    pts = np.round(np.c_[r * np.cos(s), r * np.sin(s), np.zeros_like(s)], 3)
    text = g01_program(pts, feed=6000.0)
    run = fit_program(read_program(text, "wave.nc"), FitOptions(tol=0.005))
    assert run.report["nurbs_curves"] >= 1
    a, b = tmp_path / "wave.nc", tmp_path / "wave_fit.nc"
    a.write_text(text)
    b.write_text(run.text)
    return a, b


def test_plot_writes_four_pngs(tmp_path, programs):
    pytest.importorskip("matplotlib")
    a, b = programs
    prefix = str(tmp_path / "out" / "wave")
    (tmp_path / "out").mkdir()
    res = CliRunner().invoke(cli, ["plot", str(a), str(b), "-o", prefix])
    assert res.exit_code == 0, res.output
    names = output_names(prefix)
    assert [n.rsplit("-", 1)[1] for n in names] == ["path.png", "deviation.png", "radius.png", "feed.png"]
    assert res.output.split() == names
    for n in names:
        data = open(n, "rb").read()
        assert data[:8] == PNG_MAGIC
        assert len(data) > 15_000, n  # a drawn figure, not an empty canvas


def test_plot_window_zoom(tmp_path, programs):
    pytest.importorskip("matplotlib")
    a, b = programs
    prefix = str(tmp_path / "zoom")
    res = CliRunner().invoke(cli, ["plot", str(a), str(b), "-o", prefix,
                                   "--window", "0", "0", "20", "40"])
    assert res.exit_code == 0, res.output
    for n in output_names(prefix):
        assert open(n, "rb").read()[:8] == PNG_MAGIC


def test_plot_without_matplotlib_is_a_one_line_error(tmp_path, programs, monkeypatch):
    a, b = programs
    for mod in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    res = CliRunner().invoke(cli, ["plot", str(a), str(b), "-o", str(tmp_path / "x")])
    assert res.exit_code == 1
    out = res.output.strip().splitlines()
    assert len(out) == 1 and "matplotlib" in out[0] and "nurbspost[plot]" in out[0]
    assert not list(tmp_path.glob("x-*.png"))


def test_plot_malformed_input(tmp_path, programs):
    a, _ = programs
    bad = tmp_path / "bad.nc"
    bad.write_text("G21\nG1 X1 F100\nG1 Y1.2.3\n")
    res = CliRunner().invoke(cli, ["plot", str(a), str(bad), "-o", str(tmp_path / "x")])
    assert res.exit_code == 1 and f"{bad}:3:" in res.output


def test_feed_figure_colours_every_binding_limit(tmp_path, programs):
    """Every Limit code maps to one colour class; the feed figure is drawn for each controller
    with both programs' binding limits (the fitted wave is curvature- or feed-bound, the G01
    one corner-bound somewhere)."""
    pytest.importorskip("matplotlib")
    from nurbspost.cli.plot import BINDING_GROUPS, binding_group
    from nurbspost.core.feed import Limit
    from nurbspost.core.machine import load_machine
    from nurbspost.pipeline.analyze import Settings, analyze_program

    g = binding_group(np.array([int(x) for x in Limit] + [-1]))
    assert np.all(g[:-1] >= 0) and g[-1] == -1
    assert len({n for _, _, names in BINDING_GROUPS for n in names}) == len(Limit)
    a, b = programs
    for ctl in ("jerk", "linuxcnc"):
        an = analyze_program(read_program(a.read_text(), "a"), load_machine("hsm"),
                             Settings(controller=ctl, exact_stop=False), keep_profiles=True)
        s, v, _, codes = an.feed_along_path(with_binding=True)
        assert s.shape == v.shape == codes.shape
        assert np.any(binding_group(codes) == 3)  # junction / corner
    # the default (jerk) is drawn by test_plot_writes_four_pngs
    res = CliRunner().invoke(cli, ["plot", str(a), str(b), "-o", str(tmp_path / "l"),
                                   "--machine", "hsm", "--controller", "linuxcnc"])
    assert res.exit_code == 0, res.output
    assert open(f"{tmp_path / 'l'}-feed.png", "rb").read()[:8] == PNG_MAGIC
