"""The interpreter: blocks of text -> :class:`~nurbspost.gcode.model.Block`, one line at a time.

In the spirit of grbl's ``gc_execute_line``: every line is tokenized (:mod:`.tokens`), read
into a *copy* of the modal state, checked, and only then committed; :meth:`_Interpreter.blocks`
is a generator, so a program can be read as it streams by. The common line shapes (G0..G3
moves, parameter and comment lines) take a fast path without per-word objects; everything else
the general path (:meth:`_Interpreter._slow_block`). Both share the rules of this module
(:func:`feed_value`, :func:`apply_axes`, :func:`is_fittable`), so they cannot drift apart.
Multi-block curves are read by the classes of :data:`~nurbspost.gcode.nurbs_read.CURVE_READERS`.
"""

from __future__ import annotations

from ..core.errors import InputError
from .elements import _line
from .modal import (_ARC_LETTERS, _AXIS_CONSUMING, _BASIC, _CYCLES, _FAST_MODES, _GROUP, _NAN,
                    _OTHER_MOTION, _PROGRAM_END, _TRANSFORM_ON, MM_PER_INCH)
from .model import Block, ModalState, _frozen6
from .motion import MotionMixin
from .nurbs_read import CURVE_READERS, G062Curve
from .flow import (CALL_G, CALL_M, MACRO_MODAL_OFF, MACRO_MODAL_ON, is_target,
                   moves_unanchored, unanchor_after)

_CURVE_PARAMS = frozenset("KRN")
from .tokens import (_AXIS, _FAST_TOKEN, _G, _G_CANON, _LETTER_INFO, _LETTERS, _MESSAGE_M,
                     _PARAM, _canon, _careful_tokens, _Tokens, _words_of)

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


class _Interpreter(MotionMixin):
    def __init__(self, filename: str, targets=frozenset()):
        self.filename = filename
        self.targets = frozenset(targets)  # sequence numbers jumps name (:mod:`.flow`)
        self.relative = set(range(6))      # axes no absolute word has given yet
        self.undecided = set()             # modal groups / "feed" a / block left open
        self.g92 = [0.0] * 6
        self.g92_saved = [0.0] * 6
        self.local = [0.0] * 6
        self.transform = set()
        self.last_basic = None
        self.cycle_r = None
        self.cycle_initial = None
        self.retract = "G98"
        self.tool = ("G49", None)
        self.curve = None
        self.ended = False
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
            if (c is not None and bad is False and type(c) is G062Curve and comments is None
                    and gcodes is None and mcodes is None
                    and (params is None or (_CURVE_PARAMS.issuperset(params)
                                            and not (targets and is_target(params, targets))))):
                # a G06.2 control point or closing knot: only K X Y Z A B C R N words
                blk, cur, known = c.read(self, idx, line_no, text_i, None, (), state.copy(),
                                         params or {}, axes or {}, cur, known)
                yield blk
                if blk.state.position is not pos:
                    pos = blk.state.position
                    xyz = pos[:3]
                state = blk.state
                continue
            if (bad is not False or mcodes is not None or state.motion not in FAST_MODES
                    or (gcodes is not None and (len(gcodes) != 1 or gcodes[0] not in FAST_MODES))
                    or undecided or (params is not None and (
                        "O" in params or (targets and is_target(params, targets))))):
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
                    if fittable and relative and moves_unanchored(relative, cur, new):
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

    # -- general path ------------------------------------------------------------------------
    def _slow_block(self, idx, line_no, text_i, raw, state, cur, known, tk):
        """Interpret one block in full generality. Returns ``(block, cur, known)``."""
        if LINE_READERS and not self.ended and self.curve is None:
            for read_line in LINE_READERS:   # dialect lines the tokenizer cannot read
                got = read_line(self, idx, line_no, text_i, raw, state, cur, known)
                if got is not None:
                    return got
        if tk is None:
            tk = _careful_tokens(raw, line_no, self.filename, lenient=self.ended)
        words = None if tk.words is None else tuple(tk.words)     # None: built lazily
        comments = tuple(tk.comments)
        if self.targets and is_target(tk.params, self.targets):
            self.relative.update(range(6))  # a jump target: reached from elsewhere too
        ns = state.copy()
        pos = state.position
        if self.ended or tk.opaque:
            if tk.opaque and not self.ended and not tk.tape:
                # control flow, a command: where the tool is afterwards is not known
                self.relative.update(range(6))
            return (Block(idx, line_no, text_i, words, comments, ns, pos, pos, None, None, False,
                          None), cur, known)
        if self.curve is not None:
            return self.curve.block(self, idx, line_no, text_i, words, comments, ns, tk, cur,
                                    known)

        gcodes = tk.gcodes or ()
        params = tk.params or {}
        axes = tk.axes or {}
        err = self.error

        # ---- G codes by modal group ----
        groups = {}
        unknown = []
        for g in gcodes:
            grp = _GROUP.get(g)
            if grp is None:
                unknown.append(g)
                continue
            old = groups.get(grp)
            if old is not None and old != g:
                if grp == "motion" and "G80" in (old, g):
                    g = old if g == "G80" else g
                else:
                    raise err(line_no, f"{old} and {g} in one block (same modal group)")
            groups[grp] = g
        get = groups.get

        new = cur
        changed = False          # new is a fresh list

        def fresh():
            nonlocal new, changed
            if not changed:
                new = cur[:]
                changed = True
            return new

        fm = get("feed_mode")
        if fm is not None and fm != ns.feed_mode:
            ns.feed_mode = fm
            ns.feed = None
        u = get("units")
        if u is not None:
            ns.units = u
            if u == "G20":
                self.ever_g20 = True
        sc = 25.4 if ns.units == "G20" else 1.0
        scv = (sc, sc, sc, 1.0, 1.0, 1.0)
        f_word = None
        if "F" in params:
            fv = params["F"]
            f_word = feed_value(fv, ns.feed_mode, sc, self.filename, line_no)
            ns.feed = f_word
        v = get("plane")
        if v is not None:
            ns.plane = v
        v = get("cutter_comp")
        if v is not None:
            ns.cutter_comp = v
        v = get("tool_length")
        if v is not None:
            h = params.get("H")
            key = (v, h)
            if v == "G49":
                key = ("G49", None)
            if key != self.tool:
                fresh()[2] = _NAN
            self.tool = key
            ns.tool_length = v
        v = get("coord_system")
        if v is not None and v != ns.coord_system:
            fresh()[:] = [_NAN] * 6
            ns.coord_system = v
        for grp in ("polar", "scaling", "mirror", "rotation", "diameter"):
            v = get(grp)
            if v is None:
                continue
            if v in _TRANSFORM_ON:
                if grp in ("polar", "diameter") and grp not in self.transform:
                    fresh()[:] = [_NAN] * 6
                self.transform.add(grp)
            else:
                if grp in ("polar", "diameter") and grp in self.transform:
                    fresh()[:] = [_NAN] * 6
                self.transform.discard(grp)
        v = get("distance")
        if v is not None:
            ns.distance = v
        v = get("arc_distance")
        if v is not None:
            ns.arc_distance = v
        v = get("retract")
        if v is not None:
            self.retract = v

        # ---- non-modal codes using axis words ----
        nonmodal = get("nonmodal")
        consumed = (nonmodal in _AXIS_CONSUMING or get("tool_length") == "G43.1"
                    # G68 X Y R, G51 X Y P, G51.1 X / G50.1 X: the axis words are parameters
                    or any(get(g) is not None for g in ("scaling", "mirror", "rotation")))
        if nonmodal is not None:
            self._nonmodal(nonmodal, line_no, ns, fresh(), axes, params, scv)

        # ---- motion ----
        mg = get("motion")
        if mg is not None:
            if mg == "G80":
                ns.motion = self.last_basic
                self.cycle_initial = self.cycle_r = None
            else:
                if mg in _BASIC or mg == "G6.2":
                    self.last_basic = mg
                if mg not in _CYCLES:
                    self.cycle_initial = self.cycle_r = None
                ns.motion = mg
        motion = None
        element = None
        fittable = False
        if unknown:
            if MACRO_MODAL_ON in unknown:    # every move calls the macro until G67
                self.transform.add("macro")
            if MACRO_MODAL_OFF in unknown:
                self.transform.discard("macro")
            if axes and not consumed:
                n = fresh()
                for i in axes:
                    n[i] = _NAN
                motion = unknown[0]
            consumed = True
        g53 = get("g53") is not None
        mode = ns.motion
        # the move starts at a known point of the frame it is read in (not shifted or made
        # unknown by this block before its motion)
        start_known = known and new[0] == cur[0] and new[1] == cur[1] and new[2] == cur[2]
        reader = CURVE_READERS.get(mg)
        if reader is not None:        # a multi-block curve (G06.2; dialects plug in there)
            if consumed:
                others = " ".join(g for g in gcodes if g != mg)
                raise err(line_no, f"{'G06.2' if mg == 'G6.2' else mg} cannot be combined with "
                                   f"{others}")
            return reader.start(self, idx, line_no, text_i, words, comments, ns, tk, cur, known,
                                new, f_word)
        if axes and not consumed and not gcodes and tk.mcodes:
            if tk.lead == "M":
                # printer style M201 X2500 Y2500: axis letters are M-code parameters; on a CNC
                # control they would move, so the mentioned axes become unknown
                n = fresh()
                for i in axes:
                    n[i] = _NAN
                consumed = True
        if axes and not consumed:
            if mode is None:
                # no motion mode yet (G43 H1 Z50. before any move): Fanuc controls power up in
                # G00; read it as a rapid, which is never fitted
                mode = ns.motion = "G0"
            n = fresh()
            motion = mode
            if mode == "G6.2":
                raise err(line_no, "move in G06.2 mode outside a NURBS curve")
            if g53:
                for i in axes:
                    n[i] = _NAN
            elif mode in _CYCLES:
                self._cycle(mode, line_no, ns, new, n, axes, params, scv)
            elif mode in _OTHER_MOTION and mode not in MOTION_READERS:
                for i in axes:
                    n[i] = _NAN
            else:
                apply_axes(n, axes, ns.distance, scv)
        elif not consumed and mode in ("G2", "G3") and mg in ("G2", "G3") and any(
                c in params for c in _ARC_LETTERS):
            motion = mode            # full circle at the current point: G2 I5
            fresh()
        elif mode == "G6.2" and "K" in params and mg is None:
            raise err(line_no, "knot K outside a NURBS curve (too many closing knots?)")

        end = pos
        if changed:
            end = _frozen6(new)
            ns.position = end
        new_known = new[0] == new[0] and new[1] == new[1] and new[2] == new[2]
        geometric = start_known and new_known and not g53 and not self.transform
        if motion in ("G0", "G1"):
            if geometric:
                element = _line(pos[:3], end[:3])
                fittable = is_fittable(motion, tk.simple, bool(comments), tk.block_delete, ns,
                                       consumed or g53, cur, new)
        elif motion in ("G2", "G3"):
            element = self._arc(motion, line_no, ns, cur, new, params, scv, geometric,
                                pos[:3], end[:3])
        elif motion in MOTION_READERS:
            element = MOTION_READERS[motion](self, motion, line_no, ns, cur, new, params, scv,
                                             geometric)

        # ---- M codes: program end ----
        if tk.mcodes:
            for m in tk.mcodes:
                if m in _PROGRAM_END:
                    self.ended = True
        # ---- what the reader cannot follow (:mod:`.flow`) ----
        if fittable and self.relative and moves_unanchored(self.relative, cur, new):
            fittable = False                 # moves an axis the program has not anchored
        if (tk.block_delete or self.undecided or CALL_G.intersection(gcodes) or "O" in params
                or (tk.mcodes and not CALL_M.isdisjoint(tk.mcodes))):
            unanchor_after(self, tk, gcodes, params, cur, new, state, f_word)
            fittable = False
        elif self.relative and axes and not g53 and (nonmodal == "G92" or (
                ns.distance == "G90" and not consumed)):
            self.relative.difference_update(axes)
        return (Block(idx, line_no, text_i, words, comments, ns, pos, end, motion, element,
                      fittable, f_word), new, new_known)
