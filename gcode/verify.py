"""Checking a fitted program against its original, both read independently by the reader.

:func:`verify_programs` (and :func:`verify_summaries`, on programs read as a stream) sweeps
both paths in order (:mod:`nurbspost.core.sweep`): chord-error bounds instead of dense sampling,
the global check only where the sweep's bound exceeds a tolerance. :func:`verify_programs_global`
is the previous global check (k-d query over a 10 nm sampling), kept as an independent reference
for the tests and the benchmark. Programs that move rotary axes are measured by
:func:`nurbspost.gcode.rotary.tool_path_check` (tip-and-rotary space).
"""

from __future__ import annotations

import re
from math import isfinite
from dataclasses import dataclass, asdict, field

import numpy as np

from ..core.distance import Segments, path_polylines, points_to_polylines, polyline_deviation
from ..core.path import Line
from ..core.sampled import SAG_MM, PathBuilder, SampledPath
from ..core.sweep import sweep_check
from .curve_runs import CurveRun
from .runs import MoveRun
from .verify_feeds import _NAN, _feed_of, _open, _stated

FEED_MOTIONS = ("G1", "G2", "G3", "G6.2", "G5", "G5.2", "BSPLINE")
CURVE_MOTIONS = ("G6.2", "G5", "G5.2", "BSPLINE")
"""Motions of curve blocks (Fanuc G06.2, LinuxCNC G5 and G5.2, Sinumerik BSPLINE)."""
DEFAULT_ANGLE_TOL = 0.01
"""Default rotary tolerance in degrees (``--angle-tol``)."""
ANGLE_RESOLUTION_DEG = 1e-6
RESOLUTION_MM = 1e-5
"""Sampling accuracy of the path polylines (10 nm): distances are exact to this."""
BISECTION_MM = 1e-6
"""Accuracy of the largest path-to-polyline distance along the sampled chords (1 nm)."""
COORDINATE_LIMIT_MM = 2.0 ** 36
"""Largest coordinate verify checks (6.9e10 mm): float64 holds a number beyond it only to
more than :data:`RESOLUTION_MM` (its spacing there is 1.5e-5 mm and doubles with every power
of two), so neither the numbers read nor a distance between them can be checked to the
resolution; :func:`check_range` refuses such a program with its line."""
VERIFY_SCHEMA = "1.1.0"
"""Version of ``verify --json`` (semantic: 1.0.0 had no ``schema``; 1.1.0 added ``feeds``)."""
CHORD_ALLOWANCE_MM = 0.010
"""Default contour band beyond ``tol``: the CAM system's own chord error (10 um)."""


def default_contour_tol(tol: float) -> float:
    """``tol + 0.010`` mm: the band the output path keeps around the input polyline when the
    user names none (the CAM chord error the polyline already has, on top of ``tol``)."""
    return float(tol) + CHORD_ALLOWANCE_MM


def feed_elements(program) -> list:
    """The cutting path: elements of feed moves (G01/G02/G03/G06.2), in order."""
    return [b.element for b in program.blocks
            if b.motion in FEED_MOTIONS and b.element is not None]


def cutting_points(program) -> np.ndarray:
    """Start and end point (XYZ, mm) of every feed move, shape (k, 3)."""
    ends, starts = [], []
    prev_end = None
    for b in program.blocks:
        if b.motion in FEED_MOTIONS and b.element is not None:
            if b.start is not prev_end:  # positions are shared: a move's start is usually
                starts.append(b.start)   # the previous move's end, already listed
            ends.append(b.end)
            prev_end = b.end
    if not ends:
        return np.zeros((0, 3))
    return np.array(starts + ends)[:, :3]


def _strip_eol(text: str) -> str:
    return text.rstrip("\r\n")


def missing_lines(original, fitted) -> list[int]:
    """Line numbers of non-motion lines of ``original`` not found, in order, in ``fitted``."""
    from bisect import bisect_left

    positions: dict[str, list[int]] = {}
    for k, b in enumerate(fitted.blocks):
        positions.setdefault(_strip_eol(b.text), []).append(k)
    missing = []
    j = 0
    for b in original.blocks:
        if b.motion is not None:
            continue
        where = positions.get(_strip_eol(b.text), ())
        k = bisect_left(where, j)
        if k == len(where):
            missing.append(b.line_no)
        else:
            j = where[k] + 1
    return missing


@dataclass
class Verification:
    tol_mm: float
    points_checked: int
    max_point_deviation_mm: float      # (a) original cutting points -> fitted path
    max_path_deviation_mm: float       # (b) fitted path -> original polyline
    missing_lines: list
    nurbs_curves: int
    contour_tol_mm: float = float("inf")

    @property
    def point_ok(self) -> bool:
        return self.max_point_deviation_mm <= self.tol_mm + RESOLUTION_MM

    @property
    def path_ok(self) -> bool:
        return self.max_path_deviation_mm <= self.contour_tol_mm + RESOLUTION_MM

    max_angle_deviation_deg: float = 0.0   # (c) rotary axes at the matched points (gcode.rotary)
    angle_tol_deg: float = DEFAULT_ANGLE_TOL
    method: str = "sweep"                  # "sweep", "global" or "rotary" (tool_path_check)
    points_global: int = 0                 # points the sweep measured against the whole path
    chords_global: int = 0                 # chords of the fitted path measured globally
    feeds: dict | None = None              # the feed check (core.sweep_feeds); None: not made

    @property
    def angle_ok(self) -> bool:
        return self.max_angle_deviation_deg <= self.angle_tol_deg + ANGLE_RESOLUTION_DEG

    @property
    def feed_ok(self) -> bool:
        return self.feeds is None or not self.feeds["mismatches"]

    @property
    def ok(self) -> bool:
        return (self.point_ok and self.path_ok and self.angle_ok and self.feed_ok
                and not self.missing_lines)

    def as_dict(self) -> dict:
        """The figures as ``verify --json`` prints them: the fields, ``ok``,
        ``resolution_mm`` and ``schema`` (:data:`VERIFY_SCHEMA`). ``feeds`` is None where
        the feeds were not compared (rotary programs, no feed move), else ``checked`` (cutting
        points compared), ``mismatches`` (all counted), ``first`` (up to 20: ``kind``
        ``"feed"`` or ``"rapid"``, ``fitted_line``, ``original_line``, ``fitted_feed``,
        ``original_feed`` in mm/min), ``rel_tol``, ``abs_tol_mm_min``."""
        d = asdict(self)
        d["ok"] = self.ok
        d["resolution_mm"] = RESOLUTION_MM
        d["schema"] = VERIFY_SCHEMA
        return d


def verify_programs_global(original, fitted, tol: float, contour_tol: float | None = None,
                           angle_tol: float = DEFAULT_ANGLE_TOL) -> Verification:
    """The global check (reference for :func:`verify_programs`): measure (a) the largest distance of any cutting point of ``original`` to the feed path
    of ``fitted`` and (b) the largest distance of any point of ``fitted``'s feed path to
    ``original``'s feed polyline; (c) where the original moves rotary axes, the largest
    rotary difference at the matched points (:func:`nurbspost.gcode.rotary.angle_deviation`,
    checked against ``angle_tol`` degrees); list the non-motion lines of ``original`` missing from
    ``fitted``.

    Both are true Euclidean distances. The fitted path is sampled within
    :data:`RESOLUTION_MM`; (a) measures the points against that dense polyline, (b) bounds
    the distance along every chord of it (:func:`nurbspost.core.distance.polyline_deviation`,
    exact to :data:`BISECTION_MM`), so each figure is within ``RESOLUTION_MM + BISECTION_MM``
    of the true one. ``ok`` needs (a) <= ``tol`` and (b) <= ``contour_tol`` (default
    :func:`default_contour_tol`), each up to :data:`RESOLUTION_MM`, (c) <= ``angle_tol``,
    and no line missing. Where the original moves rotary axes, (a), (b) and (c) are measured
    in tip-and-rotary space (:func:`nurbspost.gcode.rotary.tool_path_check`: conservative
    bounds, each point paired with the path of its own orientation).
    """
    from .orient import orientation_deviation
    from .rotary import tool_path_check

    if contour_tol is None:
        contour_tol = default_contour_tol(tol)
    ori = orientation_deviation(original, fitted, tol, angle_tol, RESOLUTION_MM)  # five
    n_curves = sum(1 for b in fitted.blocks if b.motion in CURVE_MOTIONS and b.element is not None)
    rot = tool_path_check(original, fitted, tol, angle_tol, RESOLUTION_MM, BISECTION_MM,
                          contour_tol)
    if rot is not None:      # rotary axes move: measured in tip-and-rotary space
        return Verification(
            method="rotary", tol_mm=float(tol), points_checked=rot.points_checked,
            max_point_deviation_mm=rot.max_point_deviation_mm,
            max_path_deviation_mm=rot.max_path_deviation_mm,
            missing_lines=missing_lines(original, fitted), nurbs_curves=n_curves,
            contour_tol_mm=float(contour_tol),
            max_angle_deviation_deg=max(rot.max_angle_deviation_deg, ori or 0.0),
            angle_tol_deg=float(angle_tol))
    pts = cutting_points(original)
    fitted_polys = path_polylines(feed_elements(fitted), RESOLUTION_MM)
    d_a = points_to_polylines(pts, fitted_polys) if len(pts) else np.zeros(0)
    orig_polys = path_polylines(feed_elements(original), RESOLUTION_MM)
    if fitted_polys and orig_polys:
        d_b = polyline_deviation(fitted_polys, Segments(orig_polys), eps=BISECTION_MM)
    elif fitted_polys:
        d_b = float("inf")
    else:
        d_b = 0.0
    return Verification(
        tol_mm=float(tol), points_checked=int(len(pts)),
        max_point_deviation_mm=float(d_a.max(initial=0.0)),
        max_path_deviation_mm=float(d_b),
        missing_lines=missing_lines(original, fitted), nurbs_curves=n_curves,
        contour_tol_mm=float(contour_tol), angle_tol_deg=float(angle_tol),
        max_angle_deviation_deg=float(ori or 0.0), method="global")


_FEED = frozenset(FEED_MOTIONS)
_CURVES = frozenset(CURVE_MOTIONS)


@dataclass
class ProgramSummary:
    """What :func:`verify_summaries` needs of a program, collected from its blocks as they
    stream by (no block is kept): the feed path (:class:`~nurbspost.core.sweep.SampledPath`),
    the non-motion lines ``(line_no, text)``, all line texts (``keep_texts``), the number of
    curves, and whether a feed move turns a rotary axis or states an orientation vector (then
    the whole programs are needed: :func:`nurbspost.gcode.rotary.tool_path_check`,
    :func:`nurbspost.gcode.orient.orientation_deviation`)."""

    path: SampledPath
    plain: list
    text_items: list | None        # per line its text, per run of lines the run (keep_texts)
    n_curves: int
    rotary: bool
    blocks: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def texts(self) -> list | None:
        """All line texts (``keep_texts``), in order."""
        if self.text_items is None:
            return None
        out = []
        for t in self.text_items:
            if type(t) is str:
                out.append(t)
            else:
                out.extend(t.texts)
        return out


def summarize(blocks, keep_texts: bool = False, sag: float = SAG_MM,
              background=None) -> ProgramSummary:
    """A :class:`ProgramSummary` of the blocks of a program (any iterable, read once; also
    the Blocks, :class:`~nurbspost.gcode.runs.MoveRun` and
    :class:`~nurbspost.gcode.curve_runs.CurveRun` objects of
    :func:`~nurbspost.gcode.reader.read_items`: the same summary). ``background``: where
    the path's curves are sampled while the blocks are read
    (:class:`~nurbspost.core.sampled.PathBuilder`); the same summary."""
    pb = PathBuilder(sag, background)
    line, element = pb.line, pb.element
    # the reader's modes left open (an F#1, a G#1, a subprogram body): the feed unknown there
    und = getattr(getattr(blocks, "_it", None), "undecided", None)
    if und is None:
        und = ()
    stated = False                      # a numeric F read since the feed was left open
    plain, texts = [], ([] if keep_texts else None)
    n_curves = 0
    rotary = False
    n = 0
    feed, curves = _FEED, _CURVES
    for b in blocks:
        tb = type(b)
        if tb is MoveRun:               # plain G1 lines read as an array (gcode.runs)
            n += len(b)
            pb.lines(b.start, b.ends, _NAN if und and not stated and _open(und)
                     else _feed_of(b.state, None), b.line_no)
            if texts is not None:
                texts.append(b)
            continue
        if tb is CurveRun:              # a G06.2 curve's body (gcode.curve_runs)
            n += len(b)
            if texts is not None:
                texts.append(b)
            element(b.curve, _NAN if und and not stated and _open(und)
                    else _feed_of(b.state, b.curve), b.line_no - 1)   # its G06.2 line
            n_curves += 1
            if not rotary:              # as for the curve's last block (no = in a body)
                rotary = _turns(b.start, b.end)
            continue
        n += 1
        m = b.motion
        if texts is not None:
            texts.append(b.text)
        stated = _stated(b, und, stated) if und else False
        if m is None:
            plain.append((b.line_no, b.text))
            continue
        e = b.element
        if e is None or m not in feed:
            continue
        st = b.state
        f = st.feed
        if f is None or (und and not stated and _open(und)):
            f = _NAN
        elif st.feed_mode != "G94":
            f = _feed_of(st, e)
        if type(e) is Line:
            line(b.start, b.end, f, b.line_no)
        else:
            element(e, f, b.line_no)
            if m in curves:
                n_curves += 1
        if not rotary:
            t = b.text
            if "=" in t and _states_vector(t):   # orientation vectors (gcode.orient):
                rotary = True                       # the whole programs are needed
            elif ("A" in t or "B" in t or "C" in t or "a" in t or "b" in t or "c" in t
                    or m in curves):
                rotary = _turns(b.start, b.end)
    return ProgramSummary(pb.finish(), plain, texts, n_curves, rotary, n)


def _turns(start, end) -> bool:
    """Whether a move from ``start`` to ``end`` (6 values) turns a rotary axis: a finite,
    nonzero difference in A, B or C (an unknown position, nan, does not count)."""
    for x, y in zip(end[3:6], start[3:6]):
        d = float(x) - float(y)
        if d != 0.0 and isfinite(d):
            return True
    return False


def _states_vector(text: str) -> bool:
    """Whether a line states an orientation vector (``A3=``, also written ``A3 = ``)."""
    from .orient import orientation_words

    got = orientation_words(text)
    return got is not None and (got[0] == "twice" or got[1] is not None)


_RUN_LINE = re.compile(r"[ \t]*(?:[Nn][ \t]*[0-9]+[ \t]*)?(?:[Gg][ \t]*0*1[ \t]*)?"
                       r"(?:[KkXxYyZzRrFf][ \t]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[ \t]*)+")
"""Every line of a run (:class:`~nurbspost.gcode.runs.MoveRun`,
:class:`~nurbspost.gcode.curve_runs.CurveRun`) matches this, its line end stripped."""


def _missing(plain, items) -> list[int]:
    """:func:`missing_lines` on summaries (``items``: :attr:`ProgramSummary.text_items`).
    Only the lines whose text some non-motion line of the original has are indexed; the
    lines of a run are looked at only if such a text could be a run's line
    (:data:`_RUN_LINE`)."""
    from bisect import bisect_left

    wanted = {_strip_eol(t) for _, t in plain}
    if not wanted:
        return []
    in_runs = any(_RUN_LINE.fullmatch(w) for w in wanted)
    positions: dict[str, list[int]] = {}
    k = 0
    for e in items:
        if type(e) is str:
            lines = (e,)
        elif in_runs:
            lines = e.texts
        else:
            k += len(e)
            continue
        for t in lines:
            t = _strip_eol(t)
            if t in wanted:
                positions.setdefault(t, []).append(k)
            k += 1
    missing = []
    j = 0
    for line_no, t in plain:
        where = positions.get(_strip_eol(t), ())
        k = bisect_left(where, j)
        if k == len(where):
            missing.append(line_no)
        else:
            j = where[k] + 1
    return missing


def check_range(path, filename: str) -> None:
    """Raise :class:`~nurbspost.core.errors.InputError` naming the first line whose move
    reaches a coordinate of :data:`COORDINATE_LIMIT_MM` or more (or an infinite one) on the
    sampled ``path`` (a summary's :class:`~nurbspost.core.sampled.SampledPath`); unknown
    positions (nan) are not coordinates. Vectorised: one pass over the vertices."""
    from ..core.errors import InputError

    v = path.verts
    if not len(v):
        return
    with np.errstate(invalid="ignore"):
        far = np.abs(v) >= COORDINATE_LIMIT_MM
    if not far.any():
        return
    i, axis = (int(x[0]) for x in np.nonzero(far))
    line = 0
    if path.line is not None and len(v) > 1:
        for c in (i - 1, i):                 # the move into the vertex, else out of it
            if 0 <= c < len(path.line) and path.line[c]:
                line = int(path.line[c])
                break
    raise InputError(filename, line or None,
                     f"coordinate {'XYZ'[axis]}{float(v[i, axis]):.6g} mm is beyond what verify "
                     f"can check (|value| >= {COORDINATE_LIMIT_MM:.4g} mm: float64 holds it "
                     f"only to {float(np.spacing(abs(v[i, axis]))):.3g} mm)")


def verify_summaries(original: ProgramSummary, fitted: ProgramSummary, tol: float,
                     contour_tol: float | None = None,
                     angle_tol: float = DEFAULT_ANGLE_TOL, beside=None) -> Verification:
    """The checks of :func:`verify_programs` on two summaries (``fitted`` with its texts), by
    the sweep (:func:`nurbspost.core.sweep.sweep_check`; ``beside``: its second check run
    in another thread, the same figures). Raises ValueError for an original that moves rotary axes
    (those need the whole programs)."""
    if original.rotary:
        raise ValueError("rotary programs need verify_programs")
    if contour_tol is None:
        contour_tol = default_contour_tol(tol)
    limit_a = float(tol) + RESOLUTION_MM
    limit_b = float(contour_tol) + RESOLUTION_MM
    r = sweep_check(original.path, fitted.path, limit_a, limit_b, beside)
    feeds = None
    if r.feeds is not None:
        from ..core.sweep_feeds import FEED_ABS_MM_MIN, FEED_REL

        feeds = {"checked": r.feeds.checked, "mismatches": r.feeds.mismatches,
                 "first": r.feeds.first, "rel_tol": FEED_REL, "abs_tol_mm_min": FEED_ABS_MM_MIN}
    return Verification(feeds=feeds,
        tol_mm=float(tol), points_checked=r.points_checked,
        max_point_deviation_mm=r.max_point_deviation_mm,
        max_path_deviation_mm=r.max_path_deviation_mm,
        missing_lines=_missing(original.plain, fitted.text_items), nurbs_curves=fitted.n_curves,
        contour_tol_mm=float(contour_tol), angle_tol_deg=float(angle_tol), method="sweep",
        points_global=r.points_global, chords_global=r.chords_global)


def verify_programs(original, fitted, tol: float, contour_tol: float | None = None,
                    angle_tol: float = DEFAULT_ANGLE_TOL) -> Verification:
    """Measure (a) the largest distance of any cutting point of ``original`` to the feed path
    of ``fitted`` and (b) the largest distance of any point of ``fitted``'s feed path to
    ``original``'s feed polyline; (c) where the original moves rotary axes, the largest
    rotary difference at the matched points; list the non-motion lines of ``original``
    missing from ``fitted``.

    Three-axis programs are swept in order (:mod:`nurbspost.core.sweep`): (a) is the distance
    to the matched part of the fitted path (a Newton foot point on the curve for the largest
    figures, so the true point-to-curve distance there; an upper bound of the distance to the
    whole path), (b) an upper bound from chord-error bounds (exact to about
    :data:`~nurbspost.core.sweep.SAG_MM`); wherever the sweep's bound exceeds ``tol`` or
    ``contour_tol``, the point or chord is measured against the whole other path, so a
    failure is never an artefact of the sweep. ``ok`` needs (a) <= ``tol`` and (b) <=
    ``contour_tol`` (default :func:`default_contour_tol`), each up to :data:`RESOLUTION_MM`,
    (c) <= ``angle_tol``, and no line missing. Programs that move rotary axes are measured in
    tip-and-rotary space (:func:`nurbspost.gcode.rotary.tool_path_check`).
    """
    so = summarize(original.blocks)
    check_range(so.path, original.filename)
    sf = summarize(fitted.blocks, keep_texts=True)
    check_range(sf.path, fitted.filename)
    if so.rotary:
        return verify_programs_global(original, fitted, tol, contour_tol, angle_tol)
    return verify_summaries(so, sf, tol, contour_tol, angle_tol)
