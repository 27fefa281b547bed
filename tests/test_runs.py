"""The run reader (gcode/runs.py) against the line path: the same blocks, chains, errors, bytes."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from nurbspost.core.errors import InputError
from nurbspost.gcode.interpreter import split_lines
from nurbspost.gcode.reader import (file_chunks, read_blocks, read_items, read_program,
                                    stream_items)
from nurbspost.gcode import runs
from nurbspost.gcode.runs import MoveRun, expand

CORPUS = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpus"

_STATE = ("units", "distance", "arc_distance", "plane", "motion", "feed_mode", "feed",
          "cutter_comp", "tool_length", "coord_system")


def _diff(a, b):
    """The first field in which blocks ``a`` and ``b`` differ, or None."""
    for f in ("index", "line_no", "text", "comments", "motion", "fittable", "f_word"):
        if getattr(a, f) != getattr(b, f):
            return f
    if a.words != b.words:
        return "words"
    for f in ("start", "end"):
        if not np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True):
            return f
    for f in _STATE:
        if getattr(a.state, f) != getattr(b.state, f):
            return "state." + f
    if not np.array_equal(a.state.position, b.state.position, equal_nan=True):
        return "state.position"
    ea, eb = a.element, b.element
    if type(ea) is not type(eb):
        return "element"
    if ea is not None and type(ea).__name__ == "Line":
        if not (np.array_equal(ea.start, eb.start) and np.array_equal(ea.end, eb.end)):
            return "element"
    return None


def _read(gen):
    """The blocks a reader generator yields and its error message (None if none)."""
    got = []
    try:
        for b in gen:
            got.append(b)
    except InputError as exc:
        return got, str(exc)
    return got, None


def _both(text, chunk_sizes=(None, 7, 64)):
    """The line path's blocks (or error) and, per chunking, the run reader's."""
    run = _read
    ref = run(read_blocks(split_lines(text), "t.nc"))
    outs = []
    for size, min_run in [(c, r) for c in chunk_sizes for r in (1, 3, runs.MIN_RUN)]:
        if size is None:
            chunks = [text]
        else:       # cut after line ends, about every `size` lines
            lines = split_lines(text)
            chunks = ["".join(lines[i:i + size]) for i in range(0, len(lines), size)]
        items = []
        saved, runs.MIN_RUN = runs.MIN_RUN, min_run   # short runs too: the generated ones are
        try:
            got = run(expand(_record(read_items(chunks, "t.nc"), items)))
        finally:
            runs.MIN_RUN = saved
        outs.append((got, items))
    return ref, outs


def _record(gen, into):
    for item in gen:
        into.append(item)
        yield item


def _assert_same(text, chunk_sizes=(None, 7, 64)):
    (ref, ref_err), outs = _both(text, chunk_sizes)
    n_runs = 0
    for (got, err), items in outs:
        assert err == ref_err
        assert len(got) == len(ref)
        for a, b in zip(ref, got):
            d = _diff(a, b)
            assert d is None, (a.line_no, d, a.text)
        n_runs = max(n_runs, sum(1 for i in items if type(i) is MoveRun))
    return ref, ref_err, n_runs


def _num(rng, lo=-50.0, hi=50.0):
    v = rng.uniform(lo, hi)
    d = rng.choice([0, 1, 3, 4])
    s = f"{v:.{d}f}"
    r = rng.random()
    if d and r < 0.1:
        s = s.rstrip("0")                       # "1." and "1.5"
    elif d and r < 0.2 and abs(v) < 1:
        s = s.replace("0.", ".", 1)             # ".5", "-.5"
    elif r < 0.25 and v > 0:
        s = "+" + s
    return s


def _program(rng, n=300, errors=False) -> str:
    """A random program mixing every modal feature the run reader must respect."""
    out = ["G21 G90 G17 G94\n", "G0 X0 Y0 Z5\n"]
    nno = 10
    for _ in range(n):
        r = rng.random()
        sep = rng.choice([" ", "", "  ", "\t"])
        if r < 0.55:                               # a plain move
            words = []
            if rng.random() < 0.2:
                words.append(f"N{nno}")
                nno += 10
            if rng.random() < 0.2:
                words.append(rng.choice(["G1", "G01", "g1", "G001"]))
            axes = [a for a in "XYZ" if rng.random() < 0.6] or ["X"]
            if rng.random() < 0.1:
                rng.shuffle(axes)
            words += [f"{a if rng.random() < 0.8 else a.lower()}{rng.choice(['', ' '])}"
                      f"{_num(rng)}" for a in axes]
            if rng.random() < 0.15:
                words.append(f"F{rng.choice(['500', '800', '800.', '1200.5'])}")
            line = sep.join(words)
            if rng.random() < 0.05:
                line = "  " + line + " "
            out.append(line + rng.choice(["\n"] * 9 + ["\r\n"]))
        else:
            out.append(rng.choice([
                "G91\n", "G90\n", "G20\n", "G21\n", "G93\n", "G94\n", "G0 Z5\n", "G1\n",
                "F600\n", "G1 F700\n", "(a comment)\n", "X1 Y2 (comment in a run)\n",
                "X1 ; tail\n", "G1 X1 A10\n", "X2 B5 C1\n", "G0 X0 Y0\nG2 X2 Y0 I1 J0\nG1\n",
                "G0 X0 Y0\nG3 X2 Y0 R1\nG1\n", "G41 D1\n", "G40\n", "G68 X0 Y0 R10\n", "G69\n",
                "G54\n", "G55\n", "G1 X1 Y1 Z1\n", "M3 S1000\n", "G92 X0\n", "G92.1\n",
                "G81 X1 Y1 Z-1 R1\n", "G80\n", "G28\n", "G0 X0 Y0 Z0\n", "\n", "   \n",
                "X1 X2\n" if errors else "X1\n", "F-5 X1\n" if errors else "F5 X1\n",
                "X1.2.3\n" if errors else "X1.2\n", "G1 X1e5\n" if errors else "G1 X15\n",
                "X" + "9" * 400 + "\n" if errors else "X9\n",
                "N5 G1 X1 Y2 Z3 F100\n", "n5g1x1y2z3f100\n", "G1X1Y2Z3\n",
                "/G1 X3\n", "G43 H1 Z10\n", "G49\n",
            ]))
    out.append("M30\n")
    return "".join(out)


def test_generated_programs_give_the_line_paths_blocks():
    rng = random.Random(91)
    total_runs = valid = 0
    for _ in range(12):
        ref, err, n_runs = _assert_same(_program(rng))
        valid += err is None
        total_runs += n_runs
    assert valid >= 8
    assert total_runs > 50          # the run path was taken, not only the line path


def test_errors_inside_runs_are_reported_at_their_line():
    rng = random.Random(5)
    seen = set()
    for _ in range(40):
        text = _program(rng, 120, errors=True)
        ref, err, _ = _assert_same(text, (None, 5))
        if err is not None:
            seen.add(err.split(": ", 1)[1].split(" in ")[0])
    assert len(seen) >= 3, seen
    # an error in the middle of a long run: the blocks before it, then the error at its line
    lines = ["G90 G1 X0 Y0 Z0 F100\n"] + [f"X{i}.5 Y{i}\n" for i in range(1, 50)]
    lines[30] = "X3 F-200\n"
    ref, err, n_runs = _assert_same("".join(lines))
    assert err == "t.nc:31: negative feed" and len(ref) == 30 and n_runs >= 1
    lines[30] = "X3 X4\n"
    ref, err, _ = _assert_same("".join(lines))
    assert err == "t.nc:31: repeated X word" and len(ref) == 30


def test_modal_features_in_runs(monkeypatch):
    monkeypatch.setattr(runs, "MIN_RUN", 3)
    # G91, G20 and feed changes inside runs: positions as the line path computes them
    # (the G0 line anchors X Y Z: G91 moves from a stated point, gcode/flow.py)
    text = ("G20 G90 G0 X0 Y0 Z0\nG91 G1 X0 Y0 F10\n" + "X.1 Y-.05 Z.001\n" * 20
            + "F20\n" + "X.1\n" * 5 + "X.1 F30\nX.1\nX.1 F30\nG90\n"
            + "X1 Y1\nX2\nY3 Z4\n")
    ref, err, n_runs = _assert_same(text)
    assert err is None and n_runs >= 3
    got = [i for i in read_items([text], "t.nc") if type(i) is MoveRun]
    # one feed per run; the F30 line in a 30-feed run does not cut it
    assert [(r.line_no, len(r), r.feed) for r in got] == [
        (3, 20, 254.0), (24, 5, 508.0), (29, 3, 762.0), (33, 3, 762.0)]
    # the running sum of G91 is sequential, as the line path adds: 20 x 0.1 inch
    x = 0.0
    for _ in range(20):
        x = x + 0.1 * 25.4
    assert got[0].ends[-1, 0] == x and abs(x - 50.8) < 1e-9
    assert got[3].ends.tolist()[-1][:3] == [2 * 25.4, 3 * 25.4, 4 * 25.4]


def test_runs_give_the_same_chains_and_bytes(monkeypatch):
    monkeypatch.setattr(runs, "MIN_RUN", 2)
    rng = random.Random(3)
    text = _program(rng, 900)
    prog = read_program(text, "t.nc")
    ref_items = list(stream_items(iter(prog.blocks), window=37))
    got_items = list(stream_items(read_items([text], "t.nc"), window=37))
    assert len(ref_items) == len(got_items)
    n_chains = 0
    for a, b in zip(ref_items, got_items):
        assert type(a).__name__ == type(b).__name__
        if type(a).__name__ == "ChainRun":
            n_chains += 1
            assert (a.first, a.last, a.feed) == (b.first, b.last, b.feed)
            assert [x.text for x in a.blocks] == [x.text for x in b.blocks]
            assert np.array_equal(a.points(), b.points())
            assert [x.line_no for x in a.blocks] == [x.line_no for x in b.blocks]
            assert (a.before is None) == (b.before is None)
            if a.before is not None:
                assert a.before.text == b.before.text
        else:
            assert _diff(a, b) is None
    assert n_chains >= 5
    # passthrough: the texts of the items are the program, byte for byte
    out = []
    for item in stream_items(read_items([text], "t.nc"), window=37):
        if type(item).__name__ == "ChainRun":
            out += [x.text for x in item.blocks]
        else:
            out.append(item.text)
    assert "".join(out) == text


def test_classic_mac_and_unterminated_last_line():
    for text in ("G1 X1 Y1 F100\rX2\rX3\rX4\r", "G1 X1 Y1 F100\nX2\nX3\nX4",
                 "G1 X1 Y1 F100\r\nX2\r\nX3\r\nX4\r\n", "\ufeffG1 X1 F1\nX2\nX3\n"):
        _assert_same(text)


def test_file_chunks_join_to_the_file(tmp_path):
    text = "".join(f"G1 X{i} Y{i % 7}\n" for i in range(2000)) + "M30"
    p = tmp_path / "a.nc"
    p.write_bytes(text.encode())
    chunks = list(file_chunks(p, chunk=1000))
    assert len(chunks) > 10 and "".join(chunks) == text
    assert all(c.endswith("\n") for c in chunks[:-1])
    got = list(expand(read_items(file_chunks(p, chunk=1000), str(p))))
    ref = list(read_blocks(split_lines(text), str(p)))
    assert len(got) == len(ref) and all(_diff(a, b) is None for a, b in zip(ref, got))


@pytest.mark.skipif(not CORPUS.is_dir(), reason="corpus absent")
def test_corpus_blocks_and_chains_are_the_line_paths():
    names = ["camotics__flower_mold.nc", "linuxcnc__51MeanderAve.ngc"]
    in_runs = 0
    for name in names:
        p = CORPUS / name
        assert p.is_file(), p
        ref = list(read_blocks(split_lines(p.read_bytes().decode("utf-8", "surrogateescape")),
                                str(p)))
        items = list(read_items(file_chunks(p, chunk=1 << 16), str(p)))
        in_runs += sum(len(i) for i in items if type(i) is MoveRun)
        got = list(expand(items))
        assert len(got) == len(ref)
        for a, b in zip(ref, got):
            assert _diff(a, b) is None, (name, a.line_no)
        ra = list(stream_items(iter(ref)))
        rb = list(stream_items(read_items(file_chunks(p, chunk=1 << 16), str(p))))
        assert [(type(x).__name__, getattr(x, "first", None)) for x in ra] == \
               [(type(x).__name__, getattr(x, "first", None)) for x in rb]
        for a, b in zip(ra, rb):
            if type(a).__name__ == "ChainRun":
                assert np.array_equal(a.points(), b.points())
                assert [x.text for x in a.blocks] == [x.text for x in b.blocks]
    assert in_runs > 16000          # flower_mold is nearly all runs


def test_verify_summary_of_runs_is_the_line_paths(monkeypatch):
    from nurbspost.gcode.verify import summarize

    monkeypatch.setattr(runs, "MIN_RUN", 2)
    rng = random.Random(17)
    n_runs = 0
    for _ in range(4):
        text = _program(rng, 400)
        try:
            a = summarize(read_blocks(split_lines(text), "t.nc"), keep_texts=True)
        except InputError:
            continue
        items = list(read_items([text], "t.nc"))
        n_runs += sum(1 for i in items if type(i) is MoveRun)
        b = summarize(iter(items), keep_texts=True)
        for f in ("verts", "valid", "sag", "owner", "u0", "u1", "node"):
            assert np.array_equal(getattr(a.path, f), getattr(b.path, f)), f
        assert (a.plain, a.texts, a.n_curves, a.rotary, a.blocks) == \
               (b.plain, b.texts, b.n_curves, b.rotary, b.blocks)
    assert n_runs > 10


def test_span_steps_are_linspaces():
    from nurbspost.core.curve import _span_steps

    rng = np.random.default_rng(1)
    for _ in range(300):
        t = np.unique(np.cumsum(rng.random(rng.integers(2, 30)) * 10 ** rng.uniform(-4, 2)))
        need = rng.integers(1, 400, len(t) - 1)
        ref = np.concatenate([np.linspace(t[i], t[i + 1], need[i] + 1)[:-1]
                              for i in range(len(need))])
        assert np.array_equal(ref, _span_steps(t, need))      # the same floats, not close


def test_g06_2_lines_read_like_the_general_path(monkeypatch):
    """Curve lines with only K X Y Z A B C R N words take the lean path into the curve reader;
    the same blocks, words, curves and errors as through the general (careful) path."""
    from nurbspost.gcode import interpreter

    body = ("G90 G0 X0 Y0 Z0\nG06.2 P4 K0. X0. Y0. Z0. F1500.\nK0. X1. Y.5\nk0 x2.5 y1 r0.8\n"
            "N10 K0 X 4 Y 1.5 Z-.1\nK1.5X5Y2\nK3 X6 Y2.2 A5\nK3\nK3\nK3\nK3\nG01 X7 Y2\n")
    variants = [body, body.replace("K1.5X5Y2", "K1.5 X5 Y2 (c)"),
                body.replace("K3 X6", "K3 K4 X6"), body.replace("K1.5X5Y2", "K1.5 X5 R-1"),
                body.replace("K1.5X5Y2", "K0.5 X5"), body.replace("K3\nK3\nK3\nK3\n", "K3\nK3\n"),
                body.replace("k0 x2.5", "k0 g1 x2.5"), body.replace("N10 K0", "N10")]

    def read(text):
        got = []
        try:
            for b in read_blocks(split_lines(text), "c.nc"):
                got.append(b)
        except InputError as exc:
            return got, str(exc)
        return got, None

    errors = 0
    for text in variants:
        fast = read(text)
        monkeypatch.setattr(interpreter, "_CURVE_PARAMS", frozenset())   # all: general path
        slow = read(text)
        monkeypatch.undo()
        assert fast[1] == slow[1]
        errors += fast[1] is not None
        assert len(fast[0]) == len(slow[0])
        for a, b in zip(slow[0], fast[0]):
            assert _diff(a, b) is None, (a.line_no, _diff(a, b))
            if a.element is not None and hasattr(a.element, "knots"):
                assert np.array_equal(a.element.knots, b.element.knots)
                assert np.array_equal(a.element.control_points, b.element.control_points)
                assert np.array_equal(a.element.weights, b.element.weights)
    assert errors >= 4          # repeated K, negative weight, knots decreasing, no K, ...


def test_run_regex_needs_no_memory_per_line():
    # the run regexes match a long run without a backtracking stack per line (a 10^5-line
    # run took 237 MiB in the matcher), and find the same runs as the plain repetition
    import re
    import sys
    import tracemalloc

    from nurbspost.gcode.curve_runs import BODY_RUN
    from nurbspost.gcode.runs import PLAIN_RUN, _PLAIN_LINES

    text = "G1 X0 Y0 F100\n" + "".join(f"X{i * 0.05:.3f} Y{(i % 7) * 0.01:.3f}\n"
                                       for i in range(20000)) + "M30\n"
    plain = re.compile(_PLAIN_LINES, re.MULTILINE)
    assert [m.span() for m in PLAIN_RUN.finditer(text)] == [m.span() for m in
                                                             plain.finditer(text)]
    if sys.version_info >= (3, 11):
        for pat in (PLAIN_RUN, BODY_RUN):
            tracemalloc.start()
            spans = [m.span() for m in pat.finditer(text)]
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            assert spans and peak < 1 << 20, peak
