"""The interpreter's shared rules and its seams for other dialects.

The fast path (:meth:`~nurbspost.gcode.interpreter._Interpreter.lines`), the general path
(:mod:`.general`) and the run reader (:mod:`.runs`) all apply these, so they cannot drift
apart; :mod:`.interpreter` re-exports them.
"""

from __future__ import annotations

from ..core.errors import InputError
from .model import ModalState

# ---- seams for other dialects (see DESIGN.md) ----
MOTION_READERS: dict = {}
"""Single-block motion code (canonical, e.g. ``"G5"``) -> ``reader(it, motion, line_no, ns,
cur, new, params, scv, geometric) -> element or None``. Its axis words are applied like G1's
(absolute/incremental, mm: ``new`` is the end, ``cur`` the start, both lists X Y Z A B C);
``params`` holds the other words (I J K P Q R L ...) as written, ``scv`` the unit scale per
axis, ``ns`` the block's modal state (plane, units); ``geometric`` is False when an end is
unknown (then return None). Raise ``it.error(line_no, msg)`` for a malformed block."""
LINE_READERS: list = []
"""``reader(it, idx, line_no, text, raw, state, cur, known) -> (Block, cur, known) or None``:
asked first, in order, for every line the fast path does not take (outside curves and after
program end), for dialect lines the tokenizer cannot read (Siemens ``BSPLINE``, ``PL=``)."""



def split_lines(text: str) -> list:
    """The lines of a whole text *with* their terminators: split after every ``\n`` (after
    every ``\r`` in a text without any ``\n``, classic Mac); ``"".join`` gives ``text``."""
    nl = "\n" if "\n" in text or "\r" not in text else "\r"
    lines = text.split(nl)
    tail = lines.pop()
    out = [s + nl for s in lines]
    if tail:
        out.append(tail)
    return out


def feed_value(fv: float, feed_mode: str, scale: float, filename: str, line_no: int) -> float:
    """An F word as ``ModalState.feed``: mm/min (``scale`` 25.4 under G20), as written under
    G93 (inverse time); a negative feed is an error."""
    if fv < 0:
        raise InputError(filename, line_no, "negative feed")
    return fv * scale if feed_mode != "G93" else fv


def apply_axes(new: list, axes: dict, distance: str, scale) -> None:
    """Axis words into the position ``new`` (in place): absolute under G90, added under G91;
    ``scale[i]`` converts axis ``i`` to mm/degrees."""
    if distance == "G90":
        for i, v in axes.items():
            new[i] = v * scale[i]
    else:
        for i, v in axes.items():
            new[i] = new[i] + v * scale[i]


def is_fittable(motion, simple: bool, has_comment: bool, block_delete: bool, ns: ModalState,
                consumed: bool, cur: list, new: list) -> bool:
    """The fittable rule (see :attr:`Block.fittable`): a G1 move under G94 without cutter
    compensation whose words are only G1, X, Y, Z, F, N (``simple``), without a comment, not
    block-deleted, whose axis words are a move (not ``consumed`` by G92/G53/...). A zero-length
    move (its end is where it starts) is fittable too: it carries no geometry, so a chain runs
    on through it and :func:`~nurbspost.core.fit.fit_chain` fits the distinct points. The
    caller checks that both ends are known and no transform is active."""
    return (motion == "G1" and simple and not has_comment and not block_delete
            and ns.feed_mode == "G94" and ns.cutter_comp == "G40" and not consumed)


_RESTATABLE = frozenset({"distance", "arc_distance", "plane", "feed_mode", "units",
                         "cutter_comp", "coord_system"})


def restates_only(tk, gcodes, state) -> bool:
    """Whether a block is simple but for G words that repeat modes in force before it
    (``G90 G1 X.. Y..``, ``G17 G01 X..``, ``G1 G40 X..`` on every line, as some posts write):
    X/Y/Z axis words, F and N, no M code, every G word ``G1`` or the code ``state`` already
    has in its group (:data:`_RESTATABLE`). Such a block changes nothing a plain ``G1`` does
    not, so a curve may replace it (:attr:`Block.fittable`)."""
    from .modal import _GROUP, units_alias

    if tk.mcodes or not gcodes or (tk.axes and max(tk.axes) > 2):
        return False
    if tk.params and not {"F", "N"}.issuperset(tk.params):
        return False
    for g in gcodes:
        if g == "G1":
            continue
        g = units_alias(g, tk.params)
        grp = _GROUP.get(g)
        if grp not in _RESTATABLE or getattr(state, grp, None) != g:
            return False
    return True
