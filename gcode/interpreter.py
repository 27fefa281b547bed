"""The interpreter: blocks of text -> :class:`~nurbspost.gcode.model.Block`, one line at a time.

In the spirit of grbl's ``gc_execute_line``: every line is tokenized (:mod:`.tokens`), read
into a *copy* of the modal state, checked, and only then committed; :meth:`_Interpreter.blocks`
is a generator, so a program can be read as it streams by. The common line shapes (G0..G3
moves, parameter and comment lines) take a fast path without per-word objects; everything else
the general path (:meth:`_Interpreter._slow_block`, :mod:`.general`). Both share the rules of
:mod:`.rules` (:func:`feed_value`, :func:`apply_axes`, :func:`is_fittable`), so they cannot
drift apart.
Multi-block curves are read by the classes of :data:`~nurbspost.gcode.nurbs_read.CURVE_READERS`.
"""

from __future__ import annotations

from ..core.errors import InputError
from .elements import _line
from .modal import _FAST_MODES, MM_PER_INCH
from .model import Block, ModalState, _frozen6
from .flow import is_target, moves_unanchored
from .general import GeneralPathMixin
from .motion import MotionMixin
from .nurbs_read import G062Curve
# the shared rules and seams, re-exported (dialect readers and the run reader use them here)
from .rules import (LINE_READERS, MOTION_READERS, apply_axes, feed_value,  # noqa: F401
                    is_fittable, split_lines)
from .tokens import (_AXIS, _FAST_TOKEN, _G, _G_CANON, _LETTER_INFO, _LETTERS, _MESSAGE_M, _PARAM,
                     _canon, _careful_tokens, _Tokens, _words_of)

_CURVE_PARAMS = frozenset("KRN")
_OPENING_PARAMS = frozenset("PKRFN")
FAST_OPENINGS = True
"""Read a plain ``G06.2 P.. K.. X.. F..`` opening without the general path (the same block:
:meth:`_Interpreter._curve_opening`; the tests compare both)."""


class _Interpreter(MotionMixin, GeneralPathMixin):
    def __init__(self, filename: str, targets=frozenset()):
        self.filename = filename
        self.targets = frozenset(targets)  # sequence numbers jumps name (:mod:`.flow`)
        self.goto_targets = getattr(targets, "goto", frozenset())   # GOTO targets alone
        self.branches = []                 # open control structures and loops (:mod:`.flow`)
        self.pending = set()               # targets of forward jumps not reached yet
        self.relative = set(range(6))      # axes no absolute word has given yet
        self.undecided = set()             # modal groups / "feed" a / block left open
        self.g92 = [0.0] * 6
        self.g92_saved = [0.0] * 6
        self.local = [0.0] * 6
        self.transform = set()
        self.call_transforms = set()       # non-rigid transforms active at a call (:mod:`.flow`)
        self.last_basic = None
        self.cycle_r = None
        self.cycle_initial = None
        self.retract = "G98"
        self.tool = ("G49", None)
        self.curve = None
        self.ended = False
        self.after_end = False             # a subprogram after the main program's end
        self.ever_g20 = False
        # the reading state between calls of :meth:`lines` (the run reader of
        # :mod:`.runs` reads and sets it too)
        self.state = ModalState()
        self.origin = self.state.position     # the assumed start: its identity marks it
        self.cur = [0.0] * 6                  # position as a list (NaN: unknown)
        self.known = True                     # XYZ of cur all finite
        self.nl = "\n"                        # "\r" in a classic Mac file
        self.n_lines = 0

    def error(self, line_no, msg):
        return InputError(self.filename, line_no, msg)

    def _curve_opening(self, idx, line_no, text_i, state, params, axes, gcodes, cur, known):
        """What :meth:`_slow_block` does with a block of only ``G6.2`` and P K R F N and axis
        words: the feed, the motion mode, then :meth:`G062Curve.start` (the block's words
        built lazily)."""
        ns = state.copy()
        f_word = None
        if params is not None and "F" in params:
            f_word = feed_value(params["F"], ns.feed_mode, 25.4 if ns.units == "G20" else 1.0,
                                self.filename, line_no)
            ns.feed = f_word
        ns.motion = self.last_basic = "G6.2"
        self.cycle_initial = self.cycle_r = None
        tk = _Tokens()
        tk.gcodes, tk.params, tk.axes = gcodes, params, axes
        return G062Curve.start(self, idx, line_no, text_i, None, (), ns, tk, cur, known, cur,
                               f_word)

    # -- main loop -------------------------------------------------------------------------
    def run(self, text: str) -> list:
        """All blocks of a whole program text."""
        return list(self.blocks(split_lines(text)))

    def blocks(self, lines):
        """Interpret ``lines`` (an iterable of lines *with* their terminators, as made by
        :func:`split_lines`), yielding one :class:`Block` per line as it is read."""
        yield from self.lines(lines, 0)
        self.finish()

    def finish(self):
        """Raise for a curve still open at the end of the program."""
        if self.curve is not None:
            raise InputError(self.filename, max(self.n_lines, 1), f"unterminated "
                             f"{self.curve.name} started at line {self.curve.line_no}")

    def lines(self, lines, idx0):
        """The blocks of ``lines``, the program's lines from index ``idx0`` on (the state
        carries over between calls: :mod:`.runs` reads the runs between them)."""
        filename = self.filename
        nl = self.nl
        n_lines = self.n_lines
        linfo = _LETTER_INFO.get
        gcanon = _G_CANON.get
        state = self.state
        pos = state.position
        cur = self.cur
        known = self.known
        xyz = pos[:3]
        SC_IN = (MM_PER_INCH, MM_PER_INCH, MM_PER_INCH, 1.0, 1.0, 1.0)
        SC_MM = (1.0,) * 6
        line_factory = _line
        frozen6 = _frozen6
        slow = self._slow_block
        relative = self.relative
        undecided = self.undecided
        targets = self.targets
        findall = _FAST_TOKEN.findall
        AXIS, G, PARAM = _AXIS, _G, _PARAM
        FAST_MODES = _FAST_MODES
        ARCS = ("G2", "G3")

        for idx, text_i in enumerate(lines, idx0):
            line_no = idx + 1
            n_lines = line_no
            if text_i[-1:] == "\n":
                raw = text_i[:-1]
            elif idx == 0 and text_i[-1:] == "\r" and "\n" not in text_i:
                nl = self.nl = "\r"   # classic Mac: lines end in \r (no \n in the whole file)
                raw = text_i[:-1]
            elif nl == "\r" and text_i[-1:] == "\r":
                raw = text_i[:-1]
            else:
                raw = text_i
            toks = findall(raw)
            if not toks and self.curve is None and not self.ended:
                ns = state.copy()
                yield Block(idx, line_no, text_i, (), (), ns, pos, pos, None, None, False, None)
                state = ns
                continue
            if not toks or self.ended:
                blk, cur, known = slow(idx, line_no, text_i, raw, state, cur, known, None)
                yield blk
                if blk.state.position is not pos:
                    pos = blk.state.position
                    xyz = pos[:3]
                state = blk.state
                continue

            comments = None
            gcodes = None
            mcodes = None
            axes = None
            params = None
            simple = True
            bad = False
            total = 0.0
            for tok in toks:
                info = linfo(tok[0])
                if info is None:
                    c = tok[0]
                    if c == ";":
                        t = tok[1:].strip()
                        if not t:
                            continue        # a bare ';' (Fanuc end-of-block mark): no comment
                    elif c == "(" and tok[-1] == ")" and len(tok) > 1:
                        t = tok[1:-1].strip()
                    else:
                        bad = True
                        break
                    if comments is None:
                        comments = [t]
                    else:
                        comments.append(t)
                    continue
                if len(tok) < 2:
                    bad = True
                    break
                v = float(tok[1:])
                total += v
                cat = info[1]
                if cat == AXIS:
                    key = info[2]
                    if axes is None:
                        axes = {key: v}
                    elif key in axes:
                        bad = True
                        break
                    else:
                        axes[key] = v
                    if not info[3]:
                        simple = False
                elif cat == PARAM:
                    key = info[2]
                    if params is None:
                        params = {key: v}
                    elif key in params:
                        bad = True
                        break
                    else:
                        params[key] = v
                    if not info[3]:
                        simple = False
                elif cat == G:
                    key = gcanon(v)
                    if key is None:
                        key = _canon("G", v)
                    if gcodes is None:
                        gcodes = [key]
                    else:
                        gcodes.append(key)
                    if key != "G1":
                        simple = False
                else:
                    key = _canon("M", v)
                    if mcodes is None:
                        mcodes = [key]
                    else:
                        mcodes.append(key)
                    simple = False
            if total - total != 0.0:         # a number too large for a float
                bad = True
            if not bad and mcodes is None:
                mode = gcodes[0] if gcodes is not None else state.motion
                if axes is None:
                    if gcodes is not None and mode in ARCS:
                        bad = None          # G2 I5 (full circle without axis words)
                elif mode is None:
                    bad = None              # axis words without a motion mode: the error
            c = self.curve
            blk = None
            if (c is not None and bad is False and type(c) is G062Curve and comments is None
                    and gcodes is None and mcodes is None
                    and (params is None or (_CURVE_PARAMS.issuperset(params)
                                            and not (targets and is_target(params, targets))))):
                # a G06.2 control point or closing knot: only K X Y Z A B C R N words
                blk, cur, known = c.read(self, idx, line_no, text_i, None, (), state.copy(),
                                         params or {}, axes or {}, cur, known)
            elif (c is None and bad is False and gcodes is not None and gcodes[0] == "G6.2"
                    and len(gcodes) == 1 and mcodes is None and comments is None
                    and FAST_OPENINGS and not undecided and not self.ended
                    and (params is None or (_OPENING_PARAMS.issuperset(params)
                                            and not (targets and is_target(params, targets))))
                    and (getattr(self, "dialect", None) is None or self.dialect.bspline is None)):
                # a plain G06.2 opening (every fitted curve has one)
                blk, cur, known = self._curve_opening(idx, line_no, text_i, state, params,
                                                      axes, gcodes, cur, known)
            elif (bad is not False or mcodes is not None or state.motion not in FAST_MODES
                    or (gcodes is not None and (len(gcodes) != 1 or gcodes[0] not in FAST_MODES))
                    or undecided or (params is not None and (
                        "O" in params or "L" in params
                        or (targets and is_target(params, targets))))):
                # rare constructs, lenient cases and errors: the general path
                if bad or (mcodes is not None and not _MESSAGE_M.isdisjoint(mcodes)):
                    # M117 free text too; dialect line readers are asked first (slow path)
                    tk = None if LINE_READERS else _careful_tokens(raw, line_no, filename)
                else:
                    tk = _Tokens()
                    tk.words, tk.comments = None, comments or []     # words: lazy
                    tk.gcodes, tk.mcodes, tk.axes, tk.params, tk.simple = \
                        gcodes, mcodes, axes, params, simple
                    tk.lead = next((t[0].upper() for t in toks
                                    if t[0] in _LETTERS and t[0] not in "Nn"), None)
                    if self.curve is not None:      # a curve reads the block's words
                        tk.words = _words_of(toks)
                blk, cur, known = slow(idx, line_no, text_i, raw, state, cur, known, tk)
            if blk is not None:
                yield blk
                if blk.state.position is not pos:
                    pos = blk.state.position
                    xyz = pos[:3]
                state = blk.state
                continue

            # ---- fast path: G0/G1 mode, at most one G0/G1 word, axis words, parameters ----
            ns = ModalState(state.units, state.distance, state.arc_distance, state.plane,
                            state.motion, state.feed_mode, state.feed, pos, state.cutter_comp,
                            state.tool_length, state.coord_system)
            sc = SC_IN if ns.units == "G20" else SC_MM
            f_word = None
            if params is not None:
                fv = params.get("F")
                if fv is not None:
                    f_word = feed_value(fv, ns.feed_mode, sc[0], filename, line_no)
                    ns.feed = f_word
            if gcodes is not None:
                g = gcodes[0]
                ns.motion = g
                self.last_basic = g
                self.cycle_initial = self.cycle_r = None
            motion = None
            element = None
            fittable = False
            end = pos
            if axes is not None:
                mode = ns.motion
                new = cur[:]
                apply_axes(new, axes, ns.distance, sc)
                nx, ny, nz = new[0], new[1], new[2]
                new_known = nx == nx and ny == ny and nz == nz
                end = frozen6(new)
                nxyz = end[:3]
                motion = mode
                if mode in ARCS:
                    element = self._arc(mode, line_no, ns, cur, new, params or {}, sc,
                                        known and new_known and not self.transform,
                                        xyz, nxyz)
                elif known and new_known and not self.transform:
                    element = line_factory(xyz, nxyz)
                    fittable = is_fittable(mode, simple, comments is not None, False, ns, False,
                                           cur, new)
                    if (fittable and relative and not relative.isdisjoint(axes)
                            and moves_unanchored(relative, cur, new)):
                        fittable = False     # moves an axis the program has not anchored
                if relative and ns.distance == "G90":
                    relative.difference_update(axes)
                ns.position = end
                cur = new
                known = new_known
                pos = end
                xyz = nxyz
            yield (Block(idx, line_no, text_i, None,
                         tuple(comments) if comments is not None else (), ns, state.position,
                         end, motion, element, fittable, f_word))
            state = ns
        self.state, self.cur, self.known, self.n_lines = state, cur, known, n_lines
