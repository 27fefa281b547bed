"""A process pool over chains for the streaming engine (:func:`nurbspost.pipeline.stream.fit_blocks`
with ``jobs > 1``).

A chain that ends within one window does not depend on anything before or after it, nor does
a window of a longer chain (the seam rule of :mod:`.stream` cuts windows before fitting them),
so each is fitted and self-checked in a worker exactly as
:func:`~nurbspost.pipeline.stream._fit_window` would in this process. The engine hands over
whole chains and windows (their points, texts and line numbers: no Block objects are pickled)
and keeps writing everything else; this module keeps the output and the figures in input
order: pass-through lines that arrive while chains are being fitted wait in a queue behind
them, and each chain's lines and report figures are applied when it is at the head of the
queue. So the output and the report are the same bytes for any number of jobs. At most
``4 * jobs`` chains or windows are in flight (memory stays bounded by them).

Start-up: the first chain is fitted in this process, before any worker exists, so the workers
(forked on the first submit) start with the compiled kernels already loaded (numba, ~0.4 s a
process otherwise) and no worker is started for a one-chain program.

Default number of processes (:func:`default_jobs`): the cores this process may run on
(``os.sched_getaffinity``) for an input of at least :data:`POOL_MIN_BYTES`, else 1.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections import deque
from concurrent.futures import ProcessPoolExecutor

import numpy as np


POOL_MIN_BYTES = 256 * 1024
"""Smallest input (bytes) fitted by a pool by default: ~1.7x10^4 lines of a finishing raster,
8 or more chains. Below, a pool's own cost (pickling, the workers' first loads: ~0.1-0.2 s
CPU measured) is not paid back by the chains fitted beside the first (bench/bench_fit.py)."""


KERNEL_MIN_BYTES = 128 * 1024
"""Smallest input (bytes) fitted or verified with the compiled kernels (:mod:`nurbspost.core.jit`,
the same floats as the numpy code): loading them costs ~0.3 s of CPU per process, and the
first run after an install compiles them (~15 s, cached); the numpy code fits ~5x10^3 lines of
a finishing raster in less time than the loading (10^5-line raster: 5.8 s CPU with the
kernels, ~2.5x that without)."""


FORCE_KERNELS = False
"""The kernels on whatever the size (:func:`nurbspost.pipeline.warm.warm` sets it while it
compiles them on its small workload)."""


def kernels_wanted(input_bytes: int | None) -> bool:
    """Whether an input of ``input_bytes`` (None: unknown size) runs on the compiled kernels:
    from :data:`KERNEL_MIN_BYTES` on, or unknown; while they are not compiled yet
    (:func:`nurbspost.pipeline.warm.is_warm`) only from
    :data:`~nurbspost.pipeline.warm.COLD_KERNEL_MIN_BYTES` on (or unknown), and a background
    process compiles them for the next run (:func:`~nurbspost.pipeline.warm.warm_in_background`)."""
    from ..core import jit
    from . import warm

    if FORCE_KERNELS or not jit.AVAILABLE:
        return jit.AVAILABLE
    if input_bytes is not None and input_bytes < KERNEL_MIN_BYTES:
        return False
    if not warm.enabled() or warm.is_warm():
        return True
    warm.warm_in_background()
    return input_bytes is None or input_bytes >= warm.COLD_KERNEL_MIN_BYTES


@contextlib.contextmanager
def kernels_for(input_bytes: int | None):
    """The compiled kernels on for the calls inside where :func:`kernels_wanted` says so, off
    otherwise; the state before is restored after. The output is the same bytes either way."""
    from ..core import jit

    was = jit.set_enabled(kernels_wanted(input_bytes))
    try:
        yield
    finally:
        jit.set_enabled(was)


def input_size(path: str) -> int | None:
    """The size of the file ``path`` in bytes; None for ``-`` or an unreadable path."""
    if path == "-":
        return None
    try:
        return os.path.getsize(path)
    except OSError:
        return None


def usable_cores() -> int:
    """The number of cores this process may run on (its affinity mask; ``os.cpu_count()``
    where the platform has no affinity)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):   # pragma: no cover - not Linux
        return os.cpu_count() or 1


def default_jobs(input_bytes: int | None) -> int:
    """Processes fitting an input of ``input_bytes`` (None: unknown, e.g. a pipe) when the
    caller does not say: :func:`usable_cores` from :data:`POOL_MIN_BYTES` on, else 1. The
    output is the same bytes for any number (the module text)."""
    if input_bytes is None or input_bytes < POOL_MIN_BYTES:
        return 1
    return max(1, usable_cores())


class _Lite:
    """What the fit of a chain reads of its blocks (text, line number, ends, modal state)."""

    __slots__ = ("text", "line_no", "start", "end", "state")

    def __init__(self, text, line_no, start, end, state):
        self.text, self.line_no, self.start, self.end, self.state = text, line_no, start, end, state


def _pack(chain):
    blocks = chain.blocks
    if hasattr(blocks, "positions"):        # gcode.chains.ChainLines: consecutive lines
        pos, texts = blocks.positions(), list(blocks.texts)
        nos = list(range(blocks.line_no, blocks.line_no + len(texts)))
    else:
        pos = np.empty((len(blocks) + 1, 6))
        pos[0] = blocks[0].start
        pos[1:] = [b.end for b in blocks]
        texts = [b.text for b in blocks]
        nos = [b.line_no for b in blocks]
    chain.blocks = None
    return chain, pos, texts, nos


def _job(packed, final, options, nl, filename):
    from .stream import StreamResult, _fit_window, _NoPhases

    chain, pos, texts, nos = packed
    st = chain.state
    chain.blocks = [_Lite(t, n, pos[i], pos[i + 1], st) for i, (t, n) in enumerate(zip(texts, nos))]
    part = StreamResult(filename)
    lines: list = []
    _fit_window(chain, final, options, nl, lines.append, part, _NoPhases(), lambda n: None,
                False)
    return lines, part, len(texts)


def merge(res, part) -> None:
    """Add the figures of one fitted chain or window (``part``) to the stream's ``res``."""
    from .stream import _add_counts

    res.points_in += part.points_in
    res.max_deviation_mm = max(res.max_deviation_mm, part.max_deviation_mm)
    res.max_path_deviation_mm = max(res.max_path_deviation_mm, part.max_path_deviation_mm)
    res.regions.extend(part.regions)
    res.nurbs_curves += part.nurbs_curves
    res.control_points += part.control_points
    res.nurbs_blocks += part.nurbs_blocks
    if part.dialect is not None:
        res.dialect = _add_counts(res.dialect, part.dialect)


def _worker_signals() -> None:
    """A worker leaves Ctrl-C and SIGTERM to the main process (which shuts the pool down):
    SIGINT ignored, SIGTERM at its default."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class ChainPool:
    """Ordered output over a process pool (see the module text)."""

    def __init__(self, jobs: int, options, filename: str, write, res, progress):
        self.ex = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork"),
                                      initializer=_worker_signals)
        self.options, self.filename, self.write = options, filename, write
        self.res, self.progress = res, progress
        self.queue: deque = deque()
        self.in_flight = 0
        self.max_in_flight = 4 * jobs
        self.lines_written = 0
        self.warm = False       # a chain fitted in this process (see :meth:`inline`)

    def text(self, text: str) -> None:
        """A pass-through line: written now, or after the chains before it."""
        if self.queue:
            self.queue.append(text)
        else:
            self.write(text)

    def submit(self, chain, final: bool, nl: str) -> None:
        """A whole chain or a window of a long one (``final``: its last), fitted in a worker."""
        self.queue.append(self.ex.submit(_job, _pack(chain), final, self.options, nl,
                                         self.filename))
        self.in_flight += 1
        self._drain(wait=self.in_flight > self.max_in_flight)

    def inline(self, fit_window, chain, final: bool, nl: str, ph) -> int:
        """A window of a long chain, fitted here now (in order behind the queue)."""
        from .stream import StreamResult

        part = StreamResult(self.filename)
        lines: list = []
        n = fit_window(chain, final, self.options, nl, lines.append, part, ph, lambda k: None,
                       False)
        self.queue.append((lines, part, None))
        self.warm = True
        self._drain()
        return n

    def _drain(self, wait: bool = False) -> None:
        q = self.queue
        while q:
            head = q[0]
            if type(head) is str:
                self.write(q.popleft())
                continue
            if type(head) is tuple:
                lines, part, n = head
            else:
                if not head.done() and not wait:
                    return
                lines, part, n = head.result()     # a worker's error is raised here, in order
                self.in_flight -= 1
                wait = False
            q.popleft()
            merge(self.res, part)
            for line in lines:
                self.write(line)
            if n is not None:
                self.lines_written += len(lines)
                self.progress(n)

    def finish(self) -> None:
        while self.queue:
            self._drain(wait=True)

    def close(self) -> None:
        self.ex.shutdown(wait=True, cancel_futures=True)
