"""The kernels' first compilation off the user's first large run (nurbspost.pipeline.warm)."""

import os

import pytest

from nurbspost.core import jit
from nurbspost.pipeline import pool, warm

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba not installed")


@pytest.fixture
def cold(tmp_path, monkeypatch):
    """An empty cache directory, the policy on, and the background start recorded only."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv(warm.WARM_ENV, "1")
    started = []
    monkeypatch.setattr(warm, "warm_in_background", lambda: started.append(1) or True)
    return started


def test_cold_cache_keeps_mid_size_inputs_on_numpy_and_compiles_in_background(cold):
    assert not warm.is_warm()
    assert not pool.kernels_wanted(pool.KERNEL_MIN_BYTES - 1) and not cold  # small: numpy
    assert not pool.kernels_wanted(pool.KERNEL_MIN_BYTES)                  # cold: numpy ...
    assert cold                                                            # ... and compile
    assert pool.kernels_wanted(warm.COLD_KERNEL_MIN_BYTES)                 # large: pays


def test_marker_makes_the_cache_warm_until_a_source_changes(cold, monkeypatch, tmp_path):
    warm._mark_warm()
    assert warm.is_warm()
    assert pool.kernels_wanted(pool.KERNEL_MIN_BYTES)
    assert not pool.kernels_wanted(pool.KERNEL_MIN_BYTES - 1)
    src = tmp_path / "kernels_new.py"          # a changed source tree: another key
    src.write_text("x = 1\n")
    monkeypatch.setattr(warm, "_sources", lambda: [src])
    assert not warm.is_warm()


def test_policy_off_takes_the_cache_as_warm(cold, monkeypatch):
    monkeypatch.setenv(warm.WARM_ENV, "0")
    assert not warm.is_warm()
    assert pool.kernels_wanted(pool.KERNEL_MIN_BYTES) and not cold


def test_background_start_is_once_per_lock(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv(warm.WARM_ENV, "1")
    calls = []

    class FakeProc:
        pid = 4242

    monkeypatch.setattr(warm.subprocess, "Popen", lambda *a, **k: calls.append(a[0]) or FakeProc())
    assert warm.warm_in_background()
    assert calls and calls[0][1:3] == ["-m", "nurbspost.pipeline.warm"]
    assert warm._lock_path().read_text() == "4242"
    assert not warm.warm_in_background() and len(calls) == 1     # the lock holds
    old = warm._lock_path().stat().st_mtime - warm.LOCK_STALE_S - 1
    os.utime(warm._lock_path(), (old, old))
    assert warm.warm_in_background() and len(calls) == 2         # a stale lock is taken over
    monkeypatch.setenv(warm.WARM_ENV, "0")
    assert not warm.warm_in_background()


def test_warm_compiles_and_marks(tmp_path, monkeypatch):
    """The workload runs fit, verify and analyze with the kernels on (cached by the suite's
    other kernel tests, so a load, not a compilation) and leaves the cache warm."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv(warm.WARM_ENV, "1")
    from click.testing import CliRunner

    from nurbspost.cli.main import cli

    was = jit.ENABLED
    assert not warm.is_warm()
    res = CliRunner().invoke(cli, ["warm"])
    assert res.exit_code == 0, res.output
    assert "kernels compiled and cached in" in res.output
    assert warm.is_warm() and jit.ENABLED == was and not pool.FORCE_KERNELS


def test_warm_command_unwritable_cache_is_one_line_error(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from nurbspost.cli.main import cli

    ro = tmp_path / "ro"
    ro.write_text("a file where the cache directory should be\n")
    monkeypatch.setenv("XDG_CACHE_HOME", str(ro))
    monkeypatch.setattr(warm, "_workload", lambda: "G21 G90\nG0 X0 Y0 Z5\nM30\n")
    res = CliRunner().invoke(cli, ["warm"])
    assert res.exit_code == 1
    assert "cannot write" in res.output and "Traceback" not in res.output


def test_warm_without_numba_is_no_failure(monkeypatch, tmp_path):
    """The README's set-up command runs ``nurbspost warm`` before the fit: without numba it
    says so and exits 0, so the command goes on."""
    from click.testing import CliRunner

    from nurbspost.cli.main import cli

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(jit, "AVAILABLE", False)
    res = CliRunner().invoke(cli, ["warm"])
    assert res.exit_code == 0 and "nothing to compile" in res.output
    assert not warm.marker_path().exists()
