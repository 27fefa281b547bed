"""Chains with rotary axes (A B C) in a read program, and what becomes of each (issue 10).

A *tool chain* is a maximal run of G01 blocks, in G90, outside cutter compensation and
transforms, between known points, whose words are only G1/G01, N, X, Y, Z, A, B, C and F (no
comment, no block delete), with at least one rotary word, and one feed mode: either G94 with one
feed, or G93 (inverse time, a new F on every block). Blocks that :func:`find_chains` would take
(X Y Z only) join a tool chain they sit in.

Decision per chain (``ToolChain.decision``, listed in the fit report):

``"fit"``
    fitted, tool tip and moving rotary axes in one NURBS (:func:`nurbspost.core.rotary.
    fit_tool_chain`), written as Fanuc G06.2 with the rotary words in the control-point
    blocks ("NURBS interpolation for 5-axis machining"). That function interpolates the tool
    *tip* and needs tool centre point control: the chain must run under G43.4/G43.5, or the
    user says with ``--five-axis-nurbs`` that the control is in TCP mode by other means
    (a LinuxCNC TCP kinematics switched by an M code, say).
``"fit-xyz"``
    the rotary axes are written but never move along the chain (``A0.`` on every block): a
    three-axis chain, fitted as one; the rotary words are left out of the curve (G06.2 keeps an
    omitted axis where it is). No TCP needed.
``"fit-static"``
    the rotary axes move, but not under G43.4/G43.5 and without ``--five-axis-nurbs``: the
    chain is fitted, and only pieces where the rotary axes stand still are written as
    (three-axis) curves; pieces where they move stay G01.
``"keep"``
    stays G01 byte for byte; ``reason`` says why (no TCP, three rotary axes, G93 without
    ``--g93-to-g94`` -- G06.2 is refused in G93, Fanuc alarm PS1006 --, G93 with a varying
    implied tip feed, too few points).

G93 with ``--g93-to-g94``: the implied tip feed of a block is its tip path length over its time
``1/F`` (mm/min). A G93 run is first cut where its implied feed changes by more than 2 %
(:func:`_constant_feed_runs`), as an F change cuts a G94 chain. When the implied feeds of all
blocks of a chain lie within 2 % of their
median (``max - min <= 0.02 * median``), the chain is written in G94 at that median feed
(``G94`` before each curve, ``G93 G01`` after it), fitted; otherwise it stays G01. A block
whose tip does not move (the tool only turns) has an implied tip feed of 0, so its chain stays
G01.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from .tokens import _lazy_findall as _findall

AXES = "XYZABC"
_WORDS = frozenset("GNXYZABCF")
G93_FEED_SPREAD = 0.02
ROTARY_DECIMALS = 3
TCP_CODES = ("G43.4", "G43.5", "TRAORI")
"""Tool centre point control: Fanuc/ISO G43.4/G43.5, Sinumerik TRAORI (read by
:mod:`nurbspost.gcode.orient`)."""


@dataclass
class ToolChain:
    """Blocks ``first..last``; ``points`` ``(m, 3 + r)`` tip (mm) and the moving rotary axes
    ``axes[3:]`` (degrees, as written); ``feed`` mm/min (the G94 feed, or the implied tip feed
    of a converted G93 chain); ``g93``: written in G94 between ``G94`` and ``G93 G01``."""

    first: int
    last: int
    points: np.ndarray
    feed: float | None
    axes: str = "XYZ"
    g93: bool = False
    decision: str = "keep"
    reason: str = ""
    implied_feed: dict = field(default_factory=dict)
    rotary_decimals: int = 3

    def summary(self, program) -> dict:
        b = program.blocks
        out = {"first_line": b[self.first].line_no, "last_line": b[self.last].line_no,
               "blocks": self.last - self.first + 1, "axes": self.axes,
               "feed_mode": "G93" if (self.g93 or b[self.first].state.feed_mode == "G93")
               else "G94", "decision": self.decision, "reason": self.reason}
        out.update(self.implied_feed)
        return out


def _eligible(b) -> bool:
    if b.motion != "G1" or b.element is None or b.comments:
        return False
    st = b.state
    if st.distance != "G90" or st.cutter_comp != "G40" or st.feed_mode not in ("G93", "G94"):
        return False
    if not b.fittable:          # a fittable block has only G1 N X Y Z F words, no '/'
        # the tokens of the text (the fast tokenizer's strings; building Words costs more):
        # only letter words of _WORDS with a number, G only as G1; anything else ('/', a
        # stray character) keeps the block out
        for tok in _findall(b.text):
            c = tok[0].upper()
            if c not in _WORDS or len(tok) < 2:
                return False
            if c == "G" and float(tok[1:]) != 1.0:
                return False
    # all 12 coordinates finite (a NaN or inf makes the sum non-finite; an overflow of the
    # sum only rejects a block, never admits one)
    return math.isfinite(b.start.sum() + b.end.sum())


_ROTARY_WORD = re.compile(r"(?<![A-Za-z])[ABCabc]\s*[+-]?(?:[0-9]|\.[0-9])")
_ROTARY_DECIMALS = re.compile(r"(?<![A-Za-z])[ABCabc]\s*[+-]?[0-9]*\.([0-9]+)")
_COMMENTS = re.compile(r"\([^)]*\)?|;.*")


def _code(text: str) -> str:
    """``text`` without its comments."""
    return _COMMENTS.sub(" ", text) if ("(" in text or ";" in text) else text


def _has_rotary(b) -> bool:
    """Whether the block has an A, B or C word (on its text, without building Words)."""
    return _ROTARY_WORD.search(_code(b.text)) is not None


def rotary_statements(blocks, stated=frozenset()) -> tuple[list, frozenset]:
    """``(first, stated)``: for each block whether it is the first to state a rotary axis
    absolutely (in G90), ``stated`` the axes stated before ``blocks`` (a segment of a longer
    program, :mod:`nurbspost.pipeline.rotary_stream`) and then after them. The reader starts
    every axis at an assumed 0; for a rotary axis nothing like the first point of a chain
    marks that assumption, so the block that first states it (``A0.`` from wherever the machine
    is) is no chain block: it stays as written, and a chain may start after it."""
    stated = set(stated)
    first = [False] * len(blocks)
    if len(stated) == 3:
        return first, frozenset(stated)
    for k, b in enumerate(blocks):
        t = b.text
        if not ("A" in t or "B" in t or "C" in t or "a" in t or "b" in t or "c" in t):
            continue
        if b.state.distance != "G90":
            continue
        new = {m.group()[0].upper() for m in _ROTARY_WORD.finditer(_code(t))} - stated
        if new:
            first[k] = True
            stated |= new
            if len(stated) == 3:
                break
    return first, frozenset(stated)


def find_tool_chains(program, *, five_axis_nurbs: bool = False, g93_to_g94: bool = False,
                     min_points: int = 4) -> list[ToolChain]:
    """Every tool chain of ``program`` with its decision (see the module docstring). The
    block that first states a rotary axis is never part of one (:func:`rotary_statements`;
    ``program.rotary_stated``: the axes stated before its first block, for a part of a
    program)."""
    blocks = program.blocks
    n = len(blocks)
    out = []
    first_statement, _ = rotary_statements(blocks, getattr(program, "rotary_stated", ()))
    i = 0
    while i < n:
        b = blocks[i]
        g93_xyz = g93_to_g94 and b.state.feed_mode == "G93"
        if first_statement[i] or not (_eligible(b) and (_has_rotary(b) or b.fittable
                                                        or g93_xyz)):
            i += 1
            continue
        mode = b.state.feed_mode
        feed = b.state.feed
        j = i + 1
        while j < n:
            bj = blocks[j]
            if first_statement[j] or not (_eligible(bj) and bj.state.feed_mode == mode):
                break
            if mode == "G94" and bj.state.feed != feed:
                break
            j += 1
        last = j - 1
        runs = _constant_feed_runs(blocks, i, last) if (mode == "G93" and g93_to_g94) \
            else [(i, last)]
        for a, z in runs:
            # a G93 chain without rotary words too: --g93-to-g94 writes it in G94 as a
            # three-axis chain when its implied feed is constant
            if (mode == "G93" and g93_to_g94) or any(_has_rotary(x) for x in blocks[a:z + 1]):
                out.append(_decide(program, a, z, mode, feed, five_axis_nurbs, g93_to_g94,
                                   min_points))
        i = j
    return out


def _constant_feed_runs(blocks, first: int, last: int) -> list[tuple[int, int]]:
    """A G93 run ``first..last`` cut where its implied tip feed changes (with
    ``--g93-to-g94``): maximal runs, from the start on, whose implied feeds (tip length times
    the block's F) stay within :data:`G93_FEED_SPREAD` of their smallest (``max - min <= 0.02
    min``, which implies the median rule of :func:`_decide`); a block with no implied feed (a
    standing tip, no F) is a run of its own. So a plunge at another feed before a constant
    pass only cuts the chain there, as an F change does in G94."""
    feeds = []
    for k in range(first, last + 1):
        b = blocks[k]
        tip = float(np.linalg.norm(np.asarray(b.end[:3]) - np.asarray(b.start[:3])))
        feeds.append(tip * b.f_word if b.f_word else 0.0)
    runs = []
    a = first
    lo = hi = feeds[0]
    for k in range(first + 1, last + 1):
        f = feeds[k - first]
        nlo, nhi = min(lo, f), max(hi, f)
        if f > 0 and lo > 0 and nhi - nlo <= G93_FEED_SPREAD * nlo:
            lo, hi = nlo, nhi
            continue
        runs.append((a, k - 1))
        a, lo, hi = k, f, f
    runs.append((a, last))
    return runs


def _decide(program, first, last, mode, feed, five_axis, g93_to_g94, min_points) -> ToolChain:
    blocks = program.blocks
    full = np.empty((last - first + 2, 6))
    full[0] = blocks[first].start
    full[1:] = [blocks[k].end for k in range(first, last + 1)]
    moving = [j for j in range(3, 6) if np.ptp(full[:, j]) > 0]
    axes = "XYZ" + "".join(AXES[j] for j in moving)
    pts = full[:, [0, 1, 2] + moving]
    ch = ToolChain(first, last, pts, feed, axes)
    # the rotary words' own precision (at least 3 decimals, at most 5): the curve's first
    # control point is then exactly the position the previous block reached
    seen = max((len(m) for k in range(max(0, first - 1), last + 1)
                for m in _ROTARY_DECIMALS.findall(_code(blocks[k].text))), default=0)
    ch.rotary_decimals = min(max(ROTARY_DECIMALS, seen), ROTARY_DECIMALS + 2)
    tip_steps = np.linalg.norm(np.diff(full[:, :3], axis=0), axis=1)

    def keep(why):
        ch.decision, ch.reason = "keep", why
        return ch

    if len(pts) < min_points:
        return keep(f"fewer than {min_points} points")
    if mode == "G93":
        times = np.array([1.0 / blocks[k].f_word if blocks[k].f_word else np.nan
                          for k in range(first, last + 1)])
        implied = tip_steps / times
        if np.all(np.isfinite(implied)):
            med = float(np.median(implied))
            spread = float(implied.max() - implied.min())
            ch.implied_feed = {"implied_feed_median": round(med, 3),
                               "implied_feed_spread": round(spread / med, 4) if med > 0 else None}
        else:
            med, spread = 0.0, np.inf
        if not g93_to_g94:
            return keep("G93 inverse time: G06.2 is refused in G93 (Fanuc alarm PS1006); "
                        "kept G01 (--g93-to-g94 converts chains of constant implied tip feed)")
        if not (med > 0 and spread <= G93_FEED_SPREAD * med):
            return keep("G93 with an implied tip feed varying by more than "
                        f"{100 * G93_FEED_SPREAD:.0f} % (or a block where only the tool turns)")
        ch.g93 = True
        ch.feed = med
    if len(moving) > 2:
        return keep("three rotary axes move")
    if not moving:
        ch.decision, ch.reason = "fit-xyz", "rotary axes written but constant: a 3-axis chain"
        return ch
    tcp = all(blocks[k].state.tool_length in TCP_CODES for k in range(first, last + 1))
    if not (tcp or five_axis):
        ch.decision = "fit-static"
        ch.reason = ("rotary axes move outside tool centre point control (G43.4/G43.5): only "
                     "pieces where they stand still are fitted (3-axis curves); "
                     "--five-axis-nurbs fits all when the control is in TCP mode otherwise")
        return ch
    ch.decision = "fit"
    ch.reason = (f"under {blocks[first].state.tool_length}" if tcp else "--five-axis-nurbs")
    if ch.g93:
        ch.reason += ", G93 chain written in G94 at its implied tip feed"
    return ch


def overlaps(chain, tool_chains) -> bool:
    """Whether a three-axis ``chain`` shares a block with one of ``tool_chains``."""
    return any(chain.first <= t.last and t.first <= chain.last for t in tool_chains)


# ---------------------------------------------------------------------------------------------
# measuring: rotary deviation of a fitted program from its original

from .verify import FEED_MOTIONS  # noqa: E402  (verify imports this module lazily)


def tool_paths(program, angle_scale: float, resolution: float) -> list:
    """The feed path of ``program`` as polylines in tip-and-rotary space: ``(k, 6)`` arrays of
    X Y Z (mm) and A B C (degrees times ``angle_scale``, NaN as 0), one per run of feed moves
    that join. Lines and arcs turn their rotary axes linearly from start to end; a G06.2
    :class:`~nurbspost.core.rotary.ToolPathCurve` turns them along its own rotary control
    points (sampled within ``resolution`` in that space); other curves keep them.

    Runs of consecutive lines are taken as arrays (their starts and ends stacked once), which
    gives the same polylines as block by block: a line joins the run when its start is within
    1e-9 of the run's last point (in the scaled space)."""
    from ..core.curve import NurbsCurve
    from ..core.path import Line
    from ..core.rotary import ToolPathCurve

    segs = []                   # (k, 6) pieces in program order, scaled
    lines_s, lines_e = [], []   # a pending run of consecutive lines (unscaled)

    def flush_lines():
        if not lines_s:
            return
        st = np.array(lines_s, dtype=float)
        en = np.array(lines_e, dtype=float)
        lines_s.clear()
        lines_e.clear()
        st = np.where(np.isfinite(st), st, 0.0)
        en = np.where(np.isfinite(en), en, 0.0)
        st[:, 3:] *= angle_scale
        en[:, 3:] *= angle_scale
        # where a line does not start at the previous one's end, a new piece begins
        brk = np.flatnonzero(np.abs(st[1:] - en[:-1]).max(axis=1) > 1e-9) + 1
        edges = np.concatenate([[0], brk, [len(st)]])
        for i0, i1 in zip(edges[:-1], edges[1:]):
            seg = np.empty((i1 - i0 + 1, 6))
            seg[0] = st[i0]
            seg[1:] = en[i0:i1]
            segs.append(seg)

    for b in program.blocks:
        el = b.element
        if b.motion not in FEED_MOTIONS or el is None:
            continue
        if type(el) is Line:
            lines_s.append(b.start)
            lines_e.append(b.end)
            continue
        start = np.where(np.isfinite(b.start), b.start, 0.0)
        end = np.where(np.isfinite(b.end), b.end, 0.0)
        if isinstance(el, ToolPathCurve):
            full = el.full()
            idx = [AXES.index(a) for a in el.axes]
            scaled = np.array(full.control_points)
            scaled[:, 3:] *= angle_scale
            _, smp = NurbsCurve(full.degree, full.knots, scaled, full.weights).sample_by_chord(
                resolution)
            seg = np.tile(start, (len(smp), 1))
            seg[:, :3] = smp[:, :3]
            seg[:, idx] = smp[:, 3:] / angle_scale
            seg[-1, 3:] = end[3:]
        elif hasattr(el, "sample_by_chord"):
            _, smp = el.sample_by_chord(resolution)
            smp = np.asarray(smp, dtype=float)[:, :3]
            seg = np.tile(start, (len(smp), 1))
            seg[:, :3] = smp
            f = np.linspace(0.0, 1.0, len(smp))[:, None]
            seg[:, 3:] = start[3:] + f * (end[3:] - start[3:])
        else:
            continue
        flush_lines()
        seg = np.array(seg, dtype=float)
        seg[:, 3:] *= angle_scale
        segs.append(seg)
    flush_lines()
    polys, run = [], []
    for seg in segs:
        if run and np.abs(run[-1][-1] - seg[0]).max() <= 1e-9:
            run.append(seg[1:])
        else:
            if run:
                polys.append(np.vstack(run))
            run = [seg]
    if run:
        polys.append(np.vstack(run))
    return polys


def moves_rotary(program) -> bool:
    """Whether a feed move of ``program`` changes a (known) rotary axis."""
    for b in program.blocks:
        if b.motion in FEED_MOTIONS and b.element is not None:
            d = np.asarray(b.end[3:]) - np.asarray(b.start[3:])
            if np.any(np.abs(np.where(np.isfinite(d), d, 0.0)) > 0):
                return True
    return False


def cutting_points_6d(program) -> np.ndarray:
    """Start and end (X Y Z A B C) of every feed move with a known tip, ``(k, 6)``."""
    out = []
    prev = None
    for b in program.blocks:
        if b.motion in FEED_MOTIONS and b.element is not None:
            if b.start is not prev:
                out.append(b.start)
            out.append(b.end)
            prev = b.end
    return np.array(out, dtype=float).reshape(-1, 6)


@dataclass
class ToolPathCheck:
    points_checked: int
    max_point_deviation_mm: float
    max_path_deviation_mm: float
    max_angle_deviation_deg: float


POSITION_SCALE_DIVISOR = 20.0
"""(a) and (b) weigh rotary degrees ``tol / angle_tol / 20`` mm: enough to keep the stacked
passes of a rotary raster apart, little enough that the rotary term cannot make a tip within
``tol`` look farther (at most ``sqrt(tol^2 + (tol / 20)^2)``)."""


PATH_SCALE_DIVISOR = 5.0
"""(b) weighs rotary degrees ``tol / angle_tol / 5`` mm: the passes of a rotary raster stay
apart for the search (a few passes in reach instead of all), and the rotary term adds at most
``angle difference * tol / angle_tol / 5`` to the path figure (1 um per 0.01 deg at the
defaults), well inside the contour band's allowance beyond ``tol``."""


def tool_path_check(original, fitted, tol: float, angle_tol: float, resolution: float,
                    bisection: float, contour_tol: float = float("inf")) -> ToolPathCheck | None:
    """The checks of :func:`nurbspost.gcode.verify.verify_programs` for a program that moves
    rotary axes (None when ``original`` moves none), measured in tip-and-rotary space.

    Why: in machine coordinates the passes of a four- or five-axis program lie on top of each
    other (a rotary raster cuts every pass at the same X Y Z, the part turned), so a tip-only
    distance pairs a point with any pass and costs a search among all of them. Weighing the
    rotary axes too pairs each point with the path of its own orientation.

    * (a) point -> fitted path: rotary degrees count ``tol / angle_tol / 20`` mm
      (:data:`POSITION_SCALE_DIVISOR`); (a) is the tip distance at the nearest point so found,
      an upper bound of the tip-only distance.
    * (b) fitted path -> original polyline: rotary degrees count ``tol / angle_tol / 5`` mm
      (:data:`PATH_SCALE_DIVISOR`); the distance in that space, an upper bound of the
      tip-only figure (by at most the rotary term).
    * Where (a) exceeds ``tol`` at some points, or (b) exceeds ``contour_tol``, those figures
      are measured again tip-only (X Y Z, :mod:`nurbspost.core.distance`), exactly as for a
      three-axis program: the weighted space only speeds up the common case, it never fails
      a path that the tip-only check passes (a steep rotary step -- the tool turning a lot
      over a short tip move -- puts the weighted distance far above the tip's).
    * (c) the largest rotary difference, in degrees, at the point of the fitted path nearest to
      each cutting point with rotary degrees counting ``tol / angle_tol`` mm (a fit that keeps
      its promises -- tip within ``tol`` and rotary within ``angle_tol`` at one parameter --
      has a point within ``sqrt(2) tol`` there, so its nearest point is no farther).
    """
    from ..core.distance import Segments, polyline_deviation

    if not moves_rotary(original):
        return None
    s = tol / angle_tol
    s_pos = s / POSITION_SCALE_DIVISOR
    raw = cutting_points_6d(original)
    raw = np.where(np.isfinite(raw), raw, 0.0)
    fitted_c = tool_paths(fitted, s, resolution)
    if not fitted_c:
        return ToolPathCheck(len(raw), float("inf"), 0.0, float("inf"))

    def rescale(polys, f):
        out = []
        for p in polys:
            q = p.copy()
            q[:, 3:] *= f
            out.append(q)
        return out

    def nearest_foot(polys, scale):
        pts = raw.copy()
        pts[:, 3:] *= scale
        segs = Segments(polys)
        _, j = segs.nearest(pts)
        a, b = segs.A[j], segs.B[j]
        ab = b - a
        ll = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("ij,ij->i", pts - a, ab) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        return pts, a + t[:, None] * ab

    pts_c, foot_c = nearest_foot(fitted_c, s)
    ang = np.abs(foot_c[:, 3:] - pts_c[:, 3:]).max(axis=1) / s
    fitted_p = rescale(fitted_c, 1.0 / POSITION_SCALE_DIVISOR)
    pts_p, foot_p = nearest_foot(fitted_p, s_pos)
    tip = np.linalg.norm(foot_p[:, :3] - pts_p[:, :3], axis=1)
    over = np.flatnonzero(tip > tol)
    if over.size:   # tip-only, exactly (the weighted pairing is an upper bound)
        from ..core.distance import path_polylines, points_to_polylines
        from .verify import feed_elements

        polys3 = path_polylines(feed_elements(fitted), resolution)
        tip[over] = np.minimum(tip[over], points_to_polylines(raw[over, :3], polys3))
    s_band = s / PATH_SCALE_DIVISOR
    orig_b = tool_paths(original, s_band, resolution)
    d_b = (polyline_deviation(rescale(fitted_c, 1.0 / PATH_SCALE_DIVISOR), Segments(orig_b),
                              eps=bisection) if orig_b else float("inf"))
    if d_b > contour_tol:   # tip-only, exactly
        from ..core.distance import path_polylines
        from .verify import feed_elements

        f3 = path_polylines(feed_elements(fitted), resolution)
        o3 = path_polylines(feed_elements(original), resolution)
        d_b = min(d_b, polyline_deviation(f3, Segments(o3), eps=bisection)) if o3 else d_b
    return ToolPathCheck(len(raw), float(tip.max(initial=0.0)), float(d_b),
                         float(ang.max(initial=0.0)))
