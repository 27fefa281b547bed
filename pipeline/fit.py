"""Fit orchestration: read chains, fit them, assemble the output, check it, report.

:func:`fit_program` is the library call behind ``nurbspost fit``: nothing it returns has failed
the independent self-check. A piece whose written curve fails it stays G01
(:func:`drop_failing_pieces`); what still fails (a lost line) raises :class:`FitCheckError`.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

from ..core.distance import Segments, path_polylines, points_to_polylines, polyline_deviation
from ..core.errors import FitCheckError, InputError
from ..core.fit import Quantizer
from ..core.rotary import fit_tool_chain
from ..core.orient import fit_dual_chain
from ..core.fit import ChainFit
from dataclasses import replace
from ..gcode.orient import VectorChain, find_vector_chains
from ..gcode.fanuc import units_scale
from ..core.dialect_fit import dialect_counts
from ..gcode.dialects import quantizer_for, writer_for
from ..gcode.program import coordinate_decimals, output_lines
from ..gcode.reader import Program, find_chains, read_program
from ..gcode.rotary import find_tool_chains, overlaps
from ..gcode.verify import BISECTION_MM, RESOLUTION_MM, verify_programs
from .options import FitOptions
from .report import REPORT_SCHEMA
from .stream import KNOT_DECIMALS, NeedsWholeProgram, fit_blocks, fit_points



@dataclass
class FitResult:
    """What :func:`fit_program` made: the output ``text`` (checked), the ``report`` (JSON-able
    figures) and the ``fits`` as ``(chain, ChainFit)`` pairs in program order."""

    text: str
    report: dict
    fits: list = field(default_factory=list)

    def report_json(self) -> str:
        return json.dumps(self.report, indent=2, sort_keys=True) + "\n"


def fit_chains(program: Program, options: FitOptions, on_progress=None) -> list:
    """``(chain, ChainFit)`` for every chain of ``program``; ``on_progress(n)`` is called with
    the number of cutter points of each fitted piece (for a progress bar)."""
    fitted_tools = [t for t in _tool_chains_cached(program, options) if t.decision != "keep"]
    chains = [c for c in find_chains(program) if not overlaps(c, fitted_tools)]
    chains = sorted(chains + fitted_tools, key=lambda c: c.first)
    fits = []
    for chain in chains:
        state = program.blocks[chain.first].state
        unit, _ = units_scale(state.units)
        quantizer = quantizer_for(options.format, Quantizer(
            decimals=coordinate_decimals(program, chain), unit_mm=unit,
            knot_decimals=KNOT_DECIMALS))
        if isinstance(chain, VectorChain):
            fit = fit_dual_chain(
                chain.points, chain.vectors, options.work_tol, options.angle_tol,
                quantizer=quantizer, method=options.method, parameters=options.parameters,
                feed=chain.feed, min_radius=options.min_radius,
                normal_accel=options.normal_accel, max_shift=options.max_shift,
                contour_tol=options.work_contour_tol, on_piece=on_progress)
            fit = ChainFit(tuple(replace(p, stats=dict(p.stats, ori_restore=chain.ori_mode))
                                 if p.curve is not None else p for p in fit.pieces))
            fits.append((chain, fit))
            continue
        if len(getattr(chain, "axes", "XYZ")) > 3:
            fit = fit_tool_chain(
                chain.points, options.work_tol, options.angle_tol, quantizer=quantizer,
                rotary_decimals=chain.rotary_decimals,
                method=options.method, parameters=options.parameters, feed=chain.feed,
                min_radius=options.min_radius, normal_accel=options.normal_accel,
                max_shift=options.max_shift, contour_tol=options.work_contour_tol,
                on_piece=on_progress, static_only=chain.decision == "fit-static")
            fits.append((chain, fit))
            continue
        fit = fit_points(chain.points, state, chain.feed, quantizer, options,
                         on_piece=on_progress,
                         texts=[b.text for b in program.blocks[chain.first:chain.last + 1]])
        fits.append((chain, fit))
    return fits


def tool_chains_of(program: Program, options: FitOptions) -> list:
    """The chains with rotary words (:func:`nurbspost.gcode.rotary.find_tool_chains`) and
    their decisions; G06.2 and Sinumerik BSPLINE write rotary axes in their curve blocks, the
    LinuxCNC formats keep them all as G01 (LinuxCNC 2.9 rejects G5/G5.2 with A, B or C)."""
    chains = find_tool_chains(program, five_axis_nurbs=options.five_axis_nurbs,
                              g93_to_g94=options.g93_to_g94)
    vector_chains = find_vector_chains(program, options.format)
    if options.format not in ROTARY_FORMATS:
        for t in chains:
            if t.decision != "keep":
                t.decision, t.reason = "keep", f"rotary chains are written as G06.2 or " \
                    f"BSPLINE only, not --format {options.format}"
    if vector_chains:
        # a block of a vector chain is never a rotary one (machine axes stand still there)
        chains = sorted(chains + vector_chains, key=lambda c: c.first)
    return chains


ROTARY_FORMATS = ("g06.2", "bspline")
"""Output formats that write rotary axes in their curve blocks."""


_TOOL_CHAIN_CACHE: list = [None, None, None]      # weak reference to the program, key, chains


def _tool_chains_cached(program: Program, options: FitOptions) -> list:
    """:func:`tool_chains_of`, found once per program and options (the fit and its report
    both ask); the program is held by a weak reference only."""
    import weakref

    key = (options.five_axis_nurbs, options.g93_to_g94, options.format)
    ref, old_key, chains = _TOOL_CHAIN_CACHE
    if ref is None or ref() is not program or old_key != key:
        chains = tool_chains_of(program, options)
        _TOOL_CHAIN_CACHE[:] = [weakref.ref(program), key, chains]
    return chains


def fit_program(program: Program, options: FitOptions = FitOptions(),
                on_progress=None) -> FitResult:
    """Fit every chain of ``program``, assemble the output text and check it.

    The streaming engine (:func:`nurbspost.pipeline.stream.fit_blocks`) does the work on the
    program's blocks: every window's output is read back and each written curve measured
    against the cutter points it replaced; a piece that fails stays G01, and an output that
    cannot be read back or has lost a line raises :class:`FitCheckError`, so nothing unchecked
    is ever returned. The fitter works to ``options.work_tol`` so that the independent
    measurement still reports at most ``tol``. ``on_progress(n)`` is called with the
    number of cutter points of each fitted piece (a progress bar). Programs with rotary (tool)
    chains (:func:`tool_chains_of`) are fitted segment by segment, each chain checked alone
    (:func:`nurbspost.pipeline.rotary_stream.fit_rotary_blocks`: the bytes of
    :func:`fit_program_whole`), programs with orientation vectors by :func:`fit_program_whole`.
    """
    t0 = time.perf_counter()
    if _tool_chains_cached(program, options):
        from .rotary_stream import fit_rotary_blocks

        chunks = []
        try:
            rep, fits = fit_rotary_blocks(iter(program.blocks), program.filename, options,
                                          chunks.append, on_progress=on_progress,
                                          units=lambda: program.units, keep_fits=True)
        except NeedsWholeProgram:       # orientation vectors: found over the whole program
            return fit_program_whole(program, options, on_progress)
        rep["seconds"] = round(time.perf_counter() - t0, 3)
        return FitResult("".join(chunks), rep, fits)
    chunks: list = []
    res = fit_blocks(iter(program.blocks), program.filename, options, chunks.append,
                     on_progress=on_progress, keep_fits=True, units=lambda: program.units)
    report = stream_report(res, options)
    report["seconds"] = round(time.perf_counter() - t0, 3)
    return FitResult("".join(chunks), report, res.fits)


def fit_path(input: str, output: str, options: FitOptions = FitOptions(), *,
             report: str | None = None, on_progress=None, phases=None,
             window: int | None = None, jobs: int | None = None) -> dict:
    """Fit the program in the file ``input`` (``-``: stdin) into the file ``output`` (``-``:
    stdout) as it streams by, in memory bounded by the window, not by the program.

    The output is written through a temporary file and appears only when all of it is made
    and checked (:class:`~nurbspost.pipeline.io.atomic_output`); ``report`` (a path) gets the
    JSON report. Returns the report; when streamed, its ``regions`` is a
    :class:`~nurbspost.pipeline.regions.RegionLog` (kept on disk: iterate it, ``len`` it; the
    report file has it as the list it always had). Errors as :func:`fit_program`. A program with a G01
    move with rotary words (a tool chain) is read again as a whole and fitted by
    :func:`fit_program_whole`. ``jobs`` processes fit the chains (:mod:`.pool`; the same
    bytes for any number); None: :func:`~nurbspost.pipeline.pool.default_jobs` of the input's
    size (the usable cores for a large input, else 1). Standard input (or a pipe) is first copied to a
    temporary file (deleted after), so it streams too. The compiled kernels are used for an
    input of at least :data:`~nurbspost.pipeline.pool.KERNEL_MIN_BYTES` (the same bytes).
    """
    from .io import readable_twice
    from .pool import default_jobs, input_size, kernels_for

    t0 = time.perf_counter()
    with readable_twice(input) as src:       # stdin or a pipe: read twice, so copied first
        size = input_size(src)
        if jobs is None:
            jobs = 1 if size is None else default_jobs(size)   # unreadable: the reader says so
        with kernels_for(size):
            return _fit_path(src, input, output, options, report, on_progress, phases,
                             window, jobs, t0)


def _fit_path(src, input, output, options, report, on_progress, phases, window, jobs, t0):
    """:func:`fit_path` reading the file ``src`` (``input`` names it in messages)."""
    from ..gcode.flow import file_jump_targets
    from ..gcode.reader import file_chunks, read_items
    from .io import atomic_outputs, read_text, write_files
    from .regions import RegionLog, report_chunks

    # runs of plain G1 lines as arrays; the lines jumps name stay as written
    blocks = read_items(file_chunks(src), input, file_jump_targets(src))
    kw = {} if window is None else {"window": window}
    try:
        # both temporary files made before the fit: an unwritable report writes nothing
        with atomic_outputs([output, report]) as (write, write_report):
            res = fit_blocks(blocks, input, options, write, on_progress=on_progress,
                             phases=phases, units=lambda: blocks.units, whole_on_rotary=True,
                             jobs=jobs, regions=RegionLog(), **kw)
            rep = stream_report(res, options)
            rep["seconds"] = round(time.perf_counter() - t0, 3)
            if write_report:    # the regions are read back from disk one at a time
                for chunk in report_chunks(rep):
                    write_report(chunk)
        return rep
    except NeedsWholeProgram:       # a rotary move: the program is streamed again, by segments
        rep = _fit_rotary_path(src, input, output, report, options, on_progress, phases, t0)
        if rep is None:             # orientation vectors: read and fitted whole
            run = fit_program_whole(read_program(read_text(src), input), options, on_progress)
            write_files([(output, [run.text]), (report, [run.report_json()])])
            return run.report
    return rep


def _fit_rotary_path(src, input, output, report, options, on_progress, phases, t0):
    """The report of the rotary stream (:mod:`.rotary_stream`) of the file ``src`` into
    ``output`` (and ``report``); None (nothing written) for a program with orientation
    vectors."""
    from ..gcode.flow import file_jump_targets
    from ..gcode.reader import file_lines, read_blocks
    from .io import atomic_outputs
    from .regions import RegionLog, report_chunks
    from .rotary_stream import fit_rotary_blocks

    blocks = read_blocks(file_lines(src), input, file_jump_targets(src))
    try:
        with atomic_outputs([output, report]) as (write, write_report):
            rep, _ = fit_rotary_blocks(blocks, input, options, write, on_progress=on_progress,
                                       phases=phases, units=lambda: blocks.units,
                                       regions=RegionLog())
            rep["seconds"] = round(time.perf_counter() - t0, 3)
            if write_report:
                for chunk in report_chunks(rep):
                    write_report(chunk)
    except NeedsWholeProgram:
        return None
    return rep


def stream_report(res, options: FitOptions) -> dict:
    """The JSON-able fit report of a :class:`~nurbspost.pipeline.stream.StreamResult`
    (``seconds`` is added by the caller)."""
    rep = {
        "schema": REPORT_SCHEMA,
        "status": "fitted",
        "input": res.filename,
        "input_lines": res.input_lines,
        "output_lines": res.output_lines,
        "chains": res.chains,
        "points_in": res.points_in,
        "nurbs_blocks": res.nurbs_blocks,
        "nurbs_curves": res.nurbs_curves,
        "control_points": res.control_points,
        "max_deviation_mm": res.max_deviation_mm,
        "max_path_deviation_mm": res.max_path_deviation_mm,
        "tol_mm": options.tol,
        "allow_growth": options.allow_growth,
        "contour_tol_mm": options.band,
        "method": options.method,
        "parameters": options.parameters,
        "units": res.units,
        "seconds": 0.0,
        "regions": res.regions,
        "max_angle_deviation_deg": 0.0,
        "angle_tol_deg": options.angle_tol,
        "tool_chains": [],
    }
    rep["dialect"] = res.dialect or dialect_counts([], options.format)
    return rep


def fit_program_whole(program: Program, options: FitOptions = FitOptions(),
                      on_progress=None) -> FitResult:
    """Fit every chain of ``program`` as a whole, assemble the output text and check it
    against the whole input: the path of programs with rotary (tool) chains, which
    :func:`fit_program` takes here.

    The output is read back by the reader and verified (:func:`verify_programs`). Where
    points miss the path, the pieces responsible stay G01 and the output is checked again
    (:func:`drop_failing_pieces`); a failure that remains raises :class:`FitCheckError`, so
    nothing unchecked is ever returned. The fitter works to
    ``options.work_tol`` so that the independent measurement, exact only to its resolution,
    still reports at most ``tol``. ``on_progress(n)``: see :func:`fit_chains`.
    """
    t0 = time.perf_counter()
    fits = fit_chains(program, options, on_progress)
    fits, text, fitted, check = checked_fits(
        fits, lambda f: _assemble_and_check(program, f, options), options, program.filename)
    report = fit_report(program, fits, options, check, len(fitted.blocks))
    report["seconds"] = round(time.perf_counter() - t0, 3)
    return FitResult(text, report, fits)


def checked_fits(fits: list, assemble, options: FitOptions, filename: str):
    """``(fits, text, fitted, check)`` after the self-check of the output ``assemble(fits)``
    makes (``(text, fitted_program, verification)``) and its fallbacks: the pieces that fail
    their own check stay G01 (:func:`drop_failing_pieces`), then, if only the rotary check
    fails, every curve that turns a rotary axis (:func:`drop_rotary_curves`); a failure that
    remains raises :class:`FitCheckError`. The whole-program path and the rotary stream
    (:mod:`.rotary_stream`, per chain) decide alike."""
    text, fitted, check = assemble(fits)
    if not check.ok and not check.missing_lines:
        # a valid program is never refused for hard geometry: the pieces whose written curve
        # misses their own cutter points or leaves the band stay G01 (byte for byte), and the whole is checked again
        fits, dropped = drop_failing_pieces(fits, fitted, options.tol, options.band)
        if dropped:
            text, fitted, check = assemble(fits)
    if not check.ok and not check.missing_lines and check.point_ok and check.path_ok:
        # the rotary check failed: the curves that turn rotary axes stay G01
        fits, dropped = drop_rotary_curves(fits)
        if dropped:
            text, fitted, check = assemble(fits)
    if not check.ok:
        if check.missing_lines:
            where = f"line {check.missing_lines[0]} lost"
        elif not check.point_ok:
            where = (f"max deviation {1e3 * check.max_point_deviation_mm:.3f} um > "
                     f"{1e3 * options.tol:.3f} um")
        elif not check.path_ok:
            where = (f"path leaves the contour band: {1e3 * check.max_path_deviation_mm:.3f} um"
                     f" > {1e3 * options.band:.3f} um")
        else:
            where = (f"max rotary deviation {check.max_angle_deviation_deg:.5f} deg > "
                     f"{options.angle_tol:g} deg")
        raise FitCheckError(f"{filename}: self-check of the output failed ({where}); "
                            "nothing written")
    return fits, text, fitted, check


def drop_rotary_curves(fits: list) -> tuple[list, int]:
    """``fits`` with every curve that moves a rotary axis (more than three coordinates)
    turned back into G01 (stats ``kept_g01 = "rotary self-check"``): the fallback when the
    independent rotary check of the whole output fails although each piece passed its own."""
    from dataclasses import replace

    from ..core.fit import ChainFit

    out, n = [], 0
    for chain, fit in fits:
        pieces = []
        for p in fit.pieces:
            if p.curve is not None and (p.curve.ndim > 3 or
                                        getattr(p.curve, "axis_points", None) is not None):
                p = replace(p, curve=None, max_error=0.0,
                            stats=dict(p.stats, kept_g01="rotary self-check"))
                n += 1
            pieces.append(p)
        out.append((chain, ChainFit(tuple(pieces))))
    return out, n


def _assemble_and_check(program: Program, fits: list, options: FitOptions):
    """``(text, fitted_program, verification)`` of the output made from ``fits``."""
    text = "".join(output_lines(program, fits, knot_decimals=KNOT_DECIMALS,
                                writer=writer_for(options.format, options.tol)))
    try:
        fitted = read_program(text, "<fitted output>")
    except InputError as exc:
        raise FitCheckError(f"{program.filename}: self-check could not read the output "
                            f"back ({exc}); nothing written") from exc
    check = None
    if options.format in ROTARY_FORMATS and _tool_chains_cached(program, options):
        # five: programs with tool chains are checked piece by piece (pipeline/tool_check.py)
        from .tool_check import piece_self_check

        check = piece_self_check(program, fits, fitted, options.tol, options.band,
                                 options.angle_tol)
    if check is None:
        check = verify_programs(program, fitted, options.tol, options.band,
                                angle_tol=options.angle_tol)
    return text, fitted, check


def drop_failing_pieces(fits: list, fitted: Program, tol: float,
                        band: float = float("inf")) -> tuple[list, int]:
    """``fits`` with every piece whose curve, as written and read back in ``fitted``, leaves
    one of the piece's own cutter points farther than ``tol``, or leaves the polyline of those
    points farther than ``band``, turned back into G01.

    Each piece is measured against its own curve and its own polyline only (the written G06.2
    curves of ``fitted`` in output order, one per fitted piece), which is stricter than the
    whole-path check: if every piece passes, so does the whole. The piece's stats get ``kept_g01 = "self-check"``
    and the measured ``self_check_um``. When the read-back curves do not pair up with the
    pieces, every curve is dropped. Returns ``(fits, number_of_pieces_dropped)``.
    """
    from ..core.fit import ChainFit, FitPiece

    written = [b.element for b in fitted.blocks if b.motion == "G6.2" and b.element is not None]
    pieces = [(ci, pi) for ci, (_, fit) in enumerate(fits)
              for pi, piece in enumerate(fit.pieces) if piece.curve is not None]
    limit = tol + RESOLUTION_MM
    if len(written) == len(pieces):
        failing = {}
        for (ci, pi), curve in zip(pieces, written):
            piece = fits[ci][1].pieces[pi]
            pts = fits[ci][0].points[piece.start:piece.end + 1, :3]
            dense = path_polylines([curve], RESOLUTION_MM)
            d = float(points_to_polylines(pts, dense).max())
            path = polyline_deviation(dense, Segments([pts]), eps=BISECTION_MM)
            if not (d <= limit and path <= band + RESOLUTION_MM):
                failing[ci, pi] = d
    else:
        failing = {key: float("nan") for key in pieces}
    if not failing:
        return fits, 0
    out = []
    for ci, (chain, fit) in enumerate(fits):
        new = []
        for pi, piece in enumerate(fit.pieces):
            if (ci, pi) in failing:
                stats = dict(piece.stats, kept_g01="self-check",
                             self_check_um=round(1e3 * failing[ci, pi], 3))
                piece = FitPiece(piece.start, piece.end, None, 0.0, piece.join, stats)
            new.append(piece)
        out.append((chain, ChainFit(tuple(new))))
    return out, len(failing)


def fit_report(program: Program, fits: list, options: FitOptions, check, output_lines: int) -> dict:
    """The JSON-able figures of a fit (``seconds`` is added by the caller)."""
    regions = []
    for ci, (chain, fit) in enumerate(fits):
        for piece in fit.pieces:
            regions.append({"chain": ci, "first_line": program.blocks[chain.first].line_no,
                            "join": piece.join, **piece.stats})
    curves = [p.curve for _, f in fits for p in f.pieces if p.curve is not None]
    return {
        "schema": REPORT_SCHEMA,
        "status": "fitted",
        "input": program.filename,
        "input_lines": len(program.blocks),
        "output_lines": output_lines,
        "chains": len(fits),
        "points_in": int(sum(len(c.points) for c, _ in fits)),
        "nurbs_blocks": int(sum(c.n_control + c.order for c in curves)),
        "nurbs_curves": len(curves),
        "control_points": int(sum(c.n_control for c in curves)),
        "max_deviation_mm": check.max_point_deviation_mm,
        "max_path_deviation_mm": check.max_path_deviation_mm,
        "tol_mm": options.tol,
        "allow_growth": options.allow_growth,
        "contour_tol_mm": options.band,
        "method": options.method,
        "parameters": options.parameters,
        "units": program.units,
        "seconds": 0.0,
        "dialect": dialect_counts([f for _, f in fits], options.format),
        "regions": regions,
        "max_angle_deviation_deg": getattr(check, "max_angle_deviation_deg", 0.0),
        "angle_tol_deg": options.angle_tol,
        "tool_chains": [t.summary(program) for t in _tool_chains_cached(program, options)],
    }


# DXF conversions (pipeline/dxf_convert.py), re-exported
from .dxf_convert import DXF_DECIMALS, dxf_program, fitted_dxf  # noqa: E402,F401
