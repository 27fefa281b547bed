"""The run reader: runs of plain G1 lines read as arrays, everything else line by line.

Finishing programs are mostly long runs of lines such as ``N120 G01 X1.25 Y-3.5 Z.1 F800``.
:func:`interpret_items` finds maximal runs of *plain lines* in a chunk of program text with one
regular expression and reads each run at once with numpy: the numbers by ``numpy.fromstring``
(correctly rounded, the same floats as ``float``), the positions by forward fill (G90) or a
running sum (G91) per axis. A run becomes one :class:`MoveRun` (its positions as an (m, 6)
array, its line texts, its first line number), not a Block per line. Every other line - and
every plain line the rule below does not admit - goes through the interpreter's line path
(:meth:`~nurbspost.gcode.interpreter._Interpreter.lines`), so the modal semantics and the
error messages are those of the line path by construction.

Plain line (the regular expression :data:`PLAIN_RUN`)
    optional blanks, an optional ``N`` word (digits), an optional ``G1`` word (``G1``,
    ``G01``, ``G001``), then one or more words of the letters X Y Z F (either case, blanks
    allowed between a letter and its number and between words), optional blanks, and the end
    of the line (``\\n`` or ``\\r\\n``; the end of the text for an unterminated last line).
    No comment, no other letter, no rotary word, nothing else.

A plain line is read into a run only if, with the modal state before it, the line path would
make it a fittable G1 move (:attr:`~nurbspost.gcode.model.Block.fittable`): the motion mode is
G1 (from the state, or the run's first line has a G1 word), G94, G40, no coordinate transform,
the current XYZ known, outside a curve and before program end; and the line has an axis word,
no repeated letter, no negative feed and only finite numbers. A line where any of this fails
is read by the line path (which raises the same error at the same line, or reads it as the
controller would), and the run goes on after it. A run has one feed: a line whose F changes
the feed starts the next run.

:class:`MoveRun` gives exactly the blocks the line path makes (:meth:`MoveRun.blocks`; the
tests compare them field by field on the corpus and on generated programs).
"""

from __future__ import annotations

import re

import numpy as np

from . import interpreter as _interp
from . import run_scan
from .elements import _line
from .model import Block, ModalState

_NUM = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)"
_PLAIN_LINES = (r"(?:^[ \t]*(?:[Nn][ \t]*[0-9]+[ \t]*)?(?:[Gg][ \t]*0*1[ \t]*)?"
                rf"(?:[XxYyZzFf][ \t]*{_NUM}[ \t]*)+\r?(?:\n|\Z))+")


def line_runs(lines_pattern: str) -> re.Pattern:
    """``lines_pattern`` (a ``(?:line)+`` repetition, nothing after it) compiled possessive
    where Python has it (3.11+): the same matches (nothing follows the repetition to give
    lines back to) without the matcher's backtracking stack of ~2.3 KB per line of a run
    (237 MiB for a 10^5-line run: the peak memory of a fit of one long chain)."""
    try:
        return re.compile(lines_pattern + "+", re.MULTILINE)
    except re.error:
        return re.compile(lines_pattern, re.MULTILINE)


PLAIN_RUN = line_runs(_PLAIN_LINES)
"""Maximal runs of plain lines (see the module text)."""
_HAS_G = re.compile(r"^[ \t]*(?:[Nn][ \t]*[0-9]+[ \t]*)?[Gg]", re.MULTILINE)

# letter codes of the plain-line letters: X Y Z F G N (either case); -1 otherwise
_X, _Y, _Z, _F, _G, _N = range(6)
_CODE = np.full(256, -1, dtype=np.int8)
for _i, _c in enumerate("XYZFGN"):
    _CODE[ord(_c)] = _CODE[ord(_c.lower())] = _i
# letters, tabs and line ends become blanks: the numbers stay, in order
_BLANK = bytes(32 if (chr(i).isalpha() or chr(i) in "\t\r\n") else i for i in range(256))

MIN_RUN = 16
"""Shorter stretches of plain lines are left to the line path (a run's numpy calls cost about
as much as 10-20 lines there)."""


class MoveRun:
    """``m`` consecutive plain G1 lines read at once (see the module text).

    ``index``/``line_no``: block index and line number of the first line (the lines are
    consecutive); ``text``: the lines' text joined, terminators included (so writing it is the
    passthrough of all of them); ``start``: the position (6,) before the first line (the
    previous block's end array: its identity with the program's origin is kept, as
    :func:`~nurbspost.gcode.chains.find_chains` needs); ``ends`` (m, 6): the end position of
    every line (mm, absolute, read-only); ``state``: the modal state of the first line (motion
    G1, the run's ``feed``); ``f_word`` (m,) bool: the lines that have an F word (all of the
    run's one feed); ``last``: the end of the last line (the array the next block starts
    from). Every line is fittable."""

    __slots__ = ("index", "line_no", "text", "start", "ends", "state", "f_word", "last",
                 "_texts")

    def __init__(self, index, line_no, text, start, ends, state, f_word, last, texts=None):
        self.index, self.line_no, self.text, self.start = index, line_no, text, start
        self.ends, self.state, self.f_word, self._texts = ends, state, f_word, texts
        self.last = last

    def __len__(self) -> int:
        return len(self.ends)

    @property
    def feed(self):
        return self.state.feed

    @property
    def texts(self) -> list:
        """The line texts with their terminators."""
        if self._texts is None:
            parts = self.text.split("\n")
            last = parts.pop()
            t = [p + "\n" for p in parts]
            if last:
                t.append(last)
            self._texts = t
        return self._texts

    def split(self, k: int) -> tuple:
        """``(lines [0, k), lines [k, m))`` as two runs (``0 < k < m``)."""
        texts = self.texts
        a, b = texts[:k], texts[k:]
        st = self.state
        mid = self.ends[k - 1]
        st2 = ModalState(st.units, st.distance, st.arc_distance, st.plane, st.motion,
                         st.feed_mode, st.feed, self.ends[k], st.cutter_comp, st.tool_length,
                         st.coord_system)
        return (MoveRun(self.index, self.line_no, "".join(a), self.start, self.ends[:k],
                        self.state, self.f_word[:k], mid, a),
                MoveRun(self.index + k, self.line_no + k, "".join(b), mid, self.ends[k:], st2,
                        self.f_word[k:], self.last, b))

    def block(self, j: int, start=None, end=None) -> Block:
        """The Block of line ``j`` (as the line path makes it)."""
        st = self.state
        m = len(self.ends)
        if end is None:
            end = self.last if j == m - 1 else self.ends[j]
        if start is None:
            start = self.start if j == 0 else self.ends[j - 1]
        ns = ModalState(st.units, st.distance, st.arc_distance, st.plane, "G1", st.feed_mode,
                        st.feed, end, st.cutter_comp, st.tool_length, st.coord_system)
        return Block(self.index + j, self.line_no + j, self.texts[j], None, (), ns, start, end,
                     "G1", _line(start[:3], end[:3]), True,
                     st.feed if self.f_word[j] else None)

    def blocks(self, limit: int | None = None) -> list:
        """The Blocks of all lines, or of the first ``limit`` (each block's start the previous
        block's end array)."""
        ends = self.ends
        n = len(ends)
        m = n if limit is None else min(n, limit)
        rows = [self.start] + [ends[j] for j in range(m)]
        if m == n:
            rows[n] = self.last
        return [self.block(j, rows[j], rows[j + 1]) for j in range(m)]


def expand(items):
    """The Blocks of a stream of Blocks, :class:`MoveRun` and
    :class:`~nurbspost.gcode.curve_runs.CurveRun` objects."""
    for item in items:
        if type(item) is Block:
            yield item
        else:
            yield from item.blocks()


def interpret_items(it, chunks, curves: bool = False):
    """Blocks and :class:`MoveRun` objects of a program given as text ``chunks`` (each ending
    with a line end, but the last; see :func:`nurbspost.gcode.reader.file_chunks`), read by
    the interpreter ``it``; exactly the lines of ``it.blocks`` of the same text. With
    ``curves``, the bodies of G06.2 curves come as
    :class:`~nurbspost.gcode.curve_runs.CurveRun` objects too."""
    from .interpreter import split_lines

    if curves:
        from .curve_runs import curve_lines
    else:
        def curve_lines(it, text, idx):
            lines = _split(text)
            yield from it.lines(lines, idx)
            return idx + len(lines)

    idx = 0
    first = True
    finditer = PLAIN_RUN.finditer
    for chunk in chunks:
        if not chunk:
            continue
        if first and "\n" not in chunk:      # the whole text (classic Mac \r lines?)
            yield from it.lines(split_lines(chunk), idx)
            first = False
            continue
        first = False
        data = chunk.encode("utf-8", "surrogateescape")
        if not _worth_runs(data):            # few plain lines (a printer file): lines only
            idx = yield from curve_lines(it, chunk, idx)
            continue
        at = 0
        for a, b, parsed in _candidates(chunk, data, finditer):
            if a > at:
                idx = yield from curve_lines(it, chunk[at:a], idx)
            at = b
            idx = yield from _run(it, chunk[a:b], idx, parsed)
        if at < len(chunk):
            idx = yield from curve_lines(it, chunk[at:], idx)
    it.finish()


def _candidates(chunk: str, data: bytes, finditer):
    """``(a, b, parsed)``: the maximal runs ``chunk[a:b]`` of plain lines with at least
    :data:`MIN_RUN` line ends, in order (shorter ones are read with the lines around them).
    ``parsed``: the run's lines and words already read (:func:`_parsed`), or None (then
    :func:`_run` reads them): from the compiled scan (:mod:`.run_scan`) where it is used,
    else from :data:`PLAIN_RUN`'s matches."""
    got = None
    if len(data) == len(chunk) and run_scan.usable(len(data)):
        got = run_scan.scan(data)        # character offsets = byte offsets (checked)
    if got is None:
        count = chunk.count
        for m in finditer(chunk):
            a, b = m.span()
            if count("\n", a, b) >= MIN_RUN:
                yield a, b, None
        return
    ls, plain, ws, code, value = got
    L = len(plain)
    if not L:
        return
    edge = np.flatnonzero(np.diff(plain.view(np.int8), prepend=0, append=0))
    unterminated = not chunk.endswith("\n")
    for l0, l1 in zip(edge[0::2].tolist(), edge[1::2].tolist()):   # plain lines [l0, l1)
        if l1 - l0 - (1 if l1 == L and unterminated else 0) < MIN_RUN:
            continue
        a, b = int(ls[l0]), int(ls[l1])
        w0, w1 = int(ws[l0]), int(ws[l1])
        starts = ls[l0:l1] - a
        ends = ls[l0 + 1:l1 + 1] - (a + 1)      # each line's last character (its \n)
        line = np.repeat(np.arange(l1 - l0), np.diff(ws[l0:l1 + 1]))
        yield a, b, (ends, starts, line, code[w0:w1], value[w0:w1])


_PLAIN_BYTES = np.zeros(256, dtype=bool)
for _c in "0123456789.+- \t\r\nXYZFGNxyzfgn":
    _PLAIN_BYTES[ord(_c)] = True
RUN_SHARE = 0.2
"""A chunk is searched for runs if at least this share of its lines have only the bytes of
plain lines (else the search costs more than the runs save)."""


def _worth_runs(data: bytes) -> bool:
    b = np.frombuffer(data, dtype=np.uint8)
    nl = np.flatnonzero(b == 10)
    n = len(nl) + 1                      # lines (the last may be empty)
    starts = np.concatenate([[0], nl + 1])
    if starts[-1] >= len(b):
        starts = starts[:-1]             # the empty line after the final line end
    bad = (int(np.count_nonzero(np.logical_or.reduceat(~_PLAIN_BYTES[b], starts)))
           if len(starts) else 0)        # lines with a byte no plain line has
    return n - bad >= RUN_SHARE * n


def _split(text: str) -> list:
    parts = text.split("\n")
    last = parts.pop()
    out = [p + "\n" for p in parts]
    if last:
        out.append(last)
    return out


def _spline_open(it) -> bool:
    """Whether a dialect's multi-block spline (Sinumerik ``BSPLINE``) is being read: its
    lines, and the G1 line that ends it, are the line path's."""
    d = getattr(it, "dialect", None)
    return d is not None and d.bspline is not None


def _parsed(text: str, m_all: int):
    """``(ends_at, starts_at, line, code, vals)`` of the run ``text`` of ``m_all`` lines: per
    line the offsets of its last and first character, per word its line, letter code and
    number; None if the numbers do not parse one per letter (never: the grammar)."""
    data = text.encode("ascii")
    b = np.frombuffer(data, dtype=np.uint8)
    ends_at = np.flatnonzero(b == 10)
    if len(ends_at) < m_all:
        ends_at = np.append(ends_at, len(b) - 1)
    starts_at = np.empty(m_all, dtype=np.int64)
    starts_at[0] = 0
    starts_at[1:] = ends_at[:-1] + 1
    words = letter_words(data, b, ends_at, _CODE)
    if words is None:
        return None
    return (ends_at, starts_at) + words


def letter_words(data: bytes, b, ends_at, code_table):
    """``(line, code, vals)`` of the ASCII text ``data`` (``b`` its bytes as uint8, ``ends_at``
    the offsets of its line ends): per word its line, its letter's code in ``code_table``
    (-1: not a word letter) and its number; None if the numbers do not parse one per letter."""
    codes = code_table[b]
    at = np.flatnonzero(codes >= 0)
    vals = np.fromstring(data.translate(_BLANK), sep=" ")
    if len(vals) != len(at):
        return None
    return np.searchsorted(ends_at, at), codes[at], vals


def _run(it, text: str, idx: int, parsed=None):
    """Read the candidate run ``text`` (lines from index ``idx``; ``parsed``: its
    :func:`_parsed` arrays if already read); returns the next index."""
    lines = None
    m_all = text.count("\n") + (0 if text.endswith("\n") else 1)
    if m_all < MIN_RUN or it.ended or it.curve is not None or it.transform or _spline_open(it):
        lines = _split(text)
        yield from it.lines(lines, idx)
        return idx + len(lines)
    if parsed is None:
        parsed = _parsed(text, m_all)
    if parsed is None:                           # never (the grammar has a number per letter)
        lines = _split(text)
        yield from it.lines(lines, idx)
        return idx + len(lines)
    ends_at, starts_at, line, code, vals = parsed
    # lines the run cannot take (the line path reads them): a repeated letter, no axis word,
    # a number out of range, a negative feed
    count = np.bincount(line * 6 + code, minlength=6 * m_all).reshape(m_all, 6)
    bad = (count > 1).any(axis=1) | (count[:, :3].sum(axis=1) == 0)
    notfin = ~np.isfinite(vals)
    if notfin.any():
        bad[line[notfin]] = True
    isf = code == _F
    neg = isf & (vals < 0)
    if neg.any():
        bad[line[neg]] = True
    if it.targets:                               # jump targets: the line path's rule
        isn = code == _N
        tgt = np.isin(vals[isn], np.fromiter(it.targets, dtype=float))
        bad[line[isn][tgt]] = True
    has_g = count[:, _G] > 0

    def by_lines(a, b):
        lines = _split(text[starts_at[a]:ends_at[b - 1] + 1])
        yield from it.lines(lines, idx + a)

    # the stretches of good lines long enough to be worth a run; the rest line by line
    cuts = np.flatnonzero(np.diff(np.concatenate([[True], bad, [True]]).astype(np.int8)))
    k = 0
    for s, e in zip(cuts[0::2].tolist(), cuts[1::2].tolist()):   # good stretches [s, e)
        while e - s >= MIN_RUN:
            if s > k:
                yield from by_lines(k, s)
                k = s
            st = it.state
            # the line path's own fittable rule (G94, G40, ...) for a plain G1 line here
            ok = (not it.ended and it.curve is None and not it.transform and it.known
                  and not it.undecided and not _spline_open(it) and (st.motion == "G1" or has_g[s])
                  and _interp.is_fittable("G1", True, False, False, st, False, None, None))
            stop = e
            rel = [c for c in (_X, _Y, _Z) if c in it.relative]
            if ok and rel:
                # a line naming an axis no absolute word has given yet goes to the line path
                # (under G90 it anchors the axis; the lines after it can be a run again)
                named = np.flatnonzero((count[s:e, rel] > 0).any(axis=1))
                if len(named):
                    stop = s + int(named[0])
                    ok = stop - s >= MIN_RUN
            if ok:
                yield from _emit(it, text, idx, s, stop, starts_at, ends_at, line, code, vals,
                                 has_g)
                k = s = stop
                if stop == e:
                    break
                continue
            s += 1             # this line by the line path; maybe the rest is a run
    if k < m_all:
        yield from by_lines(k, m_all)
    return idx + m_all


def _emit(it, text, idx, k, stop, starts_at, ends_at, line, code, vals, has_g):
    """Runs of the good lines ``[k, stop)``: positions, feeds, state; split where F changes."""
    st = it.state
    sc = 25.4 if st.units == "G20" else 1.0
    lo = np.searchsorted(line, k)
    hi = np.searchsorted(line, stop)
    ln = line[lo:hi] - k
    cd = code[lo:hi]
    vv = vals[lo:hi]
    m = stop - k
    start = st.position
    ends = np.empty((m, 6))
    ends[:, 3:] = it.cur[3:]
    incremental = st.distance == "G91"
    for c in (_X, _Y, _Z):
        sel = cd == c
        L = ln[sel]
        v = vv[sel] * sc if sc != 1.0 else vv[sel]
        s0 = it.cur[c]
        if len(L) == 0:
            ends[:, c] = s0
            continue
        if incremental:
            acc = np.empty(len(v) + 1)
            acc[0] = s0
            acc[1:] = v
            v = np.cumsum(acc)[1:]          # sequential: the line path's additions in order
        pick = np.full(m, -1, dtype=np.int64)
        pick[L] = np.arange(len(L))
        np.maximum.accumulate(pick, out=pick)
        col = np.where(pick >= 0, v[np.maximum(pick, 0)], s0)
        ends[:, c] = col
    sel = cd == _F
    f_word = np.zeros(m, dtype=bool)
    cuts = []
    feeds = {}
    if sel.any():
        LF = ln[sel]
        fv = vv[sel] * sc if sc != 1.0 else vv[sel]
        f_word[LF] = True
        prev = np.empty(len(fv))
        prev[0] = np.nan if st.feed is None else st.feed
        prev[1:] = fv[:-1]
        ch = np.flatnonzero(fv != prev)
        raw = vv[sel]
        for j in ch:
            a = int(LF[j])
            line_no = idx + k + a + 1
            cuts.append(a)
            # the line path's F rule: the same float as fv[j] (checked), and its errors
            feeds[a] = _interp.feed_value(float(raw[j]), st.feed_mode, sc, it.filename, line_no)
            assert feeds[a] == fv[j]
    if has_g[k:stop].any():
        it.last_basic = "G1"
        it.cycle_initial = it.cycle_r = None
    ends.setflags(write=False)
    bounds = ([0] if not cuts or cuts[0] != 0 else []) + cuts + [m]
    feed = st.feed
    prev_end = start
    for a, b in zip(bounds[:-1], bounds[1:]):
        feed = feeds.get(a, feed)
        e = ends[a:b]
        ta, tb = starts_at[k + a], ends_at[k + b - 1] + 1
        ns = ModalState(st.units, st.distance, st.arc_distance, st.plane, "G1", st.feed_mode,
                        feed, e[0], st.cutter_comp, st.tool_length, st.coord_system)
        last = e[-1]
        yield MoveRun(idx + k + a, idx + k + a + 1, text[ta:tb], prev_end, e, ns, f_word[a:b],
                      last)
        prev_end = last
    it.state = ModalState(st.units, st.distance, st.arc_distance, st.plane, "G1", st.feed_mode,
                          feed, last, st.cutter_comp, st.tool_length, st.coord_system)
    it.cur = last.tolist()
    it.n_lines = idx + stop
