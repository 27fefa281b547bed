"""The streaming fit engine: a program of any length, chain by chain, in bounded memory.

:func:`fit_blocks` reads blocks as they stream by (:func:`nurbspost.gcode.reader.read_blocks`),
writes every block that is not part of a chain at once, byte for byte, and fits each chain
(:func:`nurbspost.gcode.chains.stream_items`) as soon as it ends, or window by window when it is
longer than ``window`` blocks; each window's output is checked before it is written. It
writes G06.2 and the other dialects (``g5``, ``g5.2``, ``bspline``: their context lines around
chains by :mod:`nurbspost.pipeline.dialect_output`); programs with rotary (tool) chains are
streamed by segments (:mod:`nurbspost.pipeline.rotary_stream`), programs with orientation
vectors fitted as a whole (:func:`nurbspost.pipeline.fit.fit_program_whole`).

Seam rule (chains longer than one window)
    A chain longer than ``window`` blocks is cut into windows *before* they are fitted: at the
    last corner join among the pieces the fitter plans for the window's blocks
    (:func:`~nurbspost.core.fit.piece_bounds`: its regions and their size cuts, found without
    fitting), else at its last "smooth" join (the seam is then position-continuous, not
    tangent-continuous), else at its end; the rest starts the next window. A corner join is
    position-continuous only, so the pieces on both sides do not depend on each other: each
    window is fitted on its own, as a chain whose first piece takes the seam's join, and no
    window waits for another's fit (the pool fits them in parallel, :mod:`.pool`). The chord
    tolerance of the segmenter (``chord_tol="auto"``) is estimated once, on the chain's first
    window, and used for all its windows. Chains that fit into one window are fitted exactly as
    a whole: their output does not depend on the window.

Self-check
    Each window's output is read back and checked before it is written
    (:mod:`nurbspost.pipeline.window_check`).

"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from ..core.dialect_fit import dialect_counts, plan_chain
from ..core.fit import ChainFit, FitPiece, Quantizer, fit_chain, piece_bounds
from ..core.segment import estimate_chord_tolerance
from ..gcode.chains import ChainRun, stream_items
from ..gcode.dialects import line_count, quantizer_for, writer_for
from ..gcode.fanuc import run_lines, units_scale
from ..gcode.program import chain_lines, coordinate_decimals_of
from .options import FitOptions
from .stream_state import Phases, StreamResult, _NoPhases  # noqa: F401 (re-exported)
from .window_check import (BAND_SAGITTA_MM, check_kept, measure_pieces, read_back,
                           sweep_window)

KNOT_DECIMALS = 4
"""Decimals of the knots written in G06.2 blocks."""
WINDOW = 1 << 15
"""Blocks of a chain fitted at a time (memory is bounded by this, not by the program)."""


_SMALLEST_CURVE_LINES = {"g06.2": 8, "g5": 1, "g5.2": 1, "bspline": 3}


def _line_cost(fmt: str, curve) -> int:
    """The writer's line count of ``curve`` in ``fmt`` (:func:`nurbspost.gcode.dialects.line_count`);
    ``None``: the smallest curve (cubic, 4 control points: one Bezier segment in G5)."""
    return _SMALLEST_CURVE_LINES[fmt] if curve is None else line_count(fmt, curve)


def chain_quantizer(units: str, decimals: int, fmt: str) -> Quantizer:
    """The writer's rounding for a chain in ``units`` whose coordinates get ``decimals``."""
    unit, _ = units_scale(units)
    return quantizer_for(fmt, Quantizer(decimals=decimals, unit_mm=unit,
                                        knot_decimals=KNOT_DECIMALS))


# lines a dialect writes around a chain with curves (the path-control line before it and the
# program's own mode restated after it, gcode.program.output_lines); charged to every run of
# curves, which over-counts chains of several runs: never bigger still holds
_CHAIN_CONTEXT_LINES = {"g06.2": 0, "g5": 2, "g5.2": 2, "bspline": 2}


def fit_points(points, state, feed, quantizer: Quantizer, options: FitOptions, *,
               on_piece=None, chord_tol="auto", texts=None) -> ChainFit:
    """Fit one chain's cutter ``points`` (its first block's modal ``state``, its ``feed``) as
    ``options`` say, pieces planned for the output dialect (:func:`plan_chain`); with the
    chain's line ``texts``, runs of curves not shorter in bytes than those lines stay G01
    (:func:`.never_bigger.drop_bigger_runs`, unless ``options.allow_growth``)."""
    import functools

    chain_run_lines = run_lines(state.distance == "G91") + _CHAIN_CONTEXT_LINES[options.format]
    fit = fit_chain(
        points, options.work_tol, method=options.method, quantizer=quantizer,
        parameters=options.parameters, feed=feed, min_radius=options.min_radius,
        normal_accel=options.normal_accel, max_shift=options.max_shift,
        contour_tol=options.work_contour_tol, allow_growth=options.allow_growth,
        line_cost=functools.partial(_line_cost, options.format),
        run_lines=chain_run_lines, chord_tol=chord_tol, on_piece=on_piece,
        join_smooth=options.format == "g06.2")  # G06.2 takes repeated interior knots
    # what the dialect can write: G01 fallbacks, G5.2 uniform refits
    cap = None if chord_tol == "auto" else max(options.work_tol, chord_tol or 0.0)
    fit = plan_chain(points, fit, options.format, options.work_tol, quantizer,
                     xy_plane=state.plane == "G17", sagitta_cap=cap,
                     contour_tol=options.work_contour_tol,
                     line_cost=None if options.allow_growth else _kind_line_cost,
                     run_lines=chain_run_lines)
    if texts is not None and not options.allow_growth:
        from .never_bigger import drop_bigger_runs

        fit = drop_bigger_runs(points, fit, texts, state, feed, fmt=options.format,
                               tol=options.tol, decimals=quantizer.decimals,
                               knot_decimals=KNOT_DECIMALS)
    return fit


def _kind_line_cost(kind: str, curve) -> int:
    """Lines of ``curve`` written as ``kind`` (``g5``/``g5.2``, for :func:`plan_chain`)."""
    from ..gcode.linuxcnc import g5_2_line_count, g5_line_count

    return g5_2_line_count(curve) if kind == "g5.2" else g5_line_count(curve)


class NeedsWholeProgram(Exception):
    """Raised by :func:`fit_blocks` (``whole_on_rotary``) at the first G01 move with rotary
    words (the caller streams the program again by segments, :mod:`.rotary_stream`), and by
    :func:`~nurbspost.pipeline.rotary_stream.fit_rotary_blocks` at a line with an orientation
    vector (fitted whole, :func:`nurbspost.pipeline.fit.fit_program_whole`)."""


def _states_vector(text: str) -> bool:
    """A line with an orientation vector (``A3=``): such programs are fitted whole."""
    from ..gcode.verify import _states_vector as states

    return "=" in text and states(text)


def _newline(text: str) -> str | None:
    """The line end of a line (``\r\n``, ``\n``, or ``\r`` in a file of classic Mac lines,
    which the reader splits after ``\r``); None for a line without one (the last)."""
    if text[-1:] == "\n":
        return "\r\n" if text[-2:] == "\r\n" else "\n"
    return "\r" if text[-1:] == "\r" else None


def _has_rotary_move(b) -> bool:
    t = b.text
    if b.motion != "G1" or not ("A" in t or "B" in t or "C" in t or "a" in t or "b" in t
                                or "c" in t):
        return False
    return any(w.letter in "ABC" for w in b.words)


class _Chain:
    """The chain being read: its pending blocks and what is fixed at its start."""

    def __init__(self, run: ChainRun, index: int):
        self.blocks = run.blocks.copy()     # gcode.chains.ChainLines: arrays, no Block per line
        self.feed = run.feed
        self.index = index
        first = run.blocks[0]
        texts = ([run.before.text] if run.before is not None else []) + [b.text for b in run.blocks[:9]]
        self.state = first.state
        # the block before and the first ones; each window adds its own (_fit_window)
        self.decimals = coordinate_decimals_of(texts, first.state.units)
        self.quantizer = None       # set by the engine (depends on the output dialect)
        self.first_line = first.line_no
        self.first_index = first.index
        self.chord_tol = None       # fixed on the first window of a windowed chain
        self.windowed = False
        self.seam_join = None       # join of the first piece of the next window
        self.all_points = []        # (points, fit) per window, kept only with keep_fits
        self.before_text = None     # the text of the block before the pending window


def _points(blocks) -> np.ndarray:
    if hasattr(blocks, "points"):           # gcode.chains.ChainLines
        return blocks.points()
    pts = np.empty((len(blocks) + 1, 3))
    pts[0] = blocks[0].start[:3]
    pts[1:] = [b.end[:3] for b in blocks]
    return pts


def fit_blocks(blocks, filename: str, options: FitOptions, write, *, on_progress=None,
               phases=None, window: int = WINDOW, keep_fits: bool = False,
               units=None, whole_on_rotary: bool = False, jobs: int = 1,
               regions=None) -> StreamResult:
    """Fit the chains of a stream of blocks and ``write(text)`` the output as it is made.

    Parameters
    ----------
    blocks : iterable of Block
        The program's blocks in order (:func:`~nurbspost.gcode.reader.read_blocks`).
    filename : str
        Names the input in messages and in the report.
    options : FitOptions
    write : callable
        Called with consecutive pieces of the output text.
    on_progress : callable, optional
        Called with the number of cutter points of each fitted piece or window.
    phases : Phases, optional
        Collects the wall time of reading, fitting, checking and writing.
    window : int
        Largest number of a chain's blocks fitted at a time (see the module text).
    keep_fits : bool
        Keep ``(Chain, ChainFit)`` for every chain in :attr:`StreamResult.fits` (memory grows
        with the program; for whole-program callers).
    units : callable, optional
        Returns the program's units (``"G20"`` once any block selected inch) after the last block.
    whole_on_rotary : bool
        Raise :class:`NeedsWholeProgram` at the first G01 move with rotary words (the caller
        then fits the program as a whole; a chain never has rotary words), and, in other
        formats than G06.2, at the first line with an orientation vector (``A3=``: BSPLINE
        writes those chains as dual curves, :mod:`nurbspost.gcode.orient`).
    jobs : int
        Processes fitting chains at once (:mod:`nurbspost.pipeline.pool`); 1 fits in this
        process. The output is the same bytes for any ``jobs``: a chain that fits in one window
        is fitted and checked in a worker, everything is written in input order. G06.2 only:
        the other dialects are fitted in this process (their context lines need each chain's
        fit before the lines ahead of it are written).
    regions : list-like, optional
        Receives the report's region entries (``append``/``extend``), e.g. a
        :class:`~nurbspost.pipeline.regions.RegionLog` that keeps them on disk; default a list.

    Raises
    ------
    InputError
        The input is not a valid program (nothing after that point is written).
    FitCheckError
        A window's output cannot be read back (an internal error; never happens for a valid fit).
    """
    ph = phases or _NoPhases()
    res = StreamResult(filename)
    if regions is not None:
        res.regions = regions
    nl = None
    n_out = 0
    chain = None
    progress = on_progress or (lambda n: None)
    pool = None
    dout = None
    if options.format != "g06.2":      # context lines around chains (pipeline/dialect_output.py)
        from .dialect_output import DialectOutput
        dout = DialectOutput(options.format, options.tol, write)
        emit = write
    elif jobs > 1 and not keep_fits:
        from .pool import ChainPool
        pool = ChainPool(jobs, options, filename, write, res, progress)
        emit = pool.text
    else:
        emit = write
    it = iter(stream_items(blocks, window=window))
    try:
        ph.enter("read")
        while True:
            try:
                item = next(it)
            except StopIteration:
                break
            if type(item) is not ChainRun:
                if whole_on_rotary and (_has_rotary_move(item) or
                                        (options.g93_to_g94 and item.motion == "G1"
                                         and item.state.feed_mode == "G93") or
                                        (dout is not None and _states_vector(item.text))):
                    raise NeedsWholeProgram(item.line_no)
                res.input_lines += 1
                text = item.text
                if nl is None:
                    nl = _newline(text)
                ph.enter("write")
                if dout is None:
                    emit(text)
                else:
                    dout.block(item)
                n_out += 1
                ph.enter("read")
                continue
            run = item
            if whole_on_rotary and dout is not None:
                for b in run.blocks:
                    if _states_vector(b.text):
                        raise NeedsWholeProgram(b.line_no)
            res.input_lines += len(run.blocks)
            if nl is None:
                for b in run.blocks:
                    nl = _newline(b.text)
                    if nl is not None:
                        break
            if run.first:
                chain = _Chain(run, res.chains)
                chain.quantizer = chain_quantizer(chain.state.units, chain.decimals,
                                                  options.format)
                res.chains += 1
            else:
                chain.blocks.extend(run.blocks)
            if run.last and not len(chain.blocks):   # a window ended the chain exactly
                if keep_fits:
                    _keep_whole_chain(chain, res)
                chain = None
            elif run.last or len(chain.blocks) >= window:
                ph.enter("fit")
                final = run.last
                part = chain if final else _cut_window(chain, options)
                if pool is not None and pool.warm:
                    pool.submit(part, final, nl or "\n")   # fitted in a worker
                elif pool is not None:
                    n_out += pool.inline(_fit_window, part, final, nl or "\n", ph)
                else:
                    n_out += _fit_window(part, final, options, nl or "\n", emit, res, ph,
                                         progress, keep_fits, dout)
                if final:
                    chain = None
            ph.enter("read")
        if pool is not None:
            ph.enter("fit")
            pool.finish()
            n_out += pool.lines_written
        if dout is not None:
            dout.flush()
            n_out += dout.extra
    finally:
        if pool is not None:
            pool.close()
    ph.enter(None)
    res.output_lines = n_out
    if units is not None:
        res.units = units()
    return res


def _cut_window(chain: _Chain, options: FitOptions) -> _Chain:
    """The first window of ``chain``'s pending blocks, cut off at its seam (see the module
    text; found from the chain's planned pieces, :func:`~nurbspost.core.fit.piece_bounds`,
    before any fit, so every window can be fitted on its own, in any process): a copy of
    ``chain`` holding the window's blocks, while ``chain`` keeps the rest and the seam's join.
    The chain's chord tolerance is estimated here, on its first window."""
    blocks = chain.blocks
    points = _points(blocks)
    if chain.chord_tol is None:
        chain.chord_tol = estimate_chord_tolerance(points) if len(points) >= 3 else 0.0
    cut, seam = _seam(piece_bounds(points, options.work_tol, chord_tol=chain.chord_tol),
                      len(blocks))
    part = copy.copy(chain)
    part.blocks = blocks[:cut]
    chain.blocks = blocks[cut:]
    if cut:
        chain.before_text = blocks[cut - 1].text
    chain.seam_join, chain.windowed = seam, True
    return part


def _fit_window(chain: _Chain, final: bool, options: FitOptions, nl: str, write, res, ph,
                progress, keep_fits, dout=None) -> int:
    """Fit the blocks of ``chain`` (a whole chain, or a window cut by :func:`_cut_window`;
    ``final``: the chain's last), check and write the output (through ``dout``, a
    :class:`.dialect_output.DialectOutput`, for other dialects than G06.2); returns the number
    of chain lines written."""
    ph.enter("fit")
    blocks = chain.blocks
    points = _points(blocks)
    whole = final and not chain.windowed
    texts = list(blocks.texts) if hasattr(blocks, "texts") else [b.text for b in blocks]
    if chain.before_text is not None:   # a later window: the block that reaches its start
        texts.append(chain.before_text)
    decimals = max(chain.decimals, coordinate_decimals_of(texts, chain.state.units))
    if decimals != chain.decimals:      # a block inside the chain writes more decimals
        chain.decimals = decimals
        chain.quantizer = chain_quantizer(chain.state.units, decimals, options.format)
    chord_tol = "auto" if whole else chain.chord_tol
    fit = fit_points(points, chain.state, chain.feed, chain.quantizer, options,
                     on_piece=progress if whole else None, chord_tol=chord_tol,
                     texts=texts[:len(blocks)])
    pieces = list(fit.pieces)
    if chain.seam_join is not None and pieces:
        pieces[0] = replace(pieces[0], join=chain.seam_join)
    cut = len(blocks)
    out_blocks = blocks
    out_points = points
    fit = ChainFit(tuple(pieces))
    fit, lines, dev, path_dev = _checked_output(chain, out_blocks, out_points, fit, options, nl,
                                                res.filename, ph)
    if not whole:
        progress(cut)
    ph.enter("write")
    if dout is None:
        for line in lines:
            write(line)
    else:
        dout.chain(lines, any(p.curve is not None for p in fit.pieces), chain.state.units, nl,
                   not chain.all_points, final)
    # figures
    res.points_in += cut + (1 if not chain.windowed else 0)     # a chain's first point once
    res.max_deviation_mm = max(res.max_deviation_mm, dev)
    res.max_path_deviation_mm = max(res.max_path_deviation_mm, path_dev)
    for piece in fit.pieces:
        res.regions.append({"chain": chain.index, "first_line": chain.first_line,
                            "join": piece.join, **piece.stats})
        c = piece.curve
        if c is not None:
            res.nurbs_curves += 1
            res.control_points += c.n_control
            res.nurbs_blocks += c.n_control + c.order
    res.dialect = _add_counts(res.dialect, dialect_counts([fit], options.format))
    chain.all_points.append((out_points, fit) if keep_fits else True)
    if final and keep_fits:
        _keep_whole_chain(chain, res)
    return len(lines)


def _add_counts(total, counts):
    if total is None:
        return counts
    written = dict(total["written"])
    for k, v in counts["written"].items():
        written[k] = written.get(k, 0) + v
    return dict(total, written=written, fallback_g01=total["fallback_g01"] + counts["fallback_g01"],
                fallback_g5=total["fallback_g5"] + counts["fallback_g5"])


def _seam(bounds, n_blocks: int) -> tuple[int, str | None]:
    """``(cut, join)``: a window of ``n_blocks`` blocks whose planned pieces are ``bounds``
    (``(first point, last point, join)``) ends at block ``cut``, where the next window starts
    with ``join``: the last corner join, else the last smooth one, else the window's end (see
    the module text)."""
    for kind in ("corner", "smooth"):
        for a, _, join in reversed(bounds[1:]):
            if join == kind:
                return a, kind
    return n_blocks, None


def _keep_whole_chain(chain: _Chain, res: StreamResult) -> None:
    from ..gcode.model import Chain

    parts = chain.all_points
    offset, pieces, pts = 0, [], []
    for i, (p, fit) in enumerate(parts):
        pts.append(p if i == 0 else p[1:])
        pieces += [replace(pc, start=pc.start + offset, end=pc.end + offset) for pc in fit.pieces]
        offset += len(p) - 1
    points = np.vstack(pts)
    res.fits.append((Chain(chain.first_index, chain.first_index + offset - 1, points, chain.feed),
                     ChainFit(tuple(pieces))))


def _checked_output(chain, blocks, points, fit, options, nl, filename, ph=None):
    """``(fit, lines, max_point_dev, max_path_dev)``: the window's output lines after the
    self-check (:mod:`.window_check`; pieces that fail it turned back into G01). Making the
    lines is the ``write`` phase of ``ph``, reading them back and measuring the ``check``."""
    ph = ph or _NoPhases()
    fmt = options.format
    ph.enter("write")
    lines = list(chain_lines(blocks, points, chain.feed, fit, nl=nl, decimals=chain.decimals,
                             knot_decimals=KNOT_DECIMALS, writer=writer_for(fmt, options.tol)))
    ph.enter("check")
    if not any(p.curve is not None for p in fit.pieces):   # the output is the blocks themselves
        check_kept(blocks, fit, lines, nl, filename)
        return fit, lines, 0.0, 0.0
    written, passed, out = read_back(lines, blocks[0], chain.state, filename, fmt)
    check_kept(blocks, fit, passed, nl, filename)
    if fmt == "g06.2":
        failing, dev, path_dev = measure_pieces(fit, written, points, options.tol, options.band)
    else:
        ok, dev, path_dev = sweep_window(points, out, options.tol, options.band)
        failing = {} if ok else {i: dev for i, p in enumerate(fit.pieces) if p.curve is not None}
    if not failing:
        return fit, lines, dev, path_dev
    new = []
    for i, piece in enumerate(fit.pieces):
        if i in failing:
            stats = dict(piece.stats, kept_g01="self-check",
                         self_check_um=round(1e3 * failing[i], 3))
            piece = FitPiece(piece.start, piece.end, None, 0.0, piece.join, stats)
        new.append(piece)
    fit = ChainFit(tuple(new))
    lines = list(chain_lines(blocks, points, chain.feed, fit, nl=nl, decimals=chain.decimals,
                             knot_decimals=KNOT_DECIMALS, writer=writer_for(fmt, options.tol)))
    if any(p.curve is not None for p in fit.pieces):
        check_kept(blocks, fit, read_back(lines, blocks[0], chain.state, filename, fmt)[1], nl,
                   filename)
    else:
        check_kept(blocks, fit, lines, nl, filename)
    if fmt != "g06.2":
        dev = path_dev = 0.0
    return fit, lines, dev, path_dev
