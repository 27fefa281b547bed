"""Programs with rotary (tool) chains, streamed: segment by segment, each chain checked alone.

:func:`fit_rotary_blocks` is the streaming counterpart of
:func:`nurbspost.pipeline.fit.fit_program_whole` for programs with A/B/C moves
(:func:`nurbspost.gcode.rotary.find_tool_chains`). It reads the blocks as they come and cuts
the program into *segments* of at least ``segment`` blocks; each segment is fitted by the
whole-program functions (:func:`~nurbspost.pipeline.fit.fit_chains`,
:func:`~nurbspost.gcode.program.output_lines`) as if it were the program, and its output is
written before the next segment is read. Memory is bounded by the segment and its longest
chain, not by the program.

Cut rule
    A segment ends before a block that moves (``motion`` not None) and that no chain can hold
    (neither ``fittable``, the three-axis chains' rule, nor eligible for a tool chain,
    ``gcode.rotary._eligible``), and not inside a multi-block curve of the input
    (``gcode.program.inside_curve``): a rapid, say. So every chain (three-axis or tool chain) lies
    in one segment with the block before it (the rotary decimals and coordinate decimals read
    it), and the search of a dialect's context line for the move into a chain
    (``output_lines``) stops at that moving block, as it does in the whole program. The
    segment is told what the whole program would know there: its start position object (the
    reader's assumed origin, ``find_chains``), the rotary axes stated before it
    (``gcode.rotary.rotary_statements``), the program's line end and the path-control
    statement in force (dialects). Hence the output is the same bytes as the whole-program
    path's whenever the checks pass in both (tested on generated programs and the corpus).

Self-check, per chain
    Each chain with a curve is written (``chain_lines``, the lines ``output_lines`` writes for
    it), read back by the project's reader after a prefix that puts it where the chain starts
    (units, feed mode, distance mode and the exact position, rotary axes included), and
    measured piece by piece against its own cutter points (:func:`~nurbspost.pipeline.
    tool_check.piece_self_check`: tip within ``tol``, contour band, rotary promises, kept
    lines in order), with the whole path's fallbacks (:func:`~nurbspost.pipeline.fit.
    checked_fits`): failing pieces stay G01, then a chain's rotary curves. Other formats than
    G06.2 and BSPLINE (their tool chains all stay G01) sweep the chain's output against its
    input (:func:`~nurbspost.gcode.verify.verify_programs`) as the whole path does. Blocks
    outside chains are written as read.

Orientation-vector programs (``A3=`` ...) raise :class:`~nurbspost.pipeline.stream.
NeedsWholeProgram`: their chains are found with modal orientation state over the whole
program (:func:`nurbspost.gcode.orient.find_vector_chains`), which stays whole.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from ..core.errors import FitCheckError, InputError
from ..gcode.dialects import writer_for
from ..gcode.model import Program
from ..gcode.program import (_last_path_statement, chain_lines, coordinate_decimals,
                             inside_curve, output_lines)
from ..gcode.reader import read_program
from ..gcode.rotary import _eligible, rotary_statements
from ..gcode.verify import verify_programs
from .options import FitOptions
from .stream import KNOT_DECIMALS, NeedsWholeProgram, _states_vector
from .stream_state import _NoPhases

SEGMENT = 1 << 12
"""Blocks read before a segment may end (at the next cut, see the module text)."""


def _cuts(b, prev) -> bool:
    """Whether a segment may end before block ``b``, after block ``prev`` (see the module
    text; never inside a multi-block curve of the input, whose lines stay together)."""
    return (b.motion is not None and not b.fittable and not _eligible(b)
            and not inside_curve(prev))


def _num(v: float) -> str:
    """``v`` written exactly (the shortest digits that read back as the same float)."""
    return np.format_float_positional(float(v), unique=True, trim="-")


def chain_prefix(block, nl: str = "\n") -> list:
    """Lines that put the reader where the chain of first block ``block`` starts: its units,
    feed mode, distance mode and exact position (X Y Z in mm, the known rotary axes)."""
    st = block.state
    pos = block.start
    words = " ".join(f"{a}{_num(v)}" for a, v in zip("XYZABC", pos) if v == v)
    out = ["G21 G90 G94 G17" + nl, f"G00 {words}" + nl]
    if st.units == "G20":
        out.append("G20" + nl)
    if st.feed_mode == "G93":
        out.append("G93" + nl)
    out.append(("G91 G01" if st.distance == "G91" else "G01") + nl)
    return out


class _Report:
    """The whole-path report (:func:`~nurbspost.pipeline.fit.fit_report`), summed over the
    segments."""

    def __init__(self, regions):
        self.sums = dict(input_lines=0, output_lines=0, chains=0, points_in=0, nurbs_blocks=0,
                         nurbs_curves=0, control_points=0)
        self.max = dict(max_deviation_mm=0.0, max_path_deviation_mm=0.0,
                        max_angle_deviation_deg=0.0)
        self.regions = regions
        self.tool_chains: list = []
        self.dialect = None
        self.first = None

    def add(self, rep: dict) -> None:
        from .stream import _add_counts

        chains = self.sums["chains"]
        for k in self.sums:
            self.sums[k] += rep[k]
        for k in self.max:
            self.max[k] = max(self.max[k], rep[k])
        self.regions.extend(dict(r, chain=r["chain"] + chains) for r in rep["regions"])
        self.tool_chains.extend(rep["tool_chains"])
        self.dialect = _add_counts(self.dialect, rep["dialect"])
        if self.first is None:
            self.first = rep

    def report(self, units: str) -> dict:
        rep = dict(self.first)
        rep.update(self.sums, **self.max, regions=self.regions, tool_chains=self.tool_chains,
                   dialect=self.dialect, units=units)
        return rep


def fit_rotary_blocks(blocks, filename: str, options: FitOptions, write, *, on_progress=None,
                      phases=None, units=None, regions=None, segment: int | None = None,
                      keep_fits: bool = False) -> tuple[dict, list]:
    """Fit a program with tool chains from its stream of ``blocks`` (the line path's,
    :func:`~nurbspost.gcode.reader.read_blocks`) and ``write(line)`` the output as it is made
    (see the module text). Returns ``(report, fits)``: the report of
    :func:`~nurbspost.pipeline.fit.fit_program_whole` (``seconds`` 0; ``regions`` into
    ``regions``, a list by default) and, with ``keep_fits``, the ``(chain, ChainFit)`` pairs
    with their chains' block indices in the whole program.

    Raises NeedsWholeProgram at a line with an orientation vector; InputError, FitCheckError
    as the whole path.
    """
    from .fit import fit_chains, fit_report

    ph = phases or _NoPhases()
    segment = SEGMENT if segment is None else segment
    acc = _Report([] if regions is None else regions)
    writer = writer_for(options.format, options.tol)
    st = SimpleNamespace(nl=None, stated=None, origin=None, offset=0, fits=[],
                         rotary_stated=frozenset())
    progress = on_progress

    def flush(buf):
        seg = Program(filename, buf, "G21")
        seg.origin = st.origin
        seg.rotary_stated = st.rotary_stated      # rotary axes stated in earlier segments
        if st.nl is None and any(b.text[-1:] in "\r\n" for b in buf):
            from ..gcode.program import newline_of

            st.nl = newline_of(seg)
        ph.enter("fit")
        fits = fit_chains(seg, options, progress)
        ph.enter("check")
        figs = SimpleNamespace(max_point_deviation_mm=0.0, max_path_deviation_mm=0.0,
                               max_angle_deviation_deg=0.0)
        out = []
        for chain, fit in fits:
            if any(p.curve is not None for p in fit.pieces):
                fit, check = _checked_chain(seg, chain, fit, options, writer, st.nl or "\n")
                for k in vars(figs):
                    setattr(figs, k, max(getattr(figs, k), getattr(check, k, 0.0)))
            out.append((chain, fit))
        ph.enter("write")
        n = 0
        for line in output_lines(seg, out, knot_decimals=KNOT_DECIMALS, writer=writer,
                                 nl=st.nl, stated=st.stated):
            write(line)
            n += 1
        if writer is not None:
            st.stated = _last_path_statement(buf, writer.fmt, st.stated)
        acc.add(fit_report(seg, out, options, figs, n))
        if keep_fits:
            st.fits += [(replace(c, first=c.first + st.offset, last=c.last + st.offset), f)
                        for c, f in out]
        st.offset += len(buf)
        st.rotary_stated = rotary_statements(buf, st.rotary_stated)[1]
        ph.enter("read")

    buf: list = []
    ph.enter("read")
    for b in blocks:
        if st.origin is None:
            st.origin = b.start
        if "=" in b.text and _states_vector(b.text):
            raise NeedsWholeProgram(b.line_no)
        if len(buf) >= segment and _cuts(b, buf[-1]):
            flush(buf)
            buf = []
        buf.append(b)
    if buf or not acc.first:
        flush(buf)
    ph.enter(None)
    return acc.report(units() if units is not None else "G21"), st.fits


def _checked_chain(seg, chain, fit, options: FitOptions, writer, nl: str):
    """``(fit, check)`` of one chain of the segment ``seg`` after its own self-check and the
    whole path's fallbacks (see the module text)."""
    from .fit import ROTARY_FORMATS, checked_fits
    from .tool_check import piece_self_check

    mini = Program(seg.filename, seg.blocks[chain.first:chain.last + 1], "G21")
    c0 = replace(chain, first=0, last=chain.last - chain.first)
    decimals = coordinate_decimals(seg, chain)
    pre = chain_prefix(mini.blocks[0], "\r" if nl == "\r" else "\n")

    def assemble(fits):
        lines = list(chain_lines(
            mini.blocks, chain.points, chain.feed, fits[0][1], nl=nl, decimals=decimals,
            knot_decimals=KNOT_DECIMALS, writer=writer, axes=getattr(chain, "axes", "XYZ"),
            g93=getattr(chain, "g93", False),
            rotary_decimals=getattr(chain, "rotary_decimals", 3)))
        try:
            prog = read_program("".join(pre + lines), "<fitted output>")
        except InputError as exc:
            raise FitCheckError(f"{seg.filename}: self-check could not read the output "
                                f"back ({exc}); nothing written") from exc
        fitted = Program("<fitted output>", prog.blocks[len(pre):], prog.units)
        check = None
        if options.format in ROTARY_FORMATS:
            check = piece_self_check(mini, fits, fitted, options.tol, options.band,
                                     options.angle_tol)
        if check is None:
            check = verify_programs(mini, fitted, options.tol, options.band,
                                    angle_tol=options.angle_tol)
        return "".join(lines), fitted, check

    fits, _, _, check = checked_fits([(c0, fit)], assemble, options, seg.filename)
    return fits[0][1], check
