"""verify on two processes (pipeline.verify with jobs=2, pipeline.beside): the original read
in a forked child while this process reads the fitted program, the sweep's two checks one in
each. The result must be the one-process result in every field, the errors the same
``file:line`` with the same precedence (the original's first), and a child that cannot hand
its result back must not change the outcome."""

from __future__ import annotations

import math
import os

import pytest

from nurbspost.core.errors import InputError
from nurbspost.gcode.reader import read_program
from nurbspost.pipeline import beside as _beside
from nurbspost.pipeline.fit import fit_program
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.verify import verify_files, verify_texts

pytestmark = pytest.mark.skipif(not _beside.can_fork(), reason="needs os.fork")

TOL = 0.005


def _raster(n_pass=3, n=150):
    lines = ["G21 G90 G94 G17", "G00 X0 Y0 Z5"]
    for j in range(n_pass):
        for i in range(n):
            x = 0.05 * i
            z = 1.2 * math.sin(x / 1.3 + j) + 0.4 * abs(math.sin(x / 2.3))
            if i == 0:
                lines += ["G00 Z5", f"G00 X{x:.3f} Y{0.5 * j:.3f}", f"G01 Z{z:.3f} F1200"]
            else:
                lines.append(f"X{x:.3f} Z{z:.3f}")
        lines.append(f"(pass {j})")
    return "\n".join(lines + ["M30"]) + "\n"


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    text = _raster()
    fitted = fit_program(read_program(text, "o.nc"), FitOptions(tol=TOL)).text
    assert "G06.2" in fitted
    d = tmp_path_factory.mktemp("two")
    o, f = d / "o.nc", d / "f.nc"
    o.write_text(text)
    f.write_text(fitted)
    return text, fitted, str(o), str(f)


def _fields(v):
    d = v.as_dict()
    for k in ("max_point_deviation_mm", "max_path_deviation_mm", "max_angle_deviation_deg"):
        d[k] = float(d[k]).hex()          # the very floats
    return d


@pytest.mark.parametrize("tol", [TOL, 0.0015])   # a passing and a failing verdict
def test_two_processes_give_the_one_process_result(pair, tol, monkeypatch):
    import nurbspost.pipeline.verify as pv

    text, fitted, o, f = pair
    one = verify_files(o, f, tol, jobs=1)
    started, threads = [], []
    monkeypatch.setattr(pv, "beside", lambda fn: started.append(fn) or _beside.beside(fn))
    monkeypatch.setattr(pv, "in_thread", lambda fn: threads.append(fn) or _beside.in_thread(fn))
    two = verify_files(o, f, tol, jobs=2)
    assert len(started) == 1          # the original's read in a forked process
    assert len(threads) == 1          # the sweep's check (b) in a thread
    assert _fields(two) == _fields(one)
    assert one.ok == (tol == TOL)
    assert one.nurbs_curves > 0 and one.points_checked > 400
    assert _fields(verify_texts(text, fitted, tol, "o.nc", "f.nc", jobs=2)) == _fields(one)


def test_a_missing_line_and_a_different_program_in_two_processes(pair):
    text, fitted, o, f = pair
    cut = fitted.replace("(pass 1)\n", "")
    other = fitted.replace("G01 Z", "G01 Y0.3 Z", 1)
    for fit in (cut, other):
        one = verify_texts(text, fit, TOL, jobs=1)
        two = verify_texts(text, fit, TOL, jobs=2)
        assert _fields(two) == _fields(one)
        assert not one.ok


def _bad(text, line_no, word="Q"):
    lines = text.splitlines(keepends=True)
    lines[line_no - 1] = lines[line_no - 1].rstrip("\n") + f" {word}\n"
    return "".join(lines)


def _error(fn):
    with pytest.raises(InputError) as e:
        fn()
    return str(e.value)


def test_errors_are_the_one_process_errors(pair, tmp_path):
    text, fitted, o, f = pair
    bo, bf = tmp_path / "bo.nc", tmp_path / "bf.nc"
    bo.write_text(_bad(text, 40))
    bf.write_text(_bad(fitted, 12))
    for orig, fit, where in ((bo, f, f"{bo}:40:"), (o, bf, f"{bf}:12:"), (bo, bf, f"{bo}:40:")):
        msg1 = _error(lambda: verify_files(str(orig), str(fit), TOL, jobs=1))
        msg2 = _error(lambda: verify_files(str(orig), str(fit), TOL, jobs=2))
        assert msg2 == msg1 and msg1.startswith(where)
    missing = str(tmp_path / "none.nc")
    with pytest.raises(InputError) as e1:
        verify_files(missing, f, TOL, jobs=1)
    with pytest.raises(InputError) as e2:
        verify_files(missing, f, TOL, jobs=2)
    assert str(e1.value) == str(e2.value)


def test_a_rotary_original_is_read_whole_in_two_processes():
    lines = ["G21 G90 G94", "G00 X0 Y0 Z1 A0", "G01 Z0 F500"]
    lines += [f"X{0.1 * i:.3f} A{0.5 * i:.3f}" for i in range(1, 80)]
    text = "\n".join(lines + ["M30"]) + "\n"
    one = verify_texts(text, text, TOL, jobs=1)
    two = verify_texts(text, text, TOL, jobs=2)
    assert one.method == "rotary" and _fields(two) == _fields(one)


def test_beside_hands_back_results_and_exceptions():
    parent = os.getpid()
    assert _beside.beside(lambda: (os.getpid() != parent, [1.5, "x"]))() == (True, [1.5, "x"])

    def fails():
        raise InputError("p.nc", 7, "bad word")

    with pytest.raises(InputError, match="^p.nc:7: bad word$"):
        _beside.beside(fails)()


def test_beside_falls_back_to_the_call_here():
    parent = os.getpid()

    def dies_there():                 # the child dies without a word: computed here
        if os.getpid() != parent:
            os._exit(3)
        return "here"

    class Unpicklable(Exception):
        def __reduce__(self):
            raise TypeError("no")

    def unpicklable():                # an outcome that cannot travel: computed here
        if os.getpid() != parent:
            raise Unpicklable()
        return "here too"

    assert _beside.beside(dies_there)() == "here"
    assert _beside.beside(unpicklable)() == "here too"


def test_cancel_stops_the_child():
    import time

    wait = _beside.beside(lambda: time.sleep(30) or "late")
    t = time.perf_counter()
    wait.cancel()
    assert time.perf_counter() - t < 5
    wait.cancel()                     # twice: nothing
    with pytest.raises(RuntimeError):
        wait()


def test_beside_hands_large_arrays_back_out_of_band():
    """The arrays of the outcome travel out of band: the same bits (a sign of zero, nan),
    writeable, a non-contiguous view too; and a sampled path's constant arrays come back."""
    import numpy as np

    from nurbspost.core.sampled import SampledPath

    rng = np.random.default_rng(2)
    a = rng.normal(size=(50_000, 3))
    a[7] = [-0.0, np.nan, np.inf]
    n = 60_000
    path = SampledPath(rng.normal(size=(n, 3)), np.ones(n - 1, dtype=bool), np.zeros(n - 1),
                       np.full(n - 1, -1, dtype=np.int64), np.zeros(n - 1),
                       np.r_[np.ones(n - 2), -0.0], np.ones(n, dtype=bool), [])
    path.cum_length
    got_a, got_view, got_path = _beside.beside(lambda: (a, a[::2, 1], path))()
    assert got_a.tobytes() == a.tobytes() and got_a.flags.writeable
    assert got_view.tobytes() == a[::2, 1].tobytes()
    for name in ("verts", "valid", "sag", "owner", "u0", "u1", "node", "cum_length"):
        x, y = getattr(path, name), getattr(got_path, name)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name


def test_sampled_path_pickles_its_constant_arrays_small():
    import pickle

    import numpy as np

    from nurbspost.core.sampled import SampledPath

    n = 100_000
    z = np.zeros(n - 1)
    path = SampledPath(np.zeros((n, 3)), np.ones(n - 1, dtype=bool), z, np.full(n - 1, -1),
                       z, np.ones(n - 1), np.ones(n, dtype=bool), [])
    data = pickle.dumps(path, protocol=5)
    assert len(data) < 3 * 8 * n + 10_000                 # the vertices, little else
    back = pickle.loads(data)
    for name in ("valid", "sag", "owner", "u0", "u1", "node"):
        x, y = getattr(path, name), getattr(back, name)
        assert x.dtype == y.dtype and np.array_equal(x, y) and y.flags.writeable, name
    mixed = SampledPath(np.zeros((3, 3)), np.ones(2, dtype=bool), np.array([0.0, -0.0]),
                        np.full(2, -1), np.array([np.nan, np.nan]), np.ones(2),
                        np.ones(3, dtype=bool), [])
    back = pickle.loads(pickle.dumps(mixed))
    assert back.sag.tobytes() == mixed.sag.tobytes()       # 0.0 and -0.0: not one value
    assert back.u0.tobytes() == mixed.u0.tobytes()


def test_sweep_in_two_threads_is_the_sweep_in_one(pair):
    """sweep_check with (b) in a thread and its vertices measured in two halves: every
    figure the one-thread sweep's; vertex_nearest in parts is the whole."""
    import numpy as np

    from nurbspost.core import sweep
    from nurbspost.gcode.reader import read_items
    from nurbspost.gcode.verify import summarize

    text, fitted, o, f = pair
    so = summarize(read_items([text], "o.nc", curves=True)).path
    sf = summarize(read_items([fitted], "f.nc", curves=True)).path
    for lim in ((0.005, 0.015), (0.0015, 0.004)):           # passing and failing
        one = sweep.sweep_check(so, sf, *lim)
        two = sweep.sweep_check(so, sf, *lim, beside=_beside.in_thread)
        assert two == one
    ia, ib = sweep.anchors(so, sf)
    whole = sweep.vertex_nearest(sf, so, sf.cum_length, so.cum_length, ib, ia)
    h = len(sf) // 3
    parts = [sweep.vertex_nearest(sf, so, sf.cum_length, so.cum_length, ib, ia, lo, hi)
             for lo, hi in ((0, h), (h, len(sf)))]
    for k in range(2):
        assert np.concatenate([p[k] for p in parts]).tobytes() == whole[k].tobytes()
