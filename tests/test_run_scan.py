"""The compiled search for plain lines (gcode/run_scan.py) against the regular expression it
replaces (runs.PLAIN_RUN) and numpy's number parsing: the same lines, words and floats, and
the same items from the run reader."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from nurbspost.core import jit as _jit
from nurbspost.gcode import run_scan, runs
from nurbspost.gcode.reader import read_items
from nurbspost.gcode.runs import MoveRun
from test_runs import _assert_same, _program

pytestmark = pytest.mark.skipif(not _jit.ENABLED, reason="numba not installed or switched off")

_FRAGMENTS = ["X", "x", "Y", "Z", "z", "F", "N", "n", "G", "g", "G1", "G01", "G001", "G0", "G10",
              "G 1", "G0 1", "A", "M", "K", "E", " ", "  ", "\t", "+", "-", ".", "1", "0", "5.",
              ".5", "12.345", "-0", "+7", "1.2.3", "007", "(c)", ";", "\r", "=", "\x00", "é",
              "123456789012", "9" * 17, "1." + "0" * 25, "0." + "1" * 18]


def _line(rng):
    r = rng.random()
    if r < 0.5:                    # mostly plain-looking: [N] [G1] words
        parts = []
        if rng.random() < 0.3:
            parts.append(rng.choice(["N10", "n 5", "N", "N1.5", "N 0012"]))
        if rng.random() < 0.3:
            parts.append(rng.choice(["G1", "G01", "g001", "G 01", "G0", "G10", "G1.5"]))
        for _ in range(rng.randint(0, 4)):
            parts.append(rng.choice("XYZFxyzf") + rng.choice(["", " ", "\t"])
                         + rng.choice(["1", "-2.5", "+.25", "3.", "-.0", "0", "10.125", "-",
                                       ".", "1.2.3", "4e5", "123456.7890123"]))
        return rng.choice(["", " ", "\t"]).join(parts) + rng.choice(["", " ", "\t "])
    return "".join(rng.choice(_FRAGMENTS) for _ in range(rng.randint(0, 7)))


def _text(rng, n, long_numbers=False):
    frags = _FRAGMENTS if long_numbers else [f for f in _FRAGMENTS if len(f) < 12]
    lines = []
    for _ in range(n):
        line = _line(rng) if rng.random() < 0.8 else "".join(
            rng.choice(frags) for _ in range(rng.randint(0, 6)))
        if not long_numbers:
            line = line.replace("123456.7890123", "1.25")
        lines.append(line + rng.choice(["\n"] * 6 + ["\r\n", "\r\r\n"]))
    text = "".join(lines)
    return text[:-1] if rng.random() < 0.3 else text   # sometimes no final line end


def _regex_lines(text):
    """Per line (with its terminator): plain or not by PLAIN_RUN, and numpy's numbers."""
    parts = text.split("\n")
    lines = [p + "\n" for p in parts[:-1]] + ([parts[-1]] if parts[-1] else [])
    out = []
    for ln in lines:
        if runs.PLAIN_RUN.fullmatch(ln):
            data = ln.encode("ascii")
            out.append(list(np.fromstring(data.translate(runs._BLANK), sep=" ")))
        else:
            out.append(None)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_scan_finds_the_regex_lines_and_numpys_numbers(seed):
    rng = random.Random(seed)
    checked = plain = 0
    for _ in range(40):
        text = _text(rng, 60)
        data = text.encode("utf-8", "surrogateescape")
        got = run_scan.scan(data)
        want = _regex_lines(text)
        if got is None:               # fragments put together into a number of many digits
            assert _long_plain(want, text)
            continue
        ls, pl, ws, code, value = got
        assert len(pl) == len(want) and ls[-1] == len(data)
        lines = [data[ls[k]:ls[k + 1]].decode("utf-8", "surrogateescape")
                 for k in range(len(pl))]
        assert "".join(lines) == text
        for k, w in enumerate(want):
            assert bool(pl[k]) == (w is not None), repr(lines[k])
            if w is not None:
                v = value[ws[k]:ws[k + 1]]
                assert [x.hex() for x in v.tolist()] == [float(x).hex() for x in w]
                assert np.array_equal(np.signbit(v), np.signbit(np.array(w)))   # -0
                letters = [c for c in lines[k].upper() if c in "XYZFGN"]
                assert code[ws[k]:ws[k + 1]].tolist() == ["XYZFGN".index(c) for c in letters]
                plain += 1
            checked += 1
    assert plain > 100 and checked > 1500


def test_long_numbers_are_left_to_the_regex():
    rng = random.Random(7)
    nones = 0
    for _ in range(60):
        text = _text(rng, 40, long_numbers=True)
        got = run_scan.scan(text.encode("utf-8", "surrogateescape"))
        want = _regex_lines(text)
        if got is None:
            nones += 1
            # only where a plain line has a number of more digits than the exact reading
            assert _long_plain(want, text)
            continue
        ls, pl, ws, code, value = got
        for k, w in enumerate(want):
            assert bool(pl[k]) == (w is not None)
            if w is not None:
                assert value[ws[k]:ws[k + 1]].tolist() == w
    assert nones > 0
    assert run_scan.scan(b"X1." + b"0" * 30 + b"\n") is None
    assert run_scan.scan(b"X" + b"9" * 16 + b"\n") is None
    got = run_scan.scan(b"X" + b"9" * 15 + b" Y0." + b"0" * 21 + b"1\n")    # 22 decimals
    assert got is not None and got[4].tolist() == [999999999999999.0, 1e-22]
    assert run_scan.scan(b"X0." + b"0" * 22 + b"1\n") is None                  # 23


def _long_plain(want, text):
    """Whether a plain line has a number of more than 15 significant digits (or more than 22
    after the point): what the scan leaves to the regex."""
    import re

    for w, ln in zip(want, text.split("\n")):
        if w is None:
            continue
        for m in re.findall(r"[0-9.]+", ln):
            if len(m.replace(".", "").lstrip("0")) > 15 or len(m.partition(".")[2]) > 22:
                return True
    return False


def _items(text, monkeypatch, scan):
    monkeypatch.setattr(run_scan, "usable", lambda size: scan)
    return list(read_items([text], "t.nc"))


def _same_items(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert type(x) is type(y)
        assert x.text == y.text and x.line_no == y.line_no
        if type(x) is MoveRun:
            assert x.index == y.index and x.feed == y.feed
            assert np.array_equal(x.ends, y.ends, equal_nan=True)
            assert np.array_equal(x.f_word, y.f_word)
            assert np.array_equal(x.start, y.start, equal_nan=True)
            assert np.array_equal(x.last, y.last, equal_nan=True)


def test_run_reader_with_the_scan_gives_the_line_paths_blocks(monkeypatch):
    monkeypatch.setattr(run_scan, "usable", lambda size: True)
    rng = random.Random(5)
    n_runs = 0
    for _ in range(6):
        for errors in (False, True):
            n_runs += _assert_same(_program(rng, errors=errors), chunk_sizes=(None, 64))[2]
    assert n_runs > 0


def test_the_same_items_with_and_without_the_scan(monkeypatch):
    rng = random.Random(11)
    monkeypatch.setattr(runs, "MIN_RUN", 3)       # the generated runs are short
    texts = [_program(rng, n=600) for _ in range(6)]
    total = 0
    for text in texts:
        a = _items(text, monkeypatch, False)
        b = _items(text, monkeypatch, True)
        _same_items(a, b)
        total += sum(len(x) for x in a if type(x) is MoveRun)
    assert total > 150


def test_the_same_items_on_the_corpus(monkeypatch):
    corpus = Path(__file__).resolve().parents[2] / "shared" / "corpus"
    files = [corpus / n for n in ("camotics__flower_mold.nc", "linuxcnc__51MeanderAve.ngc")]
    files = [f for f in files if f.exists()]
    if not files:
        pytest.skip("corpus not present")
    total = 0
    for f in files:
        text = f.read_bytes().decode("utf-8", "surrogateescape")
        a = _items(text, monkeypatch, False)
        b = _items(text, monkeypatch, True)
        _same_items(a, b)
        total += sum(len(x) for x in a if type(x) is MoveRun)
    assert total > 10000


def test_a_kernel_defined_after_the_build_is_compiled(tmp_path, monkeypatch):
    """A kernel module imported after the first build (gcode.run_scan is imported by the
    reader, possibly after a fit built the others) still gets its dispatchers."""
    import importlib

    _jit.build()
    (tmp_path / "late_kernels_mod.py").write_text(
        "from nurbspost.core.jit import jit\n\n@jit\ndef late(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("late_kernels_mod")
    assert type(mod.late).__name__ == "_Lazy"
    assert mod.late(2) == 3
    assert type(mod.late).__name__ != "_Lazy"       # the module now holds the dispatcher
