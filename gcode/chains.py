"""Fittable chains: maximal runs of fittable G1 blocks with one feed.

:func:`find_chains` finds them in a whole :class:`~nurbspost.gcode.model.Program`;
:func:`stream_items` finds the same runs as the blocks stream by, so a program of any length
is cut into pass-through blocks and chain windows of bounded size. Both apply one rule
(:func:`_chain_rule`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from .model import Block, Chain, Program

MIN_POINTS = 4
"""Chains with fewer points (``last - first + 2``) are not fitted."""


def find_chains(program: Program, min_points: int = MIN_POINTS) -> list[Chain]:
    """Maximal runs of consecutive fittable blocks with one feed.

    A feed change (an F word that changes the feed) ends the chain before that block, which
    may start the next one. Chains with fewer than ``min_points`` points (``last - first + 2``)
    are dropped. Consecutive chain points repeat where a block does not move (zero-length G1).
    A move that starts from the program's assumed origin (no position stated before it) never
    starts a chain: its start is wherever the machine happens to be.
    """
    blocks = program.blocks
    chains = []
    n = len(blocks)
    # the reader starts at an assumed origin; a move from there starts where the machine
    # happens to be, so it cannot be the first point of a curve
    # (a part of a program, :mod:`nurbspost.pipeline.rotary_stream`, names the program's own
    # start position as ``origin``)
    origin = getattr(program, "origin", None)
    if origin is None:
        origin = blocks[0].start if blocks else None
    i = 0
    while i < n:
        b = blocks[i]
        if not b.fittable or b.start is origin:
            i += 1
            continue
        first = i
        feed = b.state.feed
        j = i + 1
        while j < n:
            bj = blocks[j]
            if not bj.fittable or bj.state.feed != feed:
                break
            j += 1
        last = j - 1
        if last - first + 2 >= min_points:
            pts = np.empty((last - first + 2, 3))
            pts[0] = blocks[first].start[:3]
            pts[1:] = [blocks[k].end[:3] for k in range(first, last + 1)]
            chains.append(Chain(first, last, pts, feed))
        i = j
    return chains



class _LineView:
    """One line of a :class:`ChainLines`: what the fit of a chain reads of a block (text,
    line number, index, start and end positions, the chain's modal state)."""

    __slots__ = ("text", "line_no", "index", "start", "end", "state")

    def __init__(self, text, line_no, index, start, end, state):
        self.text, self.line_no, self.index = text, line_no, index
        self.start, self.end, self.state = start, end, state

    fittable = True
    motion = "G1"


class ChainLines:
    """The lines of (part of) a chain as arrays: ``texts``, the end positions (``ends``,
    (n, 6)), the ``start`` position of the first line, its ``line_no``, ``index`` and modal
    ``state`` (the same modes on every line of a chain; feed the chain's). A sequence of
    :class:`_LineView` objects (made only when indexed: ``lines[j]``, slices are ChainLines),
    so code written for lists of blocks reads it unchanged."""

    __slots__ = ("texts", "start", "state", "line_no", "index", "_parts", "_rows")

    def __init__(self, start, state, line_no, index):
        self.texts: list = []
        self.start, self.state, self.line_no, self.index = start, state, line_no, index
        self._parts: list = []           # (k, 6) arrays
        self._rows: list = []            # (6,) arrays of single blocks, after the parts

    @classmethod
    def of(cls, first) -> "ChainLines":
        """Empty lines starting where ``first`` (a Block or MoveRun) starts."""
        return cls(first.start, first.state, first.line_no, first.index)

    def add_block(self, b) -> None:
        self.texts.append(b.text)
        self._rows.append(b.end)

    def add_run(self, r) -> None:
        self._collapse_rows()
        self.texts.extend(r.texts)
        self._parts.append(r.ends)

    def extend(self, other: "ChainLines") -> None:
        if not len(other):
            return
        self._collapse_rows()
        self.texts.extend(other.texts)
        self._parts.append(other.ends)

    def _collapse_rows(self):
        if self._rows:
            self._parts.append(np.array(self._rows, dtype=float).reshape(-1, 6))
            self._rows = []

    @property
    def ends(self) -> np.ndarray:
        self._collapse_rows()
        if len(self._parts) != 1:
            self._parts = [np.concatenate(self._parts) if self._parts else np.zeros((0, 6))]
        return self._parts[0]

    def positions(self) -> np.ndarray:
        """(n + 1, 6): the start, then every line's end."""
        e = self.ends
        out = np.empty((len(e) + 1, 6))
        out[0] = self.start
        out[1:] = e
        return out

    def points(self) -> np.ndarray:
        """The cutter points: the start, then every line's end (XYZ mm), (n + 1, 3)."""
        return np.ascontiguousarray(self.positions()[:, :3])

    def copy(self) -> "ChainLines":
        c = ChainLines(self.start, self.state, self.line_no, self.index)
        c.texts = list(self.texts)
        c._parts = [self.ends]
        return c

    def __len__(self) -> int:
        return len(self.texts)

    def __getitem__(self, k):
        n = len(self.texts)
        if isinstance(k, slice):
            a, b, step = k.indices(n)
            if step != 1:
                raise ValueError("ChainLines slices have step 1")
            b = max(a, b)
            e = self.ends
            c = ChainLines(self.start if a == 0 else e[a - 1], self.state, self.line_no + a,
                           self.index + a)
            c.texts = self.texts[a:b]
            c._parts = [e[a:b]]
            return c
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError(k)
        e = self.ends
        return _LineView(self.texts[k], self.line_no + k, self.index + k,
                         self.start if k == 0 else e[k - 1], e[k], self.state)

    def __iter__(self):
        e = self.ends
        prev = self.start
        for k, t in enumerate(self.texts):
            yield _LineView(t, self.line_no + k, self.index + k, prev, e[k], self.state)
            prev = e[k]


@dataclass
class ChainRun:
    """Consecutive lines of one chain, as :func:`stream_items` yields them.

    ``blocks`` (:class:`ChainLines`: texts and positions as arrays, indexable like a list of
    blocks) are fittable lines with one ``feed``; ``before`` is the block before the chain's
    first line (None at the program start); ``first`` is True for the run that starts the
    chain and ``last`` for the run that ends it (a chain longer than the window comes in
    several runs; the caller joins them)."""

    blocks: ChainLines
    feed: float | None
    before: Block | None
    first: bool
    last: bool

    def points(self) -> np.ndarray:
        """The run's cutter points: the first line's start, then every line's end (XYZ mm)."""
        return self.blocks.points()


def stream_items(blocks: Iterable, min_points: int = MIN_POINTS,
                 window: int = 1 << 16) -> Iterator:
    """Blocks not in any chain (yielded as they are) and :class:`ChainRun` objects, in program
    order: the chains of :func:`find_chains`, each as runs of at most ``window`` lines (a run
    of a chain is yielded once ``window`` lines are pending or the chain has ended).

    ``blocks`` are Blocks or, from :func:`nurbspost.gcode.reader.read_items`, also
    :class:`~nurbspost.gcode.runs.MoveRun` objects (runs of fittable lines: taken as arrays,
    with no Block per line). Memory is bounded by ``window`` lines, whatever the length of the
    program or the chain.
    """
    from .runs import MoveRun

    origin = None
    started = False
    in_chain = False
    lines = None            # ChainLines pending of the current chain
    short: list = []        # the chain's Blocks while it may still be too short to fit
    feed = None
    before = None           # block before the current chain
    prev = None             # previous block
    first_run = True
    count = 0               # lines of the current chain so far (all runs)

    def close():
        # the chain ends: a short one goes out block by block
        nonlocal lines, count, in_chain, short
        if count + 1 >= min_points:
            if lines is None:         # the last window was full: an empty last run
                lines = ChainLines(None, None, 0, 0)
            items = [ChainRun(lines, feed, before, first_run, True)]
        else:
            items = short
        lines, short, count, in_chain = None, [], 0, False
        return items

    def add(item):
        # ``item`` (a Block or MoveRun) continues the chain; yields the full windows
        nonlocal lines, count, first_run, short
        while True:
            if lines is None:
                lines = ChainLines.of(item)
            if type(item) is not MoveRun:
                lines.add_block(item)
                count += 1
                if count < min_points:
                    short.append(item)
                rest = None
            else:
                take = 1 if len(lines) >= window else window - len(lines)
                rest = None
                if take < len(item):
                    item, rest = item.split(take)
                lines.add_run(item)
                if count < min_points:
                    short += item.blocks(min_points - count)
                count += len(item)
            if len(lines) >= window and count + 1 >= min_points:
                yield ChainRun(lines, feed, before, first_run, False)
                first_run = False
                lines = None
            if rest is None:
                return
            item = rest

    for b in blocks:
        run = type(b) is MoveRun
        if not started:
            origin = b.start
            started = True
        if in_chain:
            if (run or b.fittable) and b.state.feed == feed:
                yield from add(b)
                prev = b.block(len(b) - 1) if run else b
                continue
            yield from close()
        if run and b.start is origin:
            head = b.block(0)         # a move from the assumed origin starts no chain
            yield head
            prev = head
            if len(b) == 1:
                continue
            b = b.split(1)[1]
        if run or (b.fittable and b.start is not origin):
            in_chain = True
            lines, short, count = None, [], 0
            feed = b.state.feed
            before = prev
            first_run = True
            yield from add(b)
            prev = b.block(len(b) - 1) if run else b
        else:
            yield b
            prev = b
    if in_chain:
        yield from close()
