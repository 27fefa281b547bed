"""The cutting path of a program for ``nurbspost analyze`` (:mod:`nurbspost.pipeline.analyze`).

The program is cut into **cutting runs**: maximal sequences of feed moves (G01/G02/G03 and
G06.2 curves, each with its own programmed feed) that follow each other without a stop.
Every run is scheduled rest to rest by :mod:`nurbspost.core.feed` (so each run boundary is an
exact stop). A run ends at

* a rapid (G00) or any other non-feed motion (canned cycles, probing, unknown motion codes),
* a feed move between unknown coordinates (after G28, G53, a work offset change, ...),
* a non-motion block with an M word (spindle, coolant, tool change, optional / program stop)
  or with a G code that stops motion (G04 dwell, G28/G30 homing, G53, G10),
* a jump in position between two feed moves (G92 / G52 frame changes), more than 1 um.

Comments and blocks that only set modal state or words (``F``, ``S``, ``G17``, ``G90``, ...)
do not stop the motion. **Rapids are excluded** from the cycle time: it is the cutting time
only (rapid moves are counted and their length reported, ``rapid_moves`` /
``rapid_length_mm``, but not timed: their speed is a machine setting, not part of the
comparison). Dwell times are not added either.

"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.curve import NurbsCurve
from ..core.errors import InputError
from ..core.path import Arc, Line
from ..gcode.verify import FEED_MOTIONS

CURVE_BODY_MOTIONS = frozenset({"G6.2", "G5.2", "BSPLINE"})
"""Motions of the blocks inside a multi-block curve (G06.2, LinuxCNC G5.2 .. G5.3, Sinumerik
BSPLINE): they carry no element of their own, and the run goes on through them."""
STOP_GCODES = frozenset({"G4", "G28", "G28.1", "G30", "G30.1", "G53", "G10"})
"""G codes of a non-motion block that stop the motion (dwell, homing, machine coordinates, offsets)."""
GAP_MM = 1e-3
"""A feed move starting farther than this from the previous end starts a new run."""


@dataclass
class CuttingRun:
    """Consecutive feed moves scheduled rest to rest."""

    elements: list = field(default_factory=list)
    feeds: list = field(default_factory=list)        # mm/min, one per element
    lines: list = field(default_factory=list)        # source line number per element
    rotary: tuple | None = None   # (slope_max, slope_in, slope_out) (n, 3) deg/mm, or None

    @property
    def only_lines(self) -> bool:
        return all(type(e) is Line for e in self.elements)

    @property
    def first_line(self) -> int:
        return self.lines[0]

    @property
    def last_line(self) -> int:
        return self.lines[-1]


@dataclass
class CuttingPath:
    runs: list
    rapid_moves: int = 0
    rapid_length_mm: float = 0.0
    counts: dict = field(default_factory=dict)       # elements by kind


def _element_length(e) -> float:
    return float(e.length())


def _feed_mm_min(program, b, e, length) -> float:
    st = b.state
    f = st.feed
    if f is None or not f > 0:
        raise InputError(program.filename, b.line_no, "feed move without a feed rate (no F word so far)" if f is None else f"feed move with a non-positive feed rate F{f:g}")
    if st.feed_mode == "G93":  # inverse time: the move takes 1/F minutes
        return float(f) * length
    if st.feed_mode == "G95":
        raise InputError(program.filename, b.line_no,
                         "feed per revolution (G95) cannot be timed without a spindle model")
    return float(f)


def _is_stop_block(b) -> bool:
    for w in b.words:
        if w.letter == "M":
            return True
        if w.letter == "G" and w.text and f"G{float(w.value):g}" in STOP_GCODES:
            return True
    return False


def cutting_path(program) -> CuttingPath:
    """The cutting runs of ``program`` (see the module documentation for where runs end)."""
    runs = []
    cur = CuttingRun()
    prev_end = None
    path = CuttingPath(runs)
    counts = {"lines": 0, "arcs": 0, "nurbs": 0}

    def flush():
        nonlocal cur, prev_end
        if cur.elements:
            runs.append(cur)
        cur = CuttingRun()
        prev_end = None

    for b in program.blocks:
        m = b.motion
        if m is None:
            if _is_stop_block(b):
                flush()
            continue
        if m not in FEED_MOTIONS:
            if m == "G0":
                path.rapid_moves += 1
                if b.element is not None:
                    path.rapid_length_mm += _element_length(b.element)
            flush()
            continue
        e = b.element
        if e is None:
            if m in CURVE_BODY_MOTIONS:  # a control point / knot block inside a curve: the
                continue                 # block that ends the curve has it
            flush()  # a feed move between unknown coordinates
            continue
        L = _element_length(e)
        if L <= 1e-12:
            continue
        start = np.asarray(e.start, float)[:3]
        if prev_end is not None and float(np.linalg.norm(start - prev_end)) > GAP_MM:
            flush()
        cur.elements.append(e)
        cur.feeds.append(_feed_mm_min(program, b, e, L))
        cur.lines.append(b.line_no)
        counts["nurbs" if isinstance(e, NurbsCurve) or hasattr(e, "curve") else "arcs" if isinstance(e, Arc) else "lines"] += 1
        prev_end = np.asarray(e.end, float)[:3]
    flush()
    path.counts = counts
    return path
