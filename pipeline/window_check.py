"""The self-check of one window of the streaming engine (:mod:`nurbspost.pipeline.stream`).

Each window's output text is read back with the project's reader and checked before it is
written.

G06.2 (:func:`measure_pieces`)
    Each window's output text is read back with the project's reader (after a prefix that puts
    the reader at the window's start: units, G90/G91, position) and every written curve is
    measured against the cutter points it replaced, in the order both were made (the fit pieces
    and the read-back G06.2 curves pair up one to one):

    (a) every cutter point of the piece within ``tol`` of the read-back curve: Newton projection
        (:meth:`~nurbspost.core.curve.NurbsCurve.project`) from the point's chord-length
        parameter on the curve's domain, and, where that is not within ``tol``, from the
        curve's own robust seeds. A foot point on the curve gives an upper bound of the
        distance to the whole path, so the check never passes a point that is out.
    (b) every point of the curve within the contour band of the piece's own polyline, from the
        same correspondence: the curve between two points' foot parameters against the segment
        between them and its neighbours (:func:`~nurbspost.core.distance.piece_band_bound`:
        convexity along short chords plus their sagitta, linear cost), and where that bound is
        not enough against the whole polyline of the piece
        (:func:`~nurbspost.core.distance.curve_polyline_deviation`).

    Both measure a piece against its own points only, which is stricter than measuring it
    against the whole path: if every piece passes, so does the whole program. A piece that
    fails stays G01, byte for byte (``kept_g01 = "self-check"``, ``self_check_um``). Lines are
    never lost: every block outside the chains is written as it is read, and the kept blocks of
    each window are checked to be in its read-back output in order (else FitCheckError).

Other dialects (``g5``, ``g5.2``, ``bspline``: :func:`sweep_window`)
    The window's read-back output is swept against the window's input blocks
    (:func:`nurbspost.gcode.verify.verify_summaries`: the check the whole-program path makes,
    here on the window, which is stricter: a point is measured against the window's output
    only), so G5 and G5.2 are measured as LinuxCNC executes them (its biarcs,
    :mod:`nurbspost.core.lcnc`). If it fails, every curve of the window stays G01, as the
    whole-program path does for these dialects.
"""

from __future__ import annotations

from ..core.distance import chord_foot_points, curve_polyline_deviation, piece_band_bound
from ..core.errors import FitCheckError, InputError
from ..gcode.curve_runs import CurveRun
from ..gcode.flow import jump_targets
from ..gcode.reader import read_items, read_program
from ..gcode.runs import MoveRun
from ..gcode.verify import CURVE_MOTIONS, RESOLUTION_MM

BAND_SAGITTA_MM = 1e-4
"""Sagitta of the chords of the contour-band bound (b): the figure is exact to about this."""


def measure_pieces(fit, written, points, tol: float, band: float):
    """``(failing, max_point_dev, max_path_dev)`` of the curve pieces of ``fit`` against the
    curves ``written`` (read back, in order; see the module text): ``failing`` maps the index
    of each failing piece to its point figure (NaN for all when the curves do not pair up)."""
    curves = [i for i, p in enumerate(fit.pieces) if p.curve is not None]
    limit = tol + RESOLUTION_MM
    band_limit = band + RESOLUTION_MM
    failing = {}
    dev = path_dev = 0.0
    if len(written) != len(curves):
        return {i: float("nan") for i in curves}, 0.0, 0.0
    for i, curve in zip(curves, written):
        piece = fit.pieces[i]
        pts = points[piece.start:piece.end + 1]
        u, d = chord_foot_points(curve, pts, limit)
        p = piece_band_bound(curve, pts, u, sagitta_tol=BAND_SAGITTA_MM)
        if p > band_limit:      # the own-segment bound is not enough: the whole piece polyline
            p = min(p, float(curve_polyline_deviation(curve, pts, resolution=1e-4,
                                                      floor=0.5 * band).max()))
        if d <= limit and p <= band_limit:
            dev, path_dev = max(dev, d), max(path_dev, p)
        else:
            failing[i] = d
    return failing, dev, path_dev


def sweep_window(points, out_blocks, tol: float, band: float):
    """``(ok, max_point_dev, max_path_dev)``: the sweep of the window's read-back
    ``out_blocks`` against its input polyline, the cutter ``points`` (see the module text)."""
    from ..core.sampled import PathBuilder
    from ..gcode.verify import ProgramSummary, summarize, verify_summaries

    pb = PathBuilder()
    for a, b in zip(points[:-1], points[1:]):
        pb.line(a, b)
    original = ProgramSummary(pb.finish(), [], None, 0, False)
    v = verify_summaries(original, summarize(out_blocks, keep_texts=True), tol, band)
    return v.point_ok and v.path_ok, v.max_point_deviation_mm, v.max_path_deviation_mm


def read_back(lines, first_block, state, filename, fmt: str = "g06.2"):
    """``(curves, passed, blocks)`` of a window's output ``lines`` read by the project's reader
    after a prefix that starts it where the window starts (units, distance mode, position):
    the curve elements (G06.2: its curves; other dialects: none, they are swept), the texts of
    the other blocks, and the read-back blocks (G06.2: the reader's items, Blocks and the
    runs of :func:`~nurbspost.gcode.reader.read_items` ``(curves=True)``: each curve's body and
    each run of G01 lines read at once, the same curves and lines as the line path's)."""
    # a file of classic Mac lines (\r only) is split after \r only if no \n is in the text
    nl = "\r" if lines and lines[0][-1:] == "\r" else "\n"
    if fmt == "g06.2":
        out = read_window_items(prefix(first_block, state, nl), lines, filename)
        check_feeds(out, state.feed, filename)
        curves, passed = [], []
        for b in out:
            t = type(b)
            if t is CurveRun:
                curves.append(b.curve)
            elif t is MoveRun:
                passed.extend(b.texts)
            elif b.motion == "G6.2":
                if b.element is not None:
                    curves.append(b.element)
            else:
                passed.append(b.text)
        return curves, passed, out
    out = read_window(prefix(first_block, state, nl), lines, filename)
    check_feeds(out, state.feed, filename)
    return [], [b.text for b in out if b.motion not in CURVE_MOTIONS], out


def check_feeds(out, feed, filename) -> None:
    """Every feed move of a window's read-back output ``out`` (curves, kept lines, runs)
    runs at the chain's ``feed`` (mm/min, G94), or inherits it (no F read yet after the
    prefix, which states none: the feed before the window, the chain's own); the modal feed
    the window leaves is so too. The promise ``verify`` checks (:mod:`nurbspost.core.sweep_feeds`),
    here from the correspondence the fit knows (the window's lines are the chain's). Raises
    :class:`FitCheckError` otherwise: the writer never writes a curve at another feed.
    ``feed`` None (no chain's window): nothing to check."""
    import numpy as np

    from ..core.sweep_feeds import same_feed
    from ..gcode.verify import FEED_MOTIONS

    if feed is None:            # not a chain's window (a chain's feed is always known)
        return
    want = float(feed)
    for b in out:
        t = type(b)
        if t is not CurveRun and t is not MoveRun and b.motion not in FEED_MOTIONS:
            continue
        st = b.last_state if t is CurveRun else b.state
        if st.feed is None and st.feed_mode == "G94":
            continue
        got = np.nan if st.feed_mode != "G94" else float(st.feed)
        if not bool(same_feed(np.array([got]), np.array([want]))[0]):
            raise FitCheckError(f"{filename}: self-check of the output failed (a move written "
                                f"at feed {got:g} where the lines it replaced have {want:g}, "
                                f"output line {b.line_no} of the window); nothing written")


def prefix(first_block, state, nl: str = "\n") -> list:
    """Lines that put the reader where a window starts: units, distance mode, position (each
    ending in ``nl``)."""
    x, y, z = (float(v) for v in first_block.start[:3])
    out = ["G21 G90 G94 G17" + nl, f"G00 X{x:.12f} Y{y:.12f} Z{z:.12f}" + nl]
    if state.units == "G20":
        out.append("G20" + nl)
    out.append(("G91 G01" if state.distance == "G91" else "G01") + nl)
    return out


def read_window(prefix_lines, lines, filename) -> list:
    """The blocks of a window's output ``lines`` read after ``prefix_lines``."""
    try:
        prog = read_program("".join(prefix_lines + lines), "<fitted output>")
    except InputError as exc:
        raise FitCheckError(f"{filename}: self-check could not read the output back ({exc}); "
                            "nothing written") from exc
    return prog.blocks[len(prefix_lines):]


def read_window_items(prefix_lines, lines, filename) -> list:
    """:func:`read_window` as the reader's items (Blocks, :class:`~nurbspost.gcode.runs.MoveRun`,
    :class:`~nurbspost.gcode.curve_runs.CurveRun`): the same program, read with
    ``read_items(.., curves=True)``."""
    text = "".join(prefix_lines + lines)
    try:
        items = list(read_items([text], "<fitted output>", jump_targets(text), curves=True))
    except InputError as exc:
        raise FitCheckError(f"{filename}: self-check could not read the output back ({exc}); "
                            "nothing written") from exc
    n = len(prefix_lines)
    return [b for b in items if b.index >= n]


def check_kept(blocks, fit, passed, nl, filename) -> None:
    """The blocks of pieces kept as G01 are in the output, in order, byte for byte (besides
    them the output has only curve blocks and the ``G90`` / ``G01`` mode lines around them)."""
    mode_lines = {"G90" + nl, "G01" + nl, "G91 G01" + nl}
    got = [t for t in passed if t not in mode_lines]
    want = [b for p in fit.pieces if p.curve is None for b in blocks[p.start:p.end]]
    if len(got) != len(want) or any(t != b.text for t, b in zip(got, want)):
        lost = next((b.line_no for t, b in zip(got + [None] * len(want), want) if t != b.text),
                    want[-1].line_no if want else blocks[0].line_no)
        raise FitCheckError(f"{filename}: self-check of the output failed (line {lost} lost); "
                            "nothing written")
