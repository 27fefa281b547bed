"""The interpreter's general path: one block in full generality (every modal group, non-modal
codes, cycles, arcs, dialect motion, curves, calls and block delete), as a mixin of
:class:`~nurbspost.gcode.interpreter._Interpreter`; the fast path hands it every line it does
not take (moved here unchanged to keep one idea per file)."""

from __future__ import annotations

from .elements import _line
from .flow import (CORNER, MACRO_MODAL_OFF, MACRO_MODAL_ON, control_flow, is_call, is_target,
                   language_modes, moves_unanchored, reach_target, subprogram_start,
                   unanchor_after)
from .modal import (_ARC_LETTERS, _AXIS_CONSUMING, _BASIC, _CYCLES, _GROUP, _NAN, _OTHER_MOTION,
                    _PROGRAM_END, _TRANSFORM_ON, units_alias)
from .model import Block, _frozen6
from .nurbs_read import CURVE_READERS
from .rules import (LINE_READERS, MOTION_READERS, apply_axes, feed_value, is_fittable,
                    restates_only)
from .tokens import _careful_tokens


class GeneralPathMixin:
    """``_slow_block`` of the interpreter."""

    # -- general path ------------------------------------------------------------------------
    def _slow_block(self, idx, line_no, text_i, raw, state, cur, known, tk):
        """Interpret one block in full generality. Returns ``(block, cur, known)``."""
        if LINE_READERS and not self.ended and self.curve is None:
            for read_line in LINE_READERS:   # dialect lines the tokenizer cannot read
                got = read_line(self, idx, line_no, text_i, raw, state, cur, known)
                if got is not None:
                    return got
        if tk is None:
            tk = _careful_tokens(raw, line_no, self.filename,
                                 lenient=self.ended or self.after_end)
        if self.ended and not tk.opaque and tk.params and "O" in tk.params:
            subprogram_start(self)          # O2001 after M30: a subprogram body follows
        words = None if tk.words is None else tuple(tk.words)     # None: built lazily
        comments = tuple(tk.comments)
        if self.targets and is_target(tk.params, self.targets):
            self.relative.update(range(6))  # a jump target: reached from elsewhere too
        if (self.pending or self.goto_targets) and tk.params and "N" in tk.params:
            n = tk.params["N"]
            if n == int(n):
                reach_target(self, ("n", int(n)))   # a forward jump joins, a loop starts
        ns = state.copy()
        pos = state.position
        if self.ended or tk.opaque:
            if tk.opaque and not self.ended and not tk.tape:
                # control flow, a command: where the tool is afterwards is not known
                self.relative.update(range(6))
                control_flow(self, raw, tk.language)
                if tk.language is not None:
                    language_modes(self, tk.language, ns)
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
                g = units_alias(g, params)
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
        if axes and get("dwell") is not None:
            # Fanuc / Haas G04 X2.5: X is the dwell time, no move; another axis word in a
            # dwell block means nothing we can rely on, so that axis becomes unknown
            consumed = True
            others = [i for i in axes if i != 0]
            if others:
                n = fresh()
                for i in others:
                    n[i] = _NAN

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
                simple = tk.simple or restates_only(tk, gcodes, state)
                fittable = is_fittable(motion, simple, bool(comments), tk.block_delete, ns,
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
        if motion is not None and CORNER in self.undecided:
            self.undecided.discard(CORNER)   # the move after a corner word starts elsewhere
            fittable = False
        if tk.block_delete or self.undecided or is_call(gcodes, tk.mcodes, params):
            unanchor_after(self, tk, gcodes, params, cur, new, state, f_word)
            fittable = False
        elif self.relative and axes and not g53 and (nonmodal == "G92" or (
                ns.distance == "G90" and not consumed)):
            self.relative.difference_update(axes)
        if tk.corner:                        # ,R / ,C: this block's end is rounded off
            fittable = False
            self.undecided.add(CORNER)
        return (Block(idx, line_no, text_i, words, comments, ns, pos, end, motion, element,
                      fittable, f_word), new, new_known)
