"""Where the tool is after a block the reader cannot follow: calls, control flow, jumps, block
delete, and a start the program never states.

A curve replaces G01 lines only where every point of it is where the control would be. The
reader follows the program line by line, as the control does when it runs straight through;
these rules mark the places where the control may be somewhere else, so that no chain is
fitted across them (the lines stay as written):

* **Calls and returns** (``M98``, ``M198``, ``M97``, ``M99``, ``G65``, LinuxCNC ``o.. call``,
  and the tool change ``M6``, a macro on most controls):
  the subprogram may move anywhere, so after the block every axis is *unanchored* (below)
  until an absolute word states it again. ``G66`` (modal macro call) makes
  every move a macro call until ``G67``: moves in between are not geometry.
* **Control flow and commands** (LinuxCNC o-words, Fanuc ``GOTO`` / ``IF`` / ``WHILE`` /
  ``END`` lines, printer or controller commands the reader keeps as opaque text, ``O``
  program numbers): every axis is unanchored after them. ``%`` and end-of-file marks are not.
* **Jump targets**: a line whose sequence number a ``GOTO``, ``M99 P``, ``M97 P`` or ``M98 ..
  H`` of the program names (:func:`jump_targets`) can be reached from elsewhere; every axis is
  unanchored at its start, so it stays as written, with its ``N`` word.
* **Block delete** (``/``): the block runs or not at the operator's switch. The axes it
  changes are unanchored after it; a ``/`` block with an ``F`` or a modal G word leaves the feed
  or that mode undecided (the interpreter's ``undecided`` set) until a block without ``/``
  states it again, and no move is fitted while anything is undecided.
* **Controller-language lines** (Sinumerik ``CYCLE832(..)``, ``T="EM6"``, ``R1=5``,
  ``X=R1``, ``G0 SUPA Z0``, ``IF .. GOTOF``, labels; :class:`~.tokens.LanguageLine`): kept as
  written, read like a command (every axis unanchored after them). Their plain motion word
  (``G0``, ``G1``..) sets the motion mode; any other G word, or a feed, leaves its mode or the
  feed undecided as a ``/`` block does. ``MCALL name(..)`` (Sinumerik's modal call, like
  ``G66``) makes every move a cycle call until a bare ``MCALL``. Sinumerik frames and
  transformations that do not keep distances are transforms as ``G51``/``G16``/``G7`` are
  (:data:`SIEMENS_TRANSFORMS`): nothing is fitted under ``SCALE``/``ASCALE``, ``TRANSMIT``,
  ``TRACYL``, ``TRAANG`` or ``DIAMON`` until the frame or transformation is reset; the rigid
  ones (``TRANS``, ``ROT``, ``MIRROR`` and their ``A`` forms) keep a fitted path's tolerance.
  The modal motion words ``CIP``, ``CT``, ``ASPLINE``, ``CSPLINE`` and ``POLY`` set a motion
  mode the reader does not follow: the moves in it are never fitted.
* **Branches and loops** (LinuxCNC ``o.. if``/``while``/``do``/``repeat``/``sub``, Sinumerik
  ``IF``/``WHILE``/``FOR``/``LOOP``/``REPEAT`` blocks, Fanuc ``WHILE [..] DOn`` .. ``ENDn``,
  and the stretch between a jump and its target: from a ``GOTO`` to a target below it, or from
  a ``GOTO`` target to the jump below it that loops back; :func:`control_flow`): a block there
  may run once, never or many times, so it is read like a ``/`` block (nothing fitted; the
  modes and the feed it changes undecided after the branch, until a plain block states them).
* **Corner words** (Fanuc/Haas ``,R`` / ``,C`` after a move, :data:`~.tokens.CORNER_WORD`):
  the control rounds or chamfers the corner at the block's end, so that block and the next
  move are not fitted (:data:`CORNER` in the ``undecided`` set until that move).
* **Unanchored axes**: at the start of a program the position is an assumption (the reader
  starts at 0), and after the blocks above it is the reader's guess (the position before the
  call, the ``/`` block run). An axis is *anchored* again once an absolute (G90) word or G92
  gives it; ``G91`` moves of an unanchored axis are relative to a point the program never
  states. A move that changes an unanchored axis is not fitted (a G91 program, a subprogram
  body, the first move after a call stay as written); an unanchored axis that does not move
  (Z of a 2-D program, Z after a call) needs no anchor, since the writer leaves out the axes a
  curve does not move. The reader keeps its guessed positions for everything else (analysis,
  verification), as before.
"""

from __future__ import annotations

import re

from .modal import _GROUP, units_alias
from .source import file_byte_chunks

CALL_M = frozenset({"M6", "M17", "M97", "M98", "M99", "M198"})
"""M codes that call or return from a subprogram (Fanuc, Haas ``M97`` local call, Sinumerik
``M17`` return), and the tool change ``M6``, a macro on most controls (Fanuc O9001 and the like
move Z to a change position)."""
CALL_G = frozenset({"G65"})
"""Macro calls (Fanuc custom macro B)."""
MACRO_MODAL_ON, MACRO_MODAL_OFF = "G66", "G67"

_JUMP_WORDS = (b"go", b"m9", b"m09")    # where a jump word can start (lower case)
_TARGET_AT = re.compile(rb"(?:go\s*to|m0*99[ \t]*p|m0*97[ \t]*p|m0*98[^\n;(]*?h)[ \t]*(\d+)")


_GOTO_AT = re.compile(rb"go\s*to\s*[bfc]?[ \t]*(?:n?[ \t]*(\d+)|([a-z_][a-z0-9_]*))")


class JumpTargets(frozenset):
    """The sequence numbers jumps and local calls name (a frozenset of ints), and in ``goto``
    the targets of ``GOTO`` words alone (``("n", 100)``, Sinumerik labels ``("label",
    "lbl1")``): a loop may close at those (:func:`control_flow`)."""

    goto: frozenset

    def __new__(cls, numbers=(), goto=()):
        self = super().__new__(cls, numbers)
        self.goto = frozenset(goto)
        return self


def _goto_targets(low: bytes) -> set:
    out = set()
    at = low.find(b"go")
    while at >= 0:
        m = _GOTO_AT.match(low, at)
        if m:
            out.add(("n", int(m.group(1))) if m.group(1) else ("label", m.group(2).decode()))
        at = low.find(b"go", at + 1)
    return out


def jump_targets(data) -> frozenset:
    """The sequence numbers a program's jumps and local calls name: ``GOTO n`` (also in ``IF
    [..] GOTO n``), ``M99 Pn``, ``M97 Pn``, ``M98 .. Hn`` (``data``: the text, str or bytes;
    any case). Found by a literal search for the jump words and a match at each (a whole-text
    regular expression over every ``G`` and ``M`` word costs twice a tokenisation).

    >>> sorted(jump_targets("N10 G1 X1\\nIF [#1 GT 2] GOTO 600\\nM99 P20\\n"))
    [20, 600]
    """
    if isinstance(data, str):
        data = data.encode("utf-8", errors="surrogateescape")
    low = data.lower()
    out = set()
    for word in _JUMP_WORDS:
        at = low.find(word)
        while at >= 0:
            m = _TARGET_AT.match(low, at)
            if m:
                out.add(int(m.group(1)))
            at = low.find(word, at + 1)
    return JumpTargets(out, _goto_targets(low))


def file_jump_targets(path) -> frozenset:
    """:func:`jump_targets` of a file (``"-"``: standard input, which is then consumed), read
    in pieces that end at line ends (a jump is one line). Raises
    :class:`~nurbspost.core.errors.InputError` if the file cannot be read."""
    out, goto = set(), set()
    for data in file_byte_chunks(path):
        found = jump_targets(data)
        out |= found
        goto |= found.goto
    return JumpTargets(out, goto)


def is_target(params, targets) -> bool:
    """Whether a block with parameters ``params`` (its ``N`` among them) is a jump target."""
    if not targets or not params:
        return False
    n = params.get("N")
    return n is not None and n == int(n) and int(n) in targets


def is_call(gcodes, mcodes, params) -> bool:
    """Whether a block calls or returns from a subprogram or macro, or starts a program
    (``O`` number): every axis is unanchored after it. A block whose only code is an ``L``
    number is a Sinumerik subprogram call (``L100``, ``L100 P2``)."""
    return bool(CALL_G.intersection(gcodes) or "O" in params
                or (mcodes and not CALL_M.isdisjoint(mcodes))
                or ("L" in params and not gcodes and not mcodes))


def moves_unanchored(relative, cur, new) -> bool:
    """Whether a move from ``cur`` to ``new`` changes an axis of ``relative`` (an axis unknown
    at both ends, NaN, does not count: it is not moved by the block)."""
    for i in relative:
        a, b = cur[i], new[i]
        if a != b and (a == a or b == b):
            return True
    return False


RIGID_TRANSFORMS = frozenset({"rotation", "mirror"})
"""Transforms that keep distances (G68, G51.1): a path fitted in program coordinates keeps
its tolerance on the machine."""

SUBPROGRAM_UNDECIDED = frozenset({"distance", "motion", "feed"})
"""What a subprogram body after the main program must state before anything in it is fitted:
the caller's distance mode, motion mode and feed at the call are not known here."""


def subprogram_start(it) -> None:
    """An ``O`` number after the main program's end (``M30``/``M2``) starts a subprogram
    (Fanuc and Haas keep ``M98 P``/``M97 P`` bodies after the main program): the interpreter
    ``it`` reads on, its body can be fitted like any other. The position at the call is not
    known (every axis unanchored, as after any ``O`` number) nor are the caller's distance
    mode, motion mode and feed (:data:`SUBPROGRAM_UNDECIDED`: nothing is fitted until the body
    states them). A transform that does not keep distances (scaling G51, polar G16,
    diameter G7, a modal macro call) active at any call read so far is undecided too: the body
    may run under it, so nothing in it is fitted until it states that group's mode (``G50``,
    ``G15``, ``G8``; a modal macro call never: G67 is not read). Units, plane and feed mode
    are taken from the main program's end (the assumption: a program's subprograms run in its
    units and plane; a body in G93 is never fitted anyway). Lines after the end stay leniently read (a malformed one is kept as
    written, as before)."""
    it.ended = False
    it.after_end = True
    it.relative.update(range(6))
    it.undecided.update(SUBPROGRAM_UNDECIDED)
    it.undecided.update(it.call_transforms)


def language_modes(it, line, state) -> None:
    """Apply a controller-language line (:class:`~.tokens.LanguageLine`) to the interpreter
    ``it`` and the block's modal ``state``: ``MCALL`` with a cycle switches modal calls on
    (the ``"macro"`` transform, as ``G66``), a bare ``MCALL`` off; a motion G word sets the
    motion mode; units, distance, arc distance, plane and cutter compensation codes are applied
    as written (:data:`LANGUAGE_LITERAL`, ``N12 G90 G64 SOFT``) unless the line is control flow
    (:data:`CONTROL_FLOW`: ``IF .. G91``, whose code may not run); codes that change nothing
    the fit depends on are passed over (:data:`LANGUAGE_IGNORED`: ``G64 SOFT``, ``G61 FFWON``);
    other known G words whose mode differs and any feed leave their mode (or the
    feed) undecided: nothing is fitted until a plain block states it (unknown G words have no
    lasting effect, as on a plain line); a G word whose code is a parameter (``G#1``) leaves
    every mode of :data:`MODES_OF_A_G_VALUE` undecided."""
    keyword = line.keyword
    in_branch = BRANCH in it.undecided          # the line may not run: switch nothing off
    if keyword == "MCALL":
        if line.rest:
            it.transform.add("macro")
        elif not in_branch:
            it.transform.discard("macro")
    elif line.rest and keyword in SIEMENS_TRANSFORMS:
        it.transform.add(SIEMENS_TRANSFORMS[keyword])
    elif not line.rest and keyword in SIEMENS_RESETS:
        if not in_branch:
            it.transform.difference_update(SIEMENS_RESETS[keyword])
    elif keyword in SIEMENS_TRANSFORMS:         # DIAMON alone
        it.transform.add(SIEMENS_TRANSFORMS[keyword])
    if keyword in SIEMENS_MOTION:
        state.motion = keyword
    for g in line.gcodes:
        g = units_alias(g, None)
        grp = _GROUP.get(g)
        if grp == "motion" and g in _LANGUAGE_MOTION:
            state.motion = g
        elif grp is None or grp in LANGUAGE_IGNORED:
            continue             # a code the reader does not know: as on a plain line
        elif getattr(state, grp, None) != g:
            if grp in LANGUAGE_LITERAL and keyword not in CONTROL_FLOW and not in_branch:
                setattr(state, grp, g)
                if g == "G20":
                    it.ever_g20 = True
            else:
                it.undecided.add(grp)
    if line.any_g:
        it.undecided.update(MODES_OF_A_G_VALUE)
    if line.feed:
        it.undecided.add("feed")


_LANGUAGE_MOTION = frozenset({"G0", "G1", "G2", "G3"})
LANGUAGE_LITERAL = frozenset({"units", "distance", "arc_distance", "plane", "cutter_comp"})
"""Modal groups a controller-language statement line sets as written (:func:`language_modes`)."""
LANGUAGE_IGNORED = frozenset({"path", "spindle", "retract", "exact", "dwell", "g53", "nurbs_end",
                              "nonmodal"})
"""Groups of codes that decide nothing the fit depends on once the line's axes are unanchored
(path control G61/G64, spindle mode, cycle retract, exact stop, dwell, G53, and the
non-modal offsets and returns G92/G10/G28, whose moves the unanchoring covers)."""
CONTROL_FLOW = frozenset({"IF", "ELSE", "ENDIF", "WHILE", "ENDWHILE", "FOR", "ENDFOR", "LOOP",
                          "ENDLOOP", "REPEAT", "REPEATB", "UNTIL", "CASE", "GOTO", "GOTOF",
                          "GOTOB", "GOTOC", "THEN", "DO", "END"})
"""Keywords of a language line whose G codes may not run (conditions, loops, jumps)."""
CORNER = "corner"
"""The ``undecided`` entry a corner word (``,R2.``) leaves until the next move is read."""
SIEMENS_TRANSFORMS = {"SCALE": "scaling", "ASCALE": "scaling", "TRANSMIT": "kinematic",
                      "TRACYL": "kinematic", "TRAANG": "kinematic", "DIAMON": "diameter",
                      "DIAM90": "diameter"}
"""Sinumerik keywords that switch on a transform which does not keep distances (scaling,
a kinematic transformation, diameter programming), with the transform's name."""
SIEMENS_RESETS = {"SCALE": ("scaling",), "TRANS": ("scaling",), "ROT": ("scaling",),
                  "MIRROR": ("scaling",), "TRAFOOF": ("kinematic",), "DIAMOF": ("diameter",)}
"""Sinumerik keywords that, alone on a line, switch transforms off: a bare ``TRANS``,
``ROT``, ``SCALE`` or ``MIRROR`` clears the whole programmable frame; ``TRAFOOF`` ends a
kinematic transformation, ``DIAMOF`` diameter programming."""
SIEMENS_MOTION = frozenset({"CIP", "CT", "ASPLINE", "CSPLINE", "POLY"})
"""Sinumerik modal motion words (group 1, like G0..G3) the reader does not follow."""
MODES_OF_A_G_VALUE = frozenset({"motion", "plane", "distance", "feed_mode", "units",
                                "cutter_comp", "tool_length", "coord_system", "polar",
                                "scaling", "mirror", "rotation", "diameter"})
"""The modes a G word with a parameter or expression as its code (``G#1``) may have changed:
undecided until a plain block states each of them."""


def unanchor_after(it, tk, gcodes, params, cur, new, state, f_word) -> None:
    """After a block the control may not run as read, the interpreter ``it``'s axes whose
    position is an assumption become unanchored: every axis after a call or return; the
    axes a ``/`` block changes (its F and modal G words that change the mode ``state``
    had leave those undecided); the axes any block changes while something is undecided
    (its own F and G words decide theirs)."""
    undecided = it.undecided
    everything = range(6)
    if is_call(gcodes, tk.mcodes, params):
        it.relative.update(everything)
        it.call_transforms.update(it.transform - RIGID_TRANSFORMS)
        return
    if tk.block_delete or BRANCH in undecided:   # a block that may not run as read
        if f_word is not None and f_word != state.feed:
            undecided.add("feed")
        for g in gcodes:
            g = units_alias(g, params)
            grp = _GROUP.get(g)
            if grp is None:          # a code the reader does not know: anything may differ
                it.relative.update(everything)
                return
            if getattr(state, grp, None) != g:      # the modal state's own groups
                undecided.add(grp)
    else:
        if "F" in params:
            undecided.discard("feed")
        for g in gcodes:
            undecided.discard(_GROUP.get(units_alias(g, params)))
        if not undecided:
            return
    it.relative.update(i for i in everything if not new[i] == cur[i])


BRANCH = "branch"
"""The ``undecided`` entry while a block may not run as read (:func:`control_flow`)."""
_O_WORD = re.compile(r"\s*[oO]\s*(\d+|<[^>]*>)\s*([A-Za-z]+)")
_O_OPEN = frozenset({"if", "while", "repeat", "sub", "do"})
_O_CLOSE = {"endif": "if", "endwhile": "while", "endrepeat": "repeat", "endsub": "sub"}
_OPEN = frozenset({"IF", "WHILE", "FOR", "LOOP", "REPEAT"})
_CLOSE = frozenset({"ENDIF", "ENDWHILE", "ENDFOR", "ENDLOOP", "UNTIL"})
_FANUC_END = re.compile(r"END\d+$")
_JUMP = re.compile(r"\bGO\s*TO\s*[BFC]?\s*(?:N?\s*(\d+)|([A-Z_][A-Z0-9_]*)|(\S))", re.IGNORECASE)
_LABEL = re.compile(r"\s*(?:[Nn]\s*\d+\s*)?([A-Za-z_][A-Za-z0-9_]*)\s*:(?!=)")


def _set_branch(it) -> None:
    if it.branches or it.pending:
        it.undecided.add(BRANCH)
    else:
        it.undecided.discard(BRANCH)


def _close(it, kind, name=None) -> None:
    """Close the innermost open structure of ``kind`` (and ``name``), if any."""
    for i in range(len(it.branches) - 1, -1, -1):
        if it.branches[i][0] == kind and (name is None or it.branches[i][1] == name):
            del it.branches[i]
            return


def reach_target(it, target) -> None:
    """A line that a ``GOTO`` names (``("n", 100)``, ``("label", "lbl1")``) is read: a forward
    jump to it joins here; a target no jump has named yet starts a loop that the jump below it
    closes."""
    if target in it.pending:
        it.pending.discard(target)
    elif target in it.goto_targets:
        it.branches.append(("loop", target))
    else:
        return
    _set_branch(it)


def control_flow(it, raw: str, line) -> None:
    """Follow the structure of a control-flow line ``raw`` (its
    :class:`~.tokens.LanguageLine` ``line``, or None for an o-word line) for the interpreter
    ``it``: open and close branches and loops, note forward jumps (see the module text). A jump
    whose target is an expression (``GOTO #1``) leaves every later block a branch."""
    m = _O_WORD.match(raw)
    if m:
        name, kw = m.group(1), m.group(2).lower()
        if kw == "while" and ("do", name) in it.branches:
            _close(it, "do", name)               # do .. while: the while closes it
        elif kw in _O_OPEN:
            it.branches.append((kw, name))
        elif kw in _O_CLOSE:
            _close(it, _O_CLOSE[kw], name)
        _set_branch(it)
        return
    if line is None:
        return
    label = _LABEL.match(raw)
    if label:
        reach_target(it, ("label", label.group(1).lower()))
    keyword = line.keyword or ""
    jump = _JUMP.search(raw)
    if jump:
        if jump.group(1):
            target = ("n", int(jump.group(1)))
        elif jump.group(2):
            target = ("label", jump.group(2).lower())
        else:
            target = ("?", None)                 # a computed target: anywhere
        if ("loop", target) in it.branches:
            _close(it, "loop", target)           # the jump back closes the loop
        else:
            it.pending.add(target)
    elif keyword in _OPEN:
        # a one-line IF .. THEN stmt opens nothing, nor does Sinumerik's section repeat
        # (REPEAT LABEL P=3: it runs lines already read again)
        if not ((keyword == "IF" and re.search(r"\bTHEN\b\s*\S", raw, re.IGNORECASE))
                or (keyword == "REPEAT" and line.rest)):
            it.branches.append((keyword, None))
    elif keyword in _CLOSE:
        _close(it, {"ENDIF": "IF", "ENDWHILE": "WHILE", "ENDFOR": "FOR", "ENDLOOP": "LOOP",
                    "UNTIL": "REPEAT"}[keyword])
    elif _FANUC_END.match(keyword):
        _close(it, "WHILE")
    _set_branch(it)
