"""The process pool over chains (pipeline/pool.py): byte-identical output and report."""

from __future__ import annotations

import math

from nurbspost.gcode.reader import read_program
from nurbspost.pipeline.fit import fit_path, stream_report
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.stream import fit_blocks


def _program(n_pass=6, n=150, long_pass=2, long_n=420):
    """Passes (one chain each) with rapids and comments between; pass ``long_pass`` has
    ``long_n`` points and a corner every 70, so a window of 100 blocks cuts it."""
    lines = ["%", "G21 G90 G94 G17", "G00 X0 Y0 Z5"]
    for j in range(n_pass):
        k = long_n if j == long_pass else n
        for i in range(k):
            x = 0.05 * i
            z = 1.2 * math.sin(x / 1.3 + j) + 0.5 * abs(math.sin(x / 1.75))
            if i == 0:
                lines += ["G00 Z5", f"G00 X{x:.3f} Y{0.4 * j:.3f}", f"G01 Z{z:.3f} F1500"]
            else:
                lines.append(f"X{x:.3f} Z{z:.3f}")
        lines.append(f"(pass {j})")
    return "\n".join(lines + ["M30", "%"]) + "\n"


def _untimed(regions):
    return [{k: v for k, v in r.items() if not k.endswith("_us")} for r in regions]


def _run(prog, jobs, window):
    out = []
    res = fit_blocks(iter(prog.blocks), "p.nc", FitOptions(tol=0.005), out.append,
                     window=window, jobs=jobs)
    return "".join(out), res


def test_two_jobs_give_the_same_bytes_and_report(monkeypatch):
    from nurbspost.pipeline import pool

    submitted = []
    real_submit = pool.ChainPool.submit

    def submit(self, chain, final, nl):
        submitted.append((chain.index, final))
        real_submit(self, chain, final, nl)

    monkeypatch.setattr(pool.ChainPool, "submit", submit)
    prog = read_program(_program(), "p.nc")
    one, r1 = _run(prog, 1, 100)
    two, r2 = _run(prog, 2, 100)
    # the first window fitted here (warm start), every later window and chain in a worker,
    # in input order, each chain ending with its final window
    assert [i for i, _ in submitted] == sorted(i for i, _ in submitted)
    assert [i for i, final in submitted if final] == [0, 1, 2, 3, 4, 5]
    assert submitted.count((2, False)) >= 3     # the long pass: windows of 100 blocks
    assert r1.nurbs_curves >= 6 and r1.chains == 6
    assert two == one
    assert (_untimed(r2.regions), r2.points_in, r2.output_lines, r2.nurbs_blocks, r2.dialect) == \
        (_untimed(r1.regions), r1.points_in, r1.output_lines, r1.nurbs_blocks, r1.dialect)
    assert (r2.max_deviation_mm, r2.max_path_deviation_mm) == \
        (r1.max_deviation_mm, r1.max_path_deviation_mm)
    # the long pass was cut into windows
    assert any(r["join"] != "start" and r["chain"] == 2 for r in r1.regions)


def test_fit_path_jobs(tmp_path):
    src = tmp_path / "p.nc"
    src.write_text(_program(n_pass=4, long_n=150))
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    ra = fit_path(str(src), str(a), FitOptions(tol=0.005))
    rb = fit_path(str(src), str(b), FitOptions(tol=0.005), jobs=2)
    assert a.read_bytes() == b.read_bytes()
    for r in (ra, rb):
        r.pop("seconds", None)
        r["regions"] = _untimed(r["regions"])
    assert ra == rb


def test_default_jobs_rule():
    import os

    from nurbspost.pipeline import pool

    cores = len(os.sched_getaffinity(0))
    assert pool.usable_cores() == cores
    assert pool.default_jobs(None) == 1                      # a pipe of unknown size
    assert pool.default_jobs(pool.POOL_MIN_BYTES - 1) == 1   # small: stays in this process
    assert pool.default_jobs(pool.POOL_MIN_BYTES) == cores
    assert pool.default_jobs(10 * pool.POOL_MIN_BYTES) == cores


def test_cli_default_jobs_uses_a_pool_and_gives_the_bytes_of_one_job(tmp_path, monkeypatch):
    """``nurbspost fit`` without --jobs on a "large" input (the threshold lowered) fits with a
    pool of the usable cores (2 forced here, so a one-core runner tests it too) and writes
    exactly the bytes of --jobs 1; the first chain is fitted in this process."""
    from click.testing import CliRunner

    from nurbspost.cli.main import cli
    from nurbspost.pipeline import pool

    src = tmp_path / "p.nc"
    src.write_text(_program(n_pass=4, long_n=150))
    monkeypatch.setattr(pool, "POOL_MIN_BYTES", 0)
    monkeypatch.setattr(pool, "usable_cores", lambda: 2)
    made, submitted = [], []
    real_init, real_submit = pool.ChainPool.__init__, pool.ChainPool.submit

    def init(self, jobs, *a):
        made.append(jobs)
        real_init(self, jobs, *a)

    def submit(self, chain, final, nl):
        submitted.append(chain.index)
        real_submit(self, chain, final, nl)

    monkeypatch.setattr(pool.ChainPool, "__init__", init)
    monkeypatch.setattr(pool.ChainPool, "submit", submit)
    outs = {}
    for name, extra in (("default", []), ("one", ["--jobs", "1"])):
        out = tmp_path / f"{name}.nc"
        r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q"] + extra)
        assert r.exit_code == 0, r.output
        outs[name] = out.read_bytes()
    assert made == [2]                      # the default made a pool of 2, --jobs 1 none
    assert submitted == [1, 2, 3]           # chain 0 fitted here (warm start), 1-3 in workers
    assert outs["default"] == outs["one"]
    assert outs["one"].count(b"G06.2") >= 4


def test_kernels_only_for_large_inputs(tmp_path, monkeypatch):
    from nurbspost.core import jit, kernels
    from nurbspost.pipeline import pool
    from nurbspost.pipeline.verify import verify_files

    src = tmp_path / "p.nc"
    src.write_text(_program(n_pass=2, long_n=150))
    asked = []
    real = jit.set_enabled

    def record(on):
        asked.append(bool(on))
        return real(on)

    monkeypatch.setattr(jit, "set_enabled", record)
    before = kernels.ENABLED
    outs = []
    for limit in (src.stat().st_size + 1, src.stat().st_size):   # just above, at the size
        monkeypatch.setattr(pool, "KERNEL_MIN_BYTES", limit)
        out = tmp_path / f"out{limit}.nc"
        fit_path(str(src), str(out), FitOptions(tol=0.005), jobs=1)
        assert verify_files(str(src), str(out), 0.005).ok
        outs.append(out.read_bytes())
    # fit and verify each switch them (off below the limit, on from it) and restore them
    assert asked[0::2] == [False, False, True, True]
    assert asked[1::2] == [before] * 4
    assert kernels.ENABLED == before
    assert outs[0] == outs[1]       # the same bytes either way


def test_windows_of_a_chain_without_corners(tmp_path):
    """A spiral of 1200 blocks (one chain, no join inside a window of 300): its windows are cut
    at their ends (the last one leaves an empty final run), fitted in the workers, the same
    bytes as in one process, and the output keeps both promises."""
    from nurbspost.pipeline.verify import verify_files

    lines = ["%", "G21 G90 G17 G94", "G0 X5 Y0 Z0"]
    for i in range(1, 1201):
        t = 0.01 * i
        r = 5 + 0.3 * t
        lines.append(f"G1 X{r * math.cos(t):.3f} Y{r * math.sin(t):.3f} F1200")
    src = tmp_path / "spiral.nc"
    src.write_text("\n".join(lines + ["M30", "%"]) + "\n")
    outs = []
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}.nc"
        rep = fit_path(str(src), str(out), FitOptions(tol=0.005), window=300, jobs=jobs)
        v = verify_files(str(src), str(out), 0.005)
        assert v.ok and v.max_point_deviation_mm <= 0.005, v
        outs.append(out.read_bytes())
    joins = [r["join"] for r in rep["regions"]]
    assert rep["chains"] == 1 and rep["points_in"] == 1201
    assert "corner" not in joins and rep["nurbs_curves"] >= 4      # a curve per window
    assert outs[0] == outs[1]


def test_a_kernel_module_imported_after_the_build_is_compiled(tmp_path, monkeypatch):
    """jit.build() compiles placeholders made after the first build too (gcode.run_scan is
    imported by the first streamed read, which may come after a fit: its first call found no
    compiled kernel, a TypeError)."""
    import importlib
    import sys

    import numpy as np
    import pytest

    from nurbspost.core import jit

    if not jit.AVAILABLE:
        pytest.skip("numba not installed")
    jit.build()                                     # everything registered so far
    (tmp_path / "nurbspost_late_kernels.py").write_text(
        "from nurbspost.core.jit import jit\n\n\n@jit\ndef twice(x):\n    return 2.0 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("nurbspost_late_kernels")
    try:
        assert mod.twice(np.float64(1.5)) == 3.0
        assert type(mod.twice).__name__ == "CPUDispatcher"    # compiled, put in place
    finally:
        del sys.modules[mod.__name__]


def test_analyze_uses_the_kernels_only_for_large_inputs(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from nurbspost.cli.main import cli
    from nurbspost.core import jit
    from nurbspost.pipeline import pool

    src = tmp_path / "p.nc"
    src.write_text(_program(n_pass=1, n=60, long_pass=5))
    asked = []
    real = jit.set_enabled
    monkeypatch.setattr(jit, "set_enabled", lambda on: asked.append(bool(on)) or real(on))
    outs = []
    for limit in (src.stat().st_size + 1, src.stat().st_size):
        monkeypatch.setattr(pool, "KERNEL_MIN_BYTES", limit)
        r = CliRunner().invoke(cli, ["analyze", str(src), "--json", "-q"])
        assert r.exit_code == 0, r.output
        outs.append(r.output)
    assert asked[0::2] == [False, True]         # off below the limit, on from it
    assert outs[0] == outs[1]                   # the same figures either way
