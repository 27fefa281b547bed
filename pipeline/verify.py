"""Verify orchestration: read two programs and check the fitted one against the original.

Both programs are read as streams (:func:`~nurbspost.gcode.reader.read_items`: runs of plain G1
lines and the bodies of G06.2 curves as arrays) into compact
summaries (:func:`~nurbspost.gcode.verify.summarize`: the sampled feed path and the lines
``missing_lines`` needs; no block is kept) and swept in order
(:func:`~nurbspost.gcode.verify.verify_summaries`). An original that moves rotary axes is read
again as a whole program for :func:`~nurbspost.gcode.rotary.tool_path_check`.

Two cores (``jobs`` >= 2; by default from :data:`~nurbspost.pipeline.pool.POOL_MIN_BYTES` of
original on, where the machine has them: :func:`~nurbspost.pipeline.pool.default_jobs`): the
original is read in a forked process (:mod:`.beside`) while this one reads the fitted program,
and the sweep's two checks run one in each (:func:`~nurbspost.core.sweep.sweep_check`'s
``beside``). Each part is the same computation as in one process, so the figures, the
verdict and the errors are the same for any ``jobs``: an error of the original is raised
before one of the fitted program, as when they are read one after the other.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

from ..gcode.reader import file_chunks, read_items, read_program
from ..gcode.verify import (Verification, check_range, summarize, verify_programs,
                            verify_summaries)
from .beside import beside, can_fork, in_thread
from .io import read_text
from .pool import default_jobs


def _original_summary(lines, name):
    so = summarize(read_items(lines, name, curves=True))
    so.path.cum_length          # computed where it is cheap: beside the fitted program's read
    return so


def _kernels_ready() -> None:
    """The compiled kernels made ready before the fork and the threads (where they are on):
    numba imported and every dispatcher in place once, here (the child inherits them, and
    two threads never build them at once), and the line scan loaded, which the child's read
    calls first."""
    from ..core import jit, sweep_kernels
    from ..gcode import run_scan

    if not jit.ENABLED:
        return
    jit.build()
    sweep_kernels._build()
    run_scan.scan(b"X0\n")


def _verify_lines(orig_lines, fit_lines, tol, original_name, fitted_name, contour_tol,
                  angle_tol, whole, jobs=1):
    two = jobs >= 2 and can_fork()
    arcs = None
    if two:
        _kernels_ready()
    if not two:
        so = summarize(read_items(orig_lines, original_name, curves=True))
        sf = None
    else:
        wait_o = beside(lambda: _original_summary(orig_lines, original_name))
        try:
            with ThreadPoolExecutor(1, thread_name_prefix="nurbspost-sample") as ex:
                sf, error = summarize(read_items(fit_lines, fitted_name, curves=True),
                                      keep_texts=True,
                                      background=lambda fn: ex.submit(fn).result), None
        except Exception as exc:      # raised after the original's errors, if any
            sf, error = None, exc
        except BaseException:         # KeyboardInterrupt, SystemExit: the child goes too
            wait_o.cancel()
            raise
        if sf is not None:            # its arc lengths beside the hand-over and the anchors
            arcs = threading.Thread(target=lambda: sf.path.cum_length, daemon=True)
            arcs.start()
        try:
            so = wait_o()
        except BaseException:
            _join(arcs)
            raise
    try:
        return _checked(so, sf, two, error if two else None, fit_lines, tol, original_name,
                        fitted_name, contour_tol, angle_tol, whole)
    finally:                # no thread of ours left running when the next verify forks
        _join(arcs)


def _join(thread) -> None:
    if thread is not None:
        thread.join()


def _checked(so, sf, two, error, fit_lines, tol, original_name, fitted_name, contour_tol,
             angle_tol, whole):
    check_range(so.path, original_name)
    if sf is not None:
        check_range(sf.path, fitted_name)
    if so.rotary:
        o_text, f_text = whole()
        return verify_programs(read_program(o_text, original_name),
                               read_program(f_text, fitted_name), tol, contour_tol,
                               angle_tol=angle_tol)
    if not two:
        sf = summarize(read_items(fit_lines, fitted_name, curves=True), keep_texts=True)
        check_range(sf.path, fitted_name)
    elif error is not None:
        raise error
    return verify_summaries(so, sf, tol, contour_tol, angle_tol=angle_tol,
                            beside=in_thread if two else None)


def verify_texts(original: str, fitted: str, tol: float, original_name: str = "<original>",
                 fitted_name: str = "<fitted>", contour_tol: float | None = None,
                 angle_tol: float = 0.01, jobs: int | None = None) -> Verification:
    """:func:`~nurbspost.gcode.verify.verify_programs` of two programs given as text
    (``jobs``: processes, see the module text; None: by the original's size)."""
    if jobs is None:
        jobs = default_jobs(len(original))
    return _verify_lines([original], [fitted], tol, original_name,
                         fitted_name, contour_tol, angle_tol, lambda: (original, fitted), jobs)


def verify_files(original: str, fitted: str, tol: float,
                 contour_tol: float | None = None, angle_tol: float = 0.01,
                 jobs: int | None = None) -> Verification:
    """Check ``fitted`` against ``original`` (paths, ``-`` = stdin for one of them): every
    cutting point within ``tol`` of the fitted path, every point of the fitted path within
    ``contour_tol`` (default ``tol + 0.010``) of the original polyline, every rotary axis
    within ``angle_tol`` degrees at the matched points, every non-motion line kept in order.
    Files are read as streams (memory: the sampled paths, not the programs). ``jobs``:
    processes (1 or 2 are used; None: by the original's size, see the module text); the
    same result for any. The compiled kernels are used for an original of at least
    :data:`~nurbspost.pipeline.pool.KERNEL_MIN_BYTES` (the same figures)."""
    from .io import readable_twice
    from .pool import input_size, kernels_for

    if original == "-" or fitted == "-":
        with kernels_for(input_size(original)):
            return verify_texts(read_text(original), read_text(fitted), tol, original, fitted,
                                contour_tol, angle_tol, jobs)
    # a pipe (<(..), a FIFO) can be read once: copied first (pipeline.io.readable_twice)
    with readable_twice(original) as o_src, readable_twice(fitted) as f_src:
        size = input_size(o_src)
        with kernels_for(size):
            if jobs is None:
                jobs = 1 if size is None else default_jobs(size)  # unreadable: the read says so
            return _verify_lines(file_chunks(o_src), file_chunks(f_src), tol, original,
                                 fitted, contour_tol, angle_tol,
                                 lambda: (read_text(o_src), read_text(f_src)), jobs)


def failure_message(v: Verification, original: str, fitted: str) -> str:
    """One line saying why ``v`` failed (call only when ``not v.ok``)."""
    if v.point_ok and v.path_ok and not v.angle_ok:
        return (f"{fitted}: a rotary axis of {original} is {v.max_angle_deviation_deg:.5f} deg "
                f"from the fitted path (tolerance {v.angle_tol_deg:g} deg)")
    if not v.point_ok:
        return (f"{fitted}: a cutting point of {original} is {1e3 * v.max_point_deviation_mm:.3f} um "
                f"from the fitted path (tolerance {1e3 * v.tol_mm:.3f} um)")
    if not v.path_ok:
        return (f"{fitted}: the fitted path is {1e3 * v.max_path_deviation_mm:.3f} um from the "
                f"polyline of {original} (contour band {1e3 * v.contour_tol_mm:.3f} um)")
    if not v.feed_ok:
        m = v.feeds["first"][0]
        n = v.feeds["mismatches"]
        more = f" ({n} mismatches)" if n > 1 else ""
        if m["kind"] == "uncut":
            return (f"{fitted}:{m['fitted_line']}: a rapid before this line where {original}:"
                    f"{m['original_line']} cuts at {_feed_text(m['original_feed'])}{more}")
        if m["kind"] == "rapid":
            return (f"{fitted}:{m['fitted_line']}: cuts where {original} does not (a rapid "
                    f"before its line {m['original_line']}){more}")
        return (f"{fitted}:{m['fitted_line']}: feed {_feed_text(m['fitted_feed'])}, "
                f"{original}:{m['original_line']} has {_feed_text(m['original_feed'])}{more}")
    return f"{fitted}: line {v.missing_lines[0]} of {original} is missing"


def _feed_text(f) -> str:
    """A feed of the feed check as text: mm/min, mm/rev (negative), unknown (None)."""
    if f is None:
        return "unknown"
    return f"{-f:g} mm/rev" if f < 0 else f"{f:g} mm/min"
