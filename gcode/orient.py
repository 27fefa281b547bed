"""Orientation vectors (Sinumerik ``A3= B3= C3=``): reading them, the chains that state them,
and measuring a fitted program's tool axis against them (issue 10, item 5).

Reading (:func:`read_orientation_line`, on the interpreter's ``LINE_READERS`` seam)
----------------------------------------------------------------------------------
A line whose code (outside comments) has ``A3=``, ``B3=`` or ``C3=`` words, or one of the
Sinumerik orientation keywords (:data:`KEYWORDS`: ``TRAORI``, ``TRAFOOF``, ``ORIWKS``,
``ORIMKS``, ``ORIVECT``, ``ORIAXES``, ``ORIPLANE``, ``ORICURVE``, ...), is read here: the
vector words and keywords are taken out and the rest of the line is read by the interpreter
as any block (so ``G1 X.. Y.. Z.. A3=.. B3=.. C3=..`` is a G1 move of the tool tip); the
block's text stays the line as written (passed through byte for byte) and it is never
*fittable* as a three-axis block. Lines without these words never reach this reader's
parsing (a substring test first), so no other dialect's line changes meaning.

As the Sinumerik programming manual states for direction vectors: a block that programs any
of ``A3 B3 C3`` states the whole vector (components not programmed are zero), its length is of
no significance (normalised here; a zero vector is an error), it points from the tip towards
the tool holder. The orientation is modal: a block without vector words keeps it. Rotary
*machine* axes (``A= B= C=``, ``A B C`` words) are left to :mod:`nurbspost.gcode.rotary`.

Chains (:func:`find_vector_chains`)
-----------------------------------
A vector chain is a maximal run of G1 blocks in G90/G40/G94 at one feed, with only G1 N X Y Z
F and vector words, no comment, tip moving between known points, machine rotary axes still,
with a known orientation at its start and at least one block stating a vector. Its points are
the tip positions, its vectors the orientation in force at each (modal). Decision: ``fit``
with ``--format bspline`` (written as ``ORICURVE`` + ``BSPLINE`` with ``XH= YH= ZH=``,
:mod:`nurbspost.gcode.siemens`), else ``keep`` (no other format has a kinematics-free
orientation form).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..core.orient import unit_vectors
from .flow import SIEMENS_RESETS

_NUM = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)"
KEYWORDS = ("TRAORI", "TRAFOOF", "ORIWKS", "ORIMKS", "ORIVECT", "ORIAXES", "ORIPLANE",
            "ORICURVE", "ORIEULER", "ORIRPY", "ORIVIRT1", "ORIVIRT2", "ORIMACHAX",
            "ORIVIRTAX")
INTERPOLATION_KEYWORDS = ("ORIVECT", "ORIAXES", "ORIPLANE", "ORICURVE")
"""Sinumerik orientation interpolation modes (G-code group 51 and its neighbour)."""
DEFAULT_INTERPOLATION = "ORIVECT"
"""Restated after a dual curve when the program stated no mode before the chain (the
large-circle interpolation of the vector; the machine's default is machine data and not
known here)."""
_ORI_WORD = re.compile(r"(?<![A-Za-z0-9.])([ABCabc])3\s*=\s*(" + _NUM + r")|(?<![A-Za-z])("
                       + "|".join(KEYWORDS) + r")(?![A-Za-z0-9_])(?:\s*\(\s*[0-9]*\s*\))?",
                       re.IGNORECASE)
_COMMENT = re.compile(r"\([^)]*\)?|;.*")
_HINT = re.compile(r"=|ORI|TRA", re.IGNORECASE)
"""A line without any of these has neither vector words nor orientation keywords."""


def _code_spans(raw: str):
    """``[(start, end)]`` of the parts of ``raw`` outside comments."""
    out, pos = [], 0
    for m in _COMMENT.finditer(raw):
        out.append((pos, m.start()))
        pos = m.end()
    out.append((pos, len(raw)))
    return out


def orientation_words(raw: str):
    """``(stripped, vector or None, keywords)`` of a line: the line with its vector words and
    orientation keywords (outside comments) blanked out, the stated vector (A3 B3 C3, zeros
    for those not programmed, as written) and the keywords; None when it has neither."""
    if _HINT.search(raw) is None:
        return None
    found = []
    for a, b in _code_spans(raw):
        found.extend(m for m in _ORI_WORD.finditer(raw, a, b))
    if not found:
        return None
    vec = {}
    keys = []
    chars = list(raw)
    for m in found:
        if m.group(1):
            c = m.group(1).upper()
            if c in vec:
                return ("twice", c)
            vec[c] = float(m.group(2))
        else:
            keys.append(m.group(3).upper())
        chars[m.start():m.end()] = " " * (m.end() - m.start())
    v = [vec.get(c, 0.0) for c in "ABC"] if vec else None
    return "".join(chars), v, keys


def read_orientation_line(it, idx, line_no, text_i, raw, state, cur, known):
    """``LINE_READERS``: a line with orientation vector words or keywords, else None."""
    from .model import Block

    got = orientation_words(raw)
    if got is None:
        return None
    if got[0] == "twice":
        raise it.error(line_no, f"{got[1]}3 twice in one block")
    stripped, vec, keys = got
    if vec is not None:
        if not any(vec):
            raise it.error(line_no, "orientation vector A3 B3 C3 is zero")
        it.orientation = unit_vectors(vec)[0]
    if "TRAFOOF" in keys:
        it.orientation = None
        it.transform.difference_update(SIEMENS_RESETS["TRAFOOF"])   # TRANSMIT/TRACYL end too
    for k in keys:
        if k in INTERPOLATION_KEYWORDS:
            it.ori_mode = k
    if not stripped.strip(" \t\r\n"):
        comments = tuple(m.group(0).strip("(); \t") for m in _COMMENT.finditer(raw))
        blk = Block(idx, line_no, text_i, (), comments, state.copy(), state.position,
                    state.position, None, None, False, None)
    else:
        blk, cur, known = it._slow_block(idx, line_no, text_i, stripped, state, cur, known,
                                         None)
        blk.fittable = False        # never a three-axis block: it carries the orientation
    # TRAORI: the Sinumerik five-axis transformation, tool centre point control like G43.4
    # (the tool-length modal state says so; TRAFOOF ends it)
    if "TRAORI" in keys:
        blk.state.tool_length = "TRAORI"
    elif "TRAFOOF" in keys and blk.state.tool_length == "TRAORI":
        blk.state.tool_length = "G49"
    return blk, cur, known


def block_vector(b):
    """The vector a block states (A3 B3 C3 as written, zeros where not programmed), or None."""
    got = orientation_words(b.text)
    if got is None or got[0] == "twice":
        return None
    return got[1]


def block_keywords(b) -> list:
    got = orientation_words(b.text)
    return [] if got is None or got[0] == "twice" else got[2]


# ---------------------------------------------------------------------------------------------
# chains
_WORDS = frozenset("GNXYZF")


@dataclass
class VectorChain:
    """Blocks ``first..last``; ``points`` ``(m, 3)`` tip (mm), ``vectors`` ``(m, 3)`` unit tool
    axes; ``ori_mode`` the orientation interpolation keyword in force before the chain (written
    again after a dual curve), ``feed`` mm/min."""

    first: int
    last: int
    points: np.ndarray
    vectors: np.ndarray
    feed: float | None
    ori_mode: str = DEFAULT_INTERPOLATION
    decision: str = "keep"
    reason: str = ""
    axes: str = "XYZ"
    g93: bool = False
    rotary_decimals: int = 3

    def summary(self, program) -> dict:
        b = program.blocks
        return {"first_line": b[self.first].line_no, "last_line": b[self.last].line_no,
                "blocks": self.last - self.first + 1, "axes": "XYZ+A3B3C3",
                "feed_mode": "G94", "decision": self.decision, "reason": self.reason}


def _eligible(b) -> bool:
    if b.motion != "G1" or b.element is None or b.comments:
        return False
    st = b.state
    if st.distance != "G90" or st.cutter_comp != "G40" or st.feed_mode != "G94":
        return False
    if b.text.lstrip().startswith("/"):
        return False
    for w in b.words:
        if w.letter not in _WORDS or not w.text:
            return False
        if w.letter == "G" and w.value != 1:
            return False
    s, e = b.start, b.end
    if not (np.all(np.isfinite(s[:3])) and np.all(np.isfinite(e[:3]))):
        return False
    # machine rotary axes stand still (NaN = never stated on both ends)
    d = e[3:] - s[3:]
    return bool(np.all((d == 0) | (np.isnan(s[3:]) & np.isnan(e[3:]))))


def has_vectors(program) -> bool:
    """Whether some block of ``program`` states an orientation vector."""
    return any(_HINT.search(b.text) is not None and block_vector(b) is not None
               for b in program.blocks)


def find_vector_chains(program, fmt: str = "g06.2", min_points: int = 4) -> list:
    """Every vector chain of ``program`` with its decision (see the module docstring)."""
    blocks = program.blocks
    if not has_vectors(program):
        return []
    # the orientation in force after each block (modal), and the interpolation mode
    ori = None
    mode = DEFAULT_INTERPOLATION
    after, modes = [], []
    vec_of = []
    for b in blocks:
        got = orientation_words(b.text)
        v, keys = (got[1], got[2]) if got is not None and got[0] != "twice" else (None, [])
        if "TRAFOOF" in keys:
            ori = None
        for k in keys:
            if k in INTERPOLATION_KEYWORDS:
                mode = k
        if v is not None and any(v):
            ori = unit_vectors(v)[0]
        vec_of.append(v)
        after.append(ori)
        modes.append(mode)
    out = []
    n = len(blocks)
    i = 0
    while i < n:
        if not (_eligible(blocks[i]) and i > 0 and after[i - 1] is not None):
            i += 1
            continue
        feed = blocks[i].state.feed
        j = i + 1
        while j < n and _eligible(blocks[j]) and blocks[j].state.feed == feed:
            j += 1
        last = j - 1
        if any(vec_of[k] is not None for k in range(i, last + 1)):
            pts = np.vstack([blocks[i].start[:3]] + [blocks[k].end[:3]
                                                     for k in range(i, last + 1)])
            vecs = np.vstack([after[i - 1]] + [after[k] for k in range(i, last + 1)])
            ch = VectorChain(i, last, pts, vecs, feed, modes[i - 1])
            if len(pts) < min_points:
                ch.reason = f"fewer than {min_points} points"
            elif fmt != "bspline":
                ch.reason = ("orientation vectors (A3= B3= C3=) are written as Sinumerik "
                             "BSPLINE with ORICURVE (XH= YH= ZH=) only: --format bspline")
            elif modes[i - 1] == "ORICURVE":
                ch.reason = "the program is in ORICURVE already"
            else:
                ch.decision, ch.reason = "fit", "dual curve: tip and XH YH ZH on one parameter"
            out.append(ch)
        i = j
    return out


# ---------------------------------------------------------------------------------------------
# measuring: the tool axis of a fitted program against the original's vectors

def oriented_paths(program, scale: float, resolution: float) -> list:
    """The feed path of ``program`` where its orientation is known, as ``(k, 6)`` polylines:
    X Y Z (mm) and the unit tool axis in degrees of arc times ``scale`` (mm per degree).
    G1 lines turn the axis linearly in those components from the orientation before to the
    one after (the direction is then on the great-circle arc between them); a dual curve
    (:class:`~nurbspost.core.orient.DualCurve`) turns it as ``H(u) - P(u)``. Moves whose
    orientation is unknown end a polyline."""
    from ..core.orient import DualCurve
    from ..core.path import Line

    polys, run = [], []
    ori = None
    k = np.degrees(1.0) * scale

    def close():
        if run:
            polys.append(np.vstack(run))
            run.clear()

    for b in program.blocks:
        before = ori
        got = orientation_words(b.text)
        v, keys = (got[1], got[2]) if got is not None and got[0] != "twice" else (None, [])
        if "TRAFOOF" in keys:
            ori = None
        if v is not None and any(v):
            ori = unit_vectors(v)[0]
        el = b.element
        if isinstance(el, DualCurve):
            u, smp = el.full().sample_by_chord(resolution)   # tip and second curve
            seg = np.c_[smp[:, :3], k * el.orientation(u)]
            ori = seg[-1, 3:] / k
        elif type(el) is Line and b.motion == "G1" and before is not None and ori is not None:
            seg = np.vstack([np.r_[b.start[:3], k * before], np.r_[b.end[:3], k * ori]])
        else:
            if b.motion is not None:
                close()
            continue
        if run and np.abs(run[-1][-1] - seg[0]).max() <= 1e-9:
            run.append(seg[1:])
        else:
            close()
            run.append(seg)
    close()
    return polys


def orientation_deviation(original, fitted, tol: float, angle_tol: float,
                          resolution: float) -> float | None:
    """The largest angle (degrees) between the tool axes of ``original`` and ``fitted``
    where ``original`` states orientation vectors (None when it states none): each oriented
    point of the original against the fitted path's axis at its nearest point, and each
    vertex of the fitted oriented path against the original's axis at its nearest point
    (both in tip-and-axis space, the axis in degrees counting ``tol / angle_tol`` mm, which
    pairs every point with the pass of its own orientation). Fitted vertices are measured as
    the band promise says: against the great-circle arc between the orientations at the ends of
    the original segment nearest to them (not the one point of it the 6-D search found). A
    fitted program whose oriented
    path is missing where the original has one gives infinity."""
    from ..core.distance import Segments

    if not has_vectors(original):
        return None
    s = tol / angle_tol
    po = oriented_paths(original, s, resolution)
    if not po:
        return None
    pf = oriented_paths(fitted, s, resolution)
    if not pf:
        return float("inf")

    def worst(points, polys, to_arc):
        segs = Segments(polys)
        _, j = segs.nearest(points)
        a, b = segs.A[j], segs.B[j]
        if to_arc:      # the band promise: the axis near the great-circle arc of the segment
            from ..core.orient import arc_angle

            w = unit_vectors(points[:, 3:])
            ang = arc_angle(w, unit_vectors(a[:, 3:]), unit_vectors(b[:, 3:]))
            return float(np.degrees(np.max(ang, initial=0.0)))
        ab = b - a
        ll = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.where(ll > 0, ll, 1.0), 0, 1)
        foot = a + t[:, None] * ab
        return float(np.degrees(np.max(_angles(points[:, 3:], foot[:, 3:]), initial=0.0)))

    return max(worst(np.vstack(po), pf, False), worst(np.vstack(pf), po, True))


def _angles(a, b):
    from ..core.orient import angle_between

    return angle_between(a, b)




def register() -> None:
    """Plug :func:`read_orientation_line` into the interpreter (once, on import)."""
    from .interpreter import LINE_READERS

    if read_orientation_line not in LINE_READERS:
        LINE_READERS.append(read_orientation_line)


register()
