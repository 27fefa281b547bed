"""The curve run reader (gcode/curve_runs.py) against the line path: the same blocks, curves,
errors and verify summaries."""

from __future__ import annotations

import random
import re

import numpy as np
import pytest

from nurbspost.core.errors import InputError
from nurbspost.gcode import curve_runs
from nurbspost.gcode.curve_runs import CurveRun
from nurbspost.gcode.interpreter import split_lines
from nurbspost.gcode.reader import read_blocks, read_items
from test_runs import _read
from nurbspost.gcode.runs import expand
from nurbspost.gcode.verify import summarize

from test_runs import _diff, _num


def _curve(rng, errors):
    """One G06.2 curve in the writer's shape and in the shapes a hand or another post writes:
    orders 2..5, omitted coordinates, weights, N words, either case, blanks or none; with
    ``errors`` now and then one of the line path's errors, or a line that stops the run."""
    order = rng.choice([4, 4, 4, 2, 3, 5])
    n = rng.randint(order, order + 12)
    knots = sorted(round(rng.uniform(0, 10), rng.choice([1, 3, 4])) for _ in range(n))
    knots[:order] = [knots[0]] * order if rng.random() < 0.7 else knots[:order]
    close = knots[-1] + rng.choice([0.5, 2.0] + ([0.0] if errors else []))
    sep = rng.choice([" ", "", "  ", "\t"])
    weights = rng.random() < 0.15
    lines = []
    for i in range(n):
        words = []
        if rng.random() < 0.1:
            words.append(f"N{rng.randint(1, 9999)}")
        words.append(f"K{knots[i]}")
        axes = [a for a in "XYZ" if rng.random() < 0.6] or [rng.choice("XYZ")]
        words += [f"{a}{rng.choice(['', ' '])}{_num(rng)}" for a in axes]
        if weights and i and rng.random() < 0.5:
            words.append(f"R{rng.choice(['0.5', '1.', '2.25', '1'])}")
        if rng.random() < 0.1:
            words = [w.lower() for w in words]
        lines.append(sep.join(words))
    p = rng.choice(["", f"P{order} "]) if order == 4 else f"P{order} "
    lines[0] = f"G06.2 {p}" + lines[0] + rng.choice(["", " F1500.", " F800"])
    lines += [f"K{close}"] * order
    if errors and rng.random() < 0.5:
        j = rng.randint(1, len(lines) - 1)
        kind = rng.randrange(9)
        if kind == 0:                                              # a decreasing knot
            j = rng.choice([1, j])          # (the first body line: below the opening's)
            lines[j] = re.sub(r"[Kk][-+.0-9]+", "K-5", lines[j], count=1)
        elif kind == 1:
            lines[j] += " R0"                                      # weight not > 0
        elif kind == 2:
            lines[j] = "X1 Y2"                                     # no knot
        elif kind == 3:
            lines.insert(len(lines) - 1, "K9 X1")                  # point after closing
        elif kind == 4:
            lines[j] += " " + lines[j].split()[-1]                 # repeated letter
        elif kind == 5:
            lines[j] += " A5"                                      # a rotary word
        elif kind == 6:
            lines.insert(j, rng.choice(["(comment)", "", "  "]))  # the run stops here
        elif kind == 7:
            lines = lines[:order - 1] + [f"K{close}"] * order      # too few control points
        else:
            lines[j] += " X" + "9" * 400                           # out of range
    return [ln + rng.choice(["\n"] * 9 + ["\r\n"]) for ln in lines]


def _program(rng, errors=False, curves=12) -> str:
    out = ["%\n", "G21 G90 G17 G94\n", "G0 X0 Y0 Z5\n", "G1 Z0 F1000\n"]
    for _ in range(curves):
        r = rng.random()
        if r < 0.15:
            out.append(rng.choice(["G20\n", "G21\n", "G1 X1 Y1\n", "G1 X2 Y3 Z-1\n", "(c)\n",
                                   "G0 Z5\n", "M3 S100\n", "G1 Z0\n"]))
        out += _curve(rng, errors)
        if rng.random() < 0.3:
            out.append(rng.choice(["G01\n", "G1 X3 Y4\n", "G1\nX5\n",
                                   "K1\n" if errors else "\n"]))
    out.append("M30\n")
    if errors and rng.random() < 0.2:
        out.pop()               # an unterminated curve at the end
        out.pop()
    return "".join(out)




def _same_curves(a, b):
    ea, eb = a.element, b.element
    if ea is None or not hasattr(ea, "knots"):
        return
    assert type(ea) is type(eb)
    for f in ("knots", "control_points", "weights"):
        x, y = getattr(ea, f), getattr(eb, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f
    assert ea.degree == eb.degree and ea.is_rational == eb.is_rational
    ta, tb = ea._tck, eb._tck
    assert np.array_equal(ta[0], tb[0]) and np.array_equal(ta[1], tb[1]) and ta[2] == tb[2]


def _assert_same(text, monkeypatch):
    ref, ref_err = _read(read_blocks(split_lines(text), "c.nc"))
    n_runs = 0
    for size in (None, 5, 40):
        if size is None:
            chunks = [text]
        else:
            lines = split_lines(text)
            chunks = ["".join(lines[i:i + size]) for i in range(0, len(lines), size)]
        for min_body in (1, curve_runs.MIN_BODY):
            monkeypatch.setattr(curve_runs, "MIN_BODY", min_body)
            items = []

            def record(gen):
                for it in gen:
                    items.append(it)
                    yield it

            got, err = _read(expand(record(read_items(chunks, "c.nc", curves=True))))
            assert err == ref_err
            assert len(got) == len(ref)
            for a, b in zip(ref, got):
                d = _diff(a, b)
                assert d is None, (a.line_no, d, a.text)
                _same_curves(a, b)
            n_runs = max(n_runs, sum(1 for i in items if type(i) is CurveRun))
    return ref_err, n_runs


def test_generated_curve_programs_give_the_line_paths_blocks(monkeypatch):
    rng = random.Random(5)
    runs = valid = 0
    for _ in range(10):
        err, n = _assert_same(_program(rng), monkeypatch)
        valid += err is None
        runs += n
    assert valid == 10 and runs > 60


def test_errors_inside_curve_bodies_are_reported_at_their_line(monkeypatch):
    rng = random.Random(8)
    errors = set()
    for _ in range(24):
        err, _ = _assert_same(_program(rng, errors=True, curves=6), monkeypatch)
        if err is not None:
            errors.add(err.split(": ", 1)[1][:30])
    assert len(errors) >= 8          # decreasing knots, weights, no K, after closing, ...
    assert any("knots must be non-decrea" in e for e in errors)


def test_summaries_are_the_line_paths(monkeypatch):
    rng = random.Random(13)
    for _ in range(4):
        text = _program(rng, curves=20)
        a = summarize(read_blocks(split_lines(text), "c.nc"), keep_texts=True)
        items = list(read_items([text], "c.nc", curves=True))
        assert sum(1 for i in items if type(i) is CurveRun) > 10
        b = summarize(iter(items), keep_texts=True)
        for f in ("verts", "valid", "sag", "owner", "u0", "u1", "node"):
            assert np.array_equal(getattr(a.path, f), getattr(b.path, f)), f
        assert (a.plain, a.texts, a.n_curves, a.rotary, a.blocks) == \
               (b.plain, b.texts, b.n_curves, b.rotary, b.blocks)


def test_a_fitted_program_is_read_in_curve_runs(monkeypatch):
    """The fitter's own output (a small raster): every curve body is one run, the blocks and
    the verify figures are the line path's."""
    from nurbspost.gcode.verify import verify_summaries
    from nurbspost.pipeline.fit import fit_program
    from nurbspost.gcode.reader import read_program
    from nurbspost.pipeline.options import FitOptions

    lines = ["G21 G90 G94\n", "G0 X0 Y0 Z5\n", "G1 Z0 F1200\n"]
    for j in range(3):
        xs = np.arange(0, 40, 0.05)
        zs = np.sin(xs / 3 + j) + 0.2 * np.sin(xs * 1.3)
        lines.append(f"G0 X0 Y{j * 0.05:.3f}\nG1 Z{zs[0]:.3f}\n")
        lines += [f"X{x:.3f} Z{z:.3f}\n" for x, z in zip(xs[1:], zs[1:])]
    lines.append("M30\n")
    original = "".join(lines)
    text = fit_program(read_program(original, "o.nc"), FitOptions(tol=0.005)).text
    err, n = _assert_same(text, monkeypatch)
    assert err is None and n == text.count("G06.2")
    so = summarize(read_items([original], "o.nc", curves=True))
    fa = summarize(read_blocks(split_lines(text), "f.nc"), keep_texts=True)
    fb = summarize(read_items([text], "f.nc", curves=True), keep_texts=True)
    assert verify_summaries(so, fa, 0.005) == verify_summaries(so, fb, 0.005)


def test_each_error_of_the_curve_reader_inside_a_body(monkeypatch):
    """Every error the line path raises inside a curve body, placed mid-body (the run reader
    must leave each such body to the line path): the same message at the same line."""
    good = ("G21 G90 G94\nG0 X0 Y0 Z0\nG1 Z-1 F500\n"
            "G06.2 P4 K0. X0. Y0. Z-1. F1500.\nK0. X1. Y.5\nK0 X2.5 Y1\nK1 X4 Y1.5 Z-.1\n"
            "K1.5 X5 Y2\nK2 X6 Y2.2\nK3 X7\nK3\nK3\nK3\nK3\nG01\nG1 X8 Y2\nM30\n")
    cases = [("K2 X6 Y2.2", "K0.5 X6 Y2.2"),            # decreasing, mid-body
             ("K3\nK3\nK3\nK3\n", "K3\nK3\nK2.5\nK3\n"),  # decreasing closing knot
             ("K1.5 X5 Y2", "K1.5 X5 Y2 R0"),             # weight
             ("K1 X4 Y1.5", "X4 Y1.5"),                   # no knot
             ("K3\nK3\nK3\nK3\nG01", "K3\nK3\nK4 X1\nK3\nK3\nG01"),   # point after closing
             ("K0 X2.5", "K0 X2.5 X3"),                   # repeated letter
             ("K3\nK3\nK3\nK3\n", "K3\nK3\n"),            # unterminated at the next G01
             ("K0. X0. Y0. Z-1. F1500.\nK0. X1. Y.5\nK0 X2.5 Y1\nK1 X4 Y1.5 Z-.1\n"
              "K1.5 X5 Y2\nK2 X6 Y2.2\nK3 X7\n", "K0. X0. Y0. Z-1. F1500.\nK0. X1. Y.5\n"),
             ("K3 X7\nK3\nK3\nK3\nK3", "K3 X7\nK0\nK0\nK0\nK0")]         # empty domain
    seen = set()
    base_err, n = _assert_same(good, monkeypatch)
    assert base_err is None and n == 1
    for old, new in cases:
        text = good.replace(old, new, 1)
        assert text != good
        err, _ = _assert_same(text, monkeypatch)
        assert err is not None, new
        seen.add(err)
    assert len(seen) == len(cases)


def test_missing_lines_through_runs_are_the_programs():
    """verify's missing lines from summaries (the runs' lines looked at only when a
    non-motion line of the original could be one of them) equal missing_lines on the whole
    programs, with non-motion lines such as ``F600`` and ``K3`` that do read like run lines."""
    from nurbspost.gcode.reader import read_program
    from nurbspost.gcode.verify import _missing, missing_lines

    rng = random.Random(3)
    checked = 0
    for trial in range(6):
        fitted = _program(rng, curves=15)
        lines = split_lines(fitted)
        extra = ["(kept)\n", "M3 S100\n", "F600\n", "K3\n", "N7 F800\n", "(lost)\n"]
        # the original: the fitted program's lines plus non-motion lines, some of which the
        # fitted program does not have (missing), some it has as a run line's text
        orig = []
        for ln in lines:
            orig.append(ln)
            outside = ln.startswith(("G0 ", "G01", "G1", "G2", "%", "(c)", "M3"))
            if outside and rng.random() < 0.5:          # between curves
                orig.append(rng.choice(extra))
        original = "".join(orig)
        if trial % 2:
            fitted = fitted.replace("K3\n", "K3.\n")
        try:
            po, pf = read_program(original, "o.nc"), read_program(fitted, "f.nc")
        except InputError:
            continue
        so = summarize(read_items([original], "o.nc", curves=True))
        sf = summarize(read_items([fitted], "f.nc", curves=True), keep_texts=True)
        ref = missing_lines(po, pf)
        assert _missing(so.plain, sf.text_items) == ref
        checked += 1
    assert checked >= 4
    # a non-motion line of the original found only as a curve's closing knot line
    curve = ("G06.2 P4 K0. X0. Y0. Z-1. F1500.\nK0. X1. Y.5\nK0 X2.5 Y1\nK1 X4 Y1.5\n"
             "K2 X6 Y2.2\nK3 X7\nK3\nK3\nK3\nK3\nG01\n")
    head = "G21 G90 G94\nG0 X0 Y0 Z0\nG1 Z-1 F500\n"
    fitted = head + curve + "M30\n"
    original = head + "K3\n(lost)\n" + curve + "M30\n"
    so = summarize(read_items([original], "o.nc", curves=True))
    sf = summarize(read_items([fitted], "f.nc", curves=True), keep_texts=True)
    ref = missing_lines(read_program(original, "o.nc"), read_program(fitted, "f.nc"))
    assert ref == [5] and _missing(so.plain, sf.text_items) == ref


def test_opening_blocks_checked_without_their_words():
    """G06.2 opening blocks of only G N P K X Y Z R F words skip building their Words for the
    letter check (nurbs_read._PLAIN_OPENING): the blocks' words are still the line's, and an
    opening with any other word is still refused with the first such letter."""
    from nurbspost.gcode import nurbs_read
    from nurbspost.gcode.tokens import _lazy_findall, _words_of

    body = "K0 X1 Z1\nK0 X2 Z0\nK0 X3 Z1\nK1\nK1\nK1\n"
    for head in ("G06.2 P3 K0 X0 Z0 F1200\n", "n10 g6.2 p3 k0. x0 z0. f1200.\n",
                 "G006.2P3K0X0Z0\r\n", "\tG 06.2 P3 K0 X0 Y0 Z0 R1\n"):
        assert nurbs_read._PLAIN_OPENING.fullmatch(head)
        text = "G21 G90 G94\nG01 X0 Y0 Z0 F500\n" + head + body + "M30\n"
        blocks = list(read_blocks(split_lines(text), "c.nc"))
        opening = blocks[2]
        assert opening.motion == "G6.2"
        assert opening.words == _words_of(_lazy_findall(head))
        assert blocks[-2].element is not None
    for head, letter in (("G06.2 P3 K0 X0 Z0 S1000\n", "S"), ("G06.2 P3 K0 X0 Z0 (c) D1\n", "D"),
                         ("G06.2 P3 K0 I1 X0 Z0\n", "I"), ("G06.2 P3 K0 X0 Z0 E5\n", "E")):
        assert not nurbs_read._PLAIN_OPENING.fullmatch(head)
        text = "G21 G90 G94\nG01 X0 Y0 Z0 F500\n" + head + body
        with pytest.raises(InputError, match=f"^c.nc:3: unexpected word in G06.2 block: {letter}$"):
            list(read_blocks(split_lines(text), "c.nc"))


@pytest.mark.parametrize("scan", [False, True])
def test_the_compiled_body_scan_and_the_regex_give_the_same(scan, monkeypatch):
    """Bodies found and read by the compiled scan (run_scan.scan_bodies) or by BODY_RUN and
    fromstring: the line path's blocks either way (also with errors), and the very spans and
    numbers on lines of every shape (CR, blanks, either case, signs, long numbers)."""
    from nurbspost.gcode import run_scan

    monkeypatch.setattr(run_scan, "usable", lambda size: scan)
    rng = random.Random(21)
    for errors in (False, True):
        for _ in range(3):
            _assert_same(_program(rng, errors=errors, curves=8), monkeypatch)
    if not scan or not run_scan._jit.ENABLED:
        return
    body = ["K1 X2", "k1x2", " N12 K.5 X-1. Z+3", "K1\tX 2 ", "K1 X2\r", "K-0 R2", "n7k1",
            "K1 X2 Y3 Z4 R.5", "K2"]
    other = ["K1 X2\r\r", "K1 A2", "K1 X2 (c)", "", "K", "K1.2.3", "X1", "N K1", "G1 X1"]
    long = ["K1 X" + "9" * 17, "K0." + "1" * 25]
    found = 0
    for k in range(60):
        shapes = body * 4 + other + (long if k % 10 == 0 else [])
        lines = [rng.choice(shapes) for _ in range(rng.randint(1, 40))]
        text = "\n".join(lines) + rng.choice(["", "\n"])
        got = curve_runs._scanned(text)
        spans = [m.span() for m in curve_runs.BODY_RUN.finditer(text)]
        spans = [(a, b) for a, b in spans if text.count("\n", a, b) >= curve_runs.MIN_BODY]
        if got is None:                 # a number of many digits: left to the regex
            assert "9" * 17 in text or "1" * 25 in text
            continue
        assert got[0] == spans, text
        found += len(spans)
        if spans:
            a = curve_runs._Bodies(text, spans, frozenset({7.0}))
            b = curve_runs._Bodies(text, spans, frozenset({7.0}), got[1])
            for name in ("m", "f", "closing_run", "first_bad", "first_dec", "first_r",
                         "row0", "s0l", "ends_l"):
                assert getattr(a, name) == getattr(b, name), name
            for name in ("K", "R", "P", "nan"):
                x, y = getattr(a, name), getattr(b, name)
                assert x.tobytes() == y.tobytes(), name
    assert found > 60
