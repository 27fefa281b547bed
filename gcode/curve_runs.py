"""The curve run reader: the bodies of G06.2 NURBS curves read as arrays (no Block per line).

A fitted program is mostly G06.2 curves: an opening block ``G06.2 P4 K.. X.. Z.. F..``, one
``K X Y Z [R]`` block per control point, ``P`` closing blocks with K only. ``verify`` reads
such programs with :func:`~nurbspost.gcode.reader.read_items` ``(curves=True)``: the opening
block goes through the interpreter's line path as always (which opens the curve:
:class:`~nurbspost.gcode.nurbs_read.G062Curve`), and the *body* - the lines after it through
its last closing knot - is found by one regular expression (:data:`BODY_RUN`) and read at
once with numpy into one :class:`CurveRun`: the knots, the control points (omitted
coordinates repeat the previous control point, X Y Z in mm), the weights, the curve, the
lines' texts.

Body line (:data:`BODY_RUN`)
    optional blanks, an optional ``N`` word (digits), then one or more words of the letters K
    X Y Z R (either case, blanks allowed between a letter and its number and between words),
    optional blanks, the end of the line. The interpreter sends exactly such lines (and more:
    A B C words) straight to the curve reader (``G062Curve.read``).

A body is read as a run only when it is what the line path would read without an error, so
the result is the line path's by construction: the curve open and just begun (its opening
block read), every line a word of each letter at most, finite numbers, a K on every line,
control points (a line with X, Y, Z or R) and then exactly ``P`` closing knots, the knots
non-decreasing, the weights positive, at least ``P`` control points, no jump-target N, a
valid curve. Anything else - an error, a comment or blank line inside the body (the run
stops there), A B C words, a curve that is not complete in the text - goes to the line path
(:meth:`~nurbspost.gcode.interpreter._Interpreter.lines`), which reads the lines as it always
does and raises its errors at their line. :meth:`CurveRun.blocks` gives exactly the line
path's blocks (``tests/test_curve_runs.py`` compares them field by field).
"""

from __future__ import annotations

import numpy as np

from ..core.curve import NurbsCurve
from .model import Block, _frozen6
from .nurbs_read import G062Curve
from . import run_scan
from .runs import _NUM, _spline_open, _split, letter_words, line_runs

BODY_RUN = line_runs(
    r"(?:^[ \t]*(?:[Nn][ \t]*[0-9]+[ \t]*)?"
    rf"(?:[KkXxYyZzRr][ \t]*{_NUM}[ \t]*)+\r?(?:\n|\Z))+")
"""Maximal runs of body lines (see the module text)."""
MIN_BODY = 4
"""Shorter bodies are left to the line path (the numpy calls cost about as much)."""

_K, _X, _Y, _Z, _R, _N = range(6)
_CODE = np.full(256, -1, dtype=np.int8)
for _i, _c in enumerate("KXYZRN"):
    _CODE[ord(_c)] = _CODE[ord(_c.lower())] = _i


class CurveRun:
    """The body of one G06.2 curve read at once (see the module text).

    ``index``/``line_no``: block index and line number of its first line (the lines are
    consecutive, ``len(run)`` of them); ``text``: the lines joined, terminators included;
    ``state``: the modal state before the body (the opening block's: motion G6.2, position the
    curve's start ``start``); ``curve``: the :class:`~nurbspost.core.curve.NurbsCurve` (the
    last line's element); ``end``: its last control point as the position after it."""

    __slots__ = ("index", "line_no", "text", "state", "start", "end", "curve", "n", "_texts",
                 "last_state")

    def __init__(self, index, line_no, text, state, end, curve, n, last_state, texts):
        self.index, self.line_no, self.text, self.state = index, line_no, text, state
        self.start = state.position
        self.end, self.curve, self.n, self.last_state = end, curve, n, last_state
        self._texts = texts

    def __len__(self) -> int:
        return self.n

    @property
    def texts(self) -> list:
        """The line texts with their terminators."""
        if self._texts is None:
            self._texts = _split(self.text)
        return self._texts

    def blocks(self) -> list:
        """The Blocks of the lines, as the line path makes them."""
        texts, st, pos = self.texts, self.state, self.start
        out = [Block(self.index + j, self.line_no + j, texts[j], None, (), st.copy(), pos, pos,
                     "G6.2", None, False, None) for j in range(self.n - 1)]
        j = self.n - 1
        out.append(Block(self.index + j, self.line_no + j, texts[j], None, (),
                         self.last_state.copy(), pos, self.end, "G6.2", self.curve, False,
                         None))
        return out


def curve_lines(it, text: str, idx: int):
    """The items of ``text`` (whole lines, from block index ``idx``): curve bodies as
    :class:`CurveRun` objects, every other line by the line path. Returns the next index.
    The bodies found in ``text`` are parsed together (:class:`_Bodies`); each is taken as a
    run when the interpreter reaches it."""
    scanned = _scanned(text)
    if scanned is None:
        count = text.count
        spans = [m.span() for m in BODY_RUN.finditer(text)]
        spans = [(a, b) for a, b in spans if count("\n", a, b) >= MIN_BODY]
        bodies = _Bodies(text, spans, it.targets) if spans else None
    else:
        spans, scan_lines = scanned
        bodies = _Bodies(text, spans, it.targets, scan_lines) if spans else None
    at = 0
    for k, (a, b) in enumerate(spans):
        if a > at:
            gap = _split(text[at:a])
            yield from it.lines(gap, idx)
            idx += len(gap)
        at = b
        got = bodies.take(it, k, idx) if bodies.ok else None
        if got is None:                   # not a clean curve body: the line path reads it
            lines = _split(text[a:b])
            yield from it.lines(lines, idx)
            idx += len(lines)
            continue
        run, used = got
        yield run
        idx += run.n
        if a + used < b:
            rest = _split(text[a + used:b])
            yield from it.lines(rest, idx)
            idx += len(rest)
    if at < len(text):
        gap = _split(text[at:])
        yield from it.lines(gap, idx)
        idx += len(gap)
    return idx


def _scanned(text: str):
    """``(spans, (line_start, word_start, code, value, first lines))`` of the bodies in
    ``text`` by the compiled scan (:func:`~nurbspost.gcode.run_scan.scan_bodies`: the lines
    :data:`BODY_RUN` matches, the numbers ``fromstring`` reads), or None where it is not used
    (no numba, a short text, non-ASCII text, a number it does not read exactly)."""
    if not run_scan.usable(len(text)):
        return None
    data = text.encode("utf-8", "surrogateescape")
    if len(data) != len(text):
        return None
    got = run_scan.scan_bodies(data)
    if got is None:
        return None
    ls, ok, ws, code, value = got
    L = len(ok)
    if not L:
        return [], None
    edge = np.flatnonzero(np.diff(ok.view(np.int8), prepend=0, append=0))
    l0, l1 = edge[0::2], edge[1::2]
    terminated = l1 - l0 - ((l1 == L) & (not text.endswith("\n")))
    keep = terminated >= MIN_BODY           # as many line ends as BODY_RUN's matches kept
    l0, l1 = l0[keep], l1[keep]
    spans = list(zip(ls[l0].tolist(), ls[l1].tolist()))
    if not text.endswith("\n"):
        ls = ls.copy()
        ls[L] += 1                       # the unterminated last line as if terminated
    return spans, (ls, ws, code, value, l0, l1)


class _Bodies:
    """The candidate bodies ``text[a:b]`` of ``spans`` parsed at once: per line its words
    (numbers by ``numpy.fromstring``, the same floats as ``float``), per body where its
    closing knots start and how many follow, its first line the line path must read for a
    reason of its own (a repeated letter, no K, a number out of range, a weight not > 0, a
    jump target) and its first decreasing knot; the control points forward-filled (nan
    before a body's first value of a coordinate: the opening block's, known when the body is
    reached). Arrays have one row more per body (row ``row0[k]``: the opening block's knot
    and point)."""

    def __init__(self, text, spans, targets, scanned=None):
        self.spans = spans
        self.text = text
        nb = len(spans)
        if scanned is None:
            got = self._tokens(text, spans)
            self.ok = got is not None
            if not self.ok:               # never (the grammar has a number per letter)
                return
        else:
            got = self._scanned_tokens(spans, *scanned)
            self.ok = True
        m, rel_end, line, code, vals = got
        L = len(rel_end)
        s0 = np.zeros(nb, dtype=np.int64)
        np.cumsum(m[:-1], out=s0[1:])
        body = np.repeat(np.arange(nb), m)
        rel = np.arange(L) - s0[body]
        count = np.bincount(line * 6 + code, minlength=6 * L).reshape(L, 6)
        has = count > 0
        bad = (count > 1).any(axis=1) | ~has[:, _K]
        notfin = ~np.isfinite(vals)
        if notfin.any():
            bad[line[notfin]] = True
        isr = code == _R
        if isr.any():
            nonpos = isr & ~(vals > 0)
            bad[line[nonpos]] = True
        if targets:
            isn = code == _N
            tgt = np.isin(vals[isn], np.fromiter(targets, dtype=float))
            bad[line[isn][tgt]] = True
        closing = ~(has[:, _X] | has[:, _Y] | has[:, _Z] | has[:, _R])
        big = np.int64(1 << 40)

        def first(cond):                  # per body the first relative line where cond
            return np.minimum.reduceat(np.where(cond, rel, big), s0)

        self.m = m
        self.f = np.minimum(first(closing), m)
        after = ~closing & (rel > self.f[body])
        self.closing_run = np.minimum(first(after), m) - self.f
        self.first_bad = np.minimum(first(bad), m)
        kl = np.full(L, np.nan)
        isk = code == _K
        kl[line[isk]] = vals[isk]
        dec = np.zeros(L, dtype=bool)
        dec[1:] = kl[1:] < kl[:-1]
        dec[s0] = False
        self.first_dec = np.minimum(first(dec), m)
        rl = np.full(L, np.nan)
        rl[line[isr]] = vals[isr]
        self.first_r = np.minimum(first(~np.isnan(rl)), m)
        # extended arrays: row row0[k] for the opening block, then the body's lines
        row0 = s0 + np.arange(nb)
        rows = np.arange(L) + body + 1
        self.row0 = row0
        n_ext = L + nb
        self.K = np.full(n_ext, np.nan)
        self.K[rows] = kl
        self.R = np.full(n_ext, np.nan)
        self.R[rows] = rl
        P = np.full((n_ext, 3), np.nan)
        idx_line = np.arange(L)
        for col, letter in ((0, _X), (1, _Y), (2, _Z)):
            sel = code == letter
            given = np.full(L, np.nan)
            given[line[sel]] = vals[sel]
            last = np.where(has[:, letter], idx_line, -1)
            np.maximum.accumulate(last, out=last)
            ok = last >= s0[body]               # given in this body at or before the line
            P[rows, col] = np.where(ok, given[np.maximum(last, 0)], np.nan)
        self.P = P
        self.nan = np.isnan(P)
        H = np.empty((n_ext, 4))
        H[:, 3] = 1.0
        self.H = H
        self.s0 = s0
        # per body and per line as Python numbers: take() reads a few of each per curve
        self.m, self.f, self.closing_run = m.tolist(), self.f.tolist(), self.closing_run.tolist()
        self.first_bad, self.first_dec = self.first_bad.tolist(), self.first_dec.tolist()
        self.first_r, self.row0, self.s0l = self.first_r.tolist(), row0.tolist(), s0.tolist()
        self.Kl = self.K.tolist()
        self.ends_l = rel_end.tolist()

    @staticmethod
    def _tokens(text, spans):
        """``(lines per body, per line its last character's offset from its body's start,
        per word its line, letter code, number)`` by ``fromstring`` on the bodies' text."""
        texts = [text[a:b] for a, b in spans]
        joined = "".join(texts)
        if not joined.endswith("\n"):
            joined += "\n"              # an unterminated last line: parsed as terminated
        data = joined.encode("ascii")
        by = np.frombuffer(data, dtype=np.uint8)
        ends_at = np.flatnonzero(by == 10)
        words = letter_words(data, by, ends_at, _CODE)
        if words is None:
            return None
        line, code, vals = words
        m = np.array([t.count("\n") + (0 if t.endswith("\n") else 1) for t in texts])
        starts = np.zeros(len(spans), dtype=np.int64)
        np.cumsum([len(t) for t in texts[:-1]], out=starts[1:])
        return m, ends_at - np.repeat(starts, m), line, code, vals

    @staticmethod
    def _scanned_tokens(spans, ls, ws, code, value, l0, l1):
        """:meth:`_tokens` from the compiled scan's lines ``l0[k]:l1[k]`` of each body."""
        m = l1 - l0
        first = np.repeat(l0 - np.concatenate([[0], np.cumsum(m)[:-1]]), m)
        lines = np.arange(int(m.sum())) + first         # the bodies' lines in the scan
        a = np.array([sp[0] for sp in spans], dtype=np.int64)
        rel_end = ls[lines + 1] - 1 - np.repeat(a, m)
        nw = ws[lines + 1] - ws[lines]
        starts = np.repeat(ws[lines] - np.concatenate([[0], np.cumsum(nw)[:-1]]), nw)
        words = np.arange(int(nw.sum())) + starts
        line = np.repeat(np.arange(len(lines)), nw)
        return m, rel_end, line, code[words], value[words]

    def take(self, it, k, idx):
        """``(CurveRun, characters used)`` of body ``k`` for the interpreter ``it`` now (its
        curve just opened), or None where the line path must read it; sets the
        interpreter's state after the curve."""
        c = it.curve
        if (type(c) is not G062Curve or it.ended or c.closing or len(c.points) != 1
                or len(c.knots) != 1 or _spline_open(it)):
            return None
        order = c.order
        f = self.f[k]
        end = f + order
        if (end > self.m[k] or self.closing_run[k] < order or self.first_bad[k] < end
                or self.first_dec[k] < end or f + 1 < order):
            return None
        r = self.row0[k]
        Kl = self.Kl
        k0 = c.knots[0]
        if Kl[r + 1] < k0 or not Kl[r + order - 1] < Kl[r + f + 1]:   # (order >= 2)
            return None
        kn = self.K[r:r + end + 1]
        kn[0] = k0
        base = c.points[0]
        st = it.state
        P = self.P[r:r + f + 1]
        if st.units == "G20":
            P[1:] *= 25.4
        np.copyto(P, np.array(base[:3], dtype=float), where=self.nan[r:r + f + 1])
        w0 = c.weights[0]
        if self.first_r[k] < f or w0 != 1.0:    # weights: the constructor checks them
            w = self.R[r:r + f + 1].copy()
            w[0] = w0
            w[np.isnan(w)] = 1.0
            try:
                curve = NurbsCurve(order - 1, kn, P, w)
            except ValueError:
                return None
        else:                                  # a plain B-spline, valid as checked
            H = self.H[r:r + f + 1]
            H[:, :3] = P
            curve = NurbsCurve._trusted(order - 1, kn, P, H)
        new = it.cur[:]
        new[:3] = P[-1].tolist()
        new[3:6] = base[3:6]
        end_pos = _frozen6(new)
        last = st.copy()
        last.position = end_pos
        a = self.spans[k][0]
        used = min(self.ends_l[self.s0l[k] + end - 1] + 1, self.spans[k][1] - a)
        run = CurveRun(idx, idx + 1, self.text[a:a + used], st, end_pos, curve, end, last,
                       None)
        it.curve = None
        it.state, it.cur, it.known, it.n_lines = last, new, True, idx + end
        return run, used
