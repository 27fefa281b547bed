"""Rotary-axis figures of a scheduled program (``analyze`` of four- and five-axis programs).

The feed scheduler (:mod:`nurbspost.core.feed`) plans the tool tip. For a program whose feed
moves turn rotary axes, :class:`RotaryFigures` follows the same schedule and reports what the
rotary axes do on it:

* along every cutting run the rotary position is a function of the tip's arc length ``s``:
  linear over a G01 / arc block (from its start to its end values, as the controller
  interpolates it), along the curve's own rotary control points for a five-axis G06.2 curve
  (:class:`~nurbspost.core.rotary.ToolPathCurve`), constant otherwise;
* its rate is ``dq/dt = dq/ds * v(t)`` at the interpolation period ``T``; where the schedule
  was made by the jerk-limited (FIR) controller the rate is passed through the controller's two
  moving averages of its jerk time ``Tj`` (a triangle kernel) -- a real interpolator smooths
  every axis, and without it
  the step of ``dq/ds`` at every G01 block end would show an unbounded jerk; the acceleration
  and jerk are its first and second differences over ``T``;
* blocks where only the tool turns (the tip stands still: the scheduler skips them) are timed
  rest to rest at the rotary axis' own velocity and acceleration limits;
* ``cycle_time_rotary_s`` is the cutting time with the rotary axes' velocity limits respected:
  every period of the schedule in which an axis would exceed its limit stretched by the
  excess ratio, plus the turn-only blocks. It is the scheduled ``cycle_time_s`` when no limit
  binds.

Limits are the machine profile's ``[axes.A]`` / ``[axes.B]`` / ``[axes.C]`` tables (velocity
deg/s, acceleration deg/s^2, jerk deg/s^3, :meth:`nurbspost.core.machine.Machine.
rotary_limits`; a key not given is no limit); an axis without a table is reported without a
limit check.
"""

from __future__ import annotations

import math

import numpy as np

AXES = "ABC"


def _element_rotary(e, b):
    """``(s (k,), q (k, 3))`` of one element of length ``e.length()``: the rotary values over
    the element's own arc length."""
    from ..core.rotary import ToolPathCurve

    start = np.where(np.isfinite(b.start[3:]), b.start[3:], 0.0)
    end = np.where(np.isfinite(b.end[3:]), b.end[3:], 0.0)
    L = float(e.length())
    if isinstance(e, ToolPathCurve):
        u = np.linspace(*e.domain, max(64, 16 * e.n_control))
        full = e.full()(u)
        tip = full[:, :3]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tip, axis=0), axis=1))])
        s *= L / s[-1] if s[-1] > 0 else 1.0
        q = np.tile(start, (len(u), 1))
        for j, a in enumerate(e.axes):
            q[:, AXES.index(a)] = full[:, 3 + j]
        return s, q
    return np.array([0.0, L]), np.vstack([start, end])


class RotaryFigures:
    """Accumulates the rotary figures run by run (see the module docstring)."""

    def __init__(self, program, machine):
        self.machine = machine
        self.T = machine.period
        self.by_id = {id(b.element): b for b in program.blocks if b.element is not None}
        self.peak_v = np.zeros(3)
        self.peak_a = np.zeros(3)
        self.peak_j = np.zeros(3)
        self.j2 = np.zeros(3)
        self.nj = 0
        self.stretched = 0.0
        self.scheduled = 0.0
        self.turn_only = 0
        self.turn_time = 0.0
        self.moved = np.zeros(3, dtype=bool)
        self._turn_only_blocks(program)

    def _limits(self, j):
        return self.machine.rotary_limits(AXES[j])

    def _turn_only_blocks(self, program):
        from ..gcode.verify import FEED_MOTIONS

        for b in program.blocks:
            if b.motion not in FEED_MOTIONS or b.element is None:
                continue
            if float(b.element.length()) > 1e-12:
                continue
            d = np.abs(np.where(np.isfinite(b.end[3:] - b.start[3:]), b.end[3:] - b.start[3:], 0.0))
            if not np.any(d > 0):
                continue
            self.turn_only += 1
            self.moved |= d > 0
            t = 0.0
            for j in np.flatnonzero(d > 0):
                lim = self._limits(j)
                if lim is None:
                    continue
                V, A, _ = lim
                dq = float(d[j])
                if math.isinf(A):
                    tj = dq / V                     # no acceleration limit (0 if V is inf too)
                elif math.isinf(V) or dq < V * V / A:
                    tj = 2.0 * math.sqrt(dq / A)    # accelerate, brake: V never reached
                else:
                    tj = dq / V + V / A
                t = max(t, tj)
            self.turn_time += t

    def add(self, run, p):
        """Add the cutting ``run`` scheduled as profile ``p``."""
        S, Q, s0 = [], [], 0.0
        for e in run.elements:
            b = self.by_id.get(id(e))
            if b is None:
                return
            s, q = _element_rotary(e, b)
            S.append(s0 + s)
            Q.append(q)
            s0 += float(e.length())
        S, Q = np.concatenate(S), np.vstack(Q)
        self.scheduled += p.cycle_time
        if p.time.size < 4 or not np.any(np.ptp(Q, axis=0) > 0):
            self.stretched += p.cycle_time
            return
        dS = np.diff(S)
        slope = np.where(dS[:, None] > 0, np.diff(Q, axis=0) / np.where(dS > 0, dS, 1.0)[:, None],
                         0.0)
        idx = np.clip(np.searchsorted(S, p.s_time, side="right") - 1, 0, len(dS) - 1)
        rate = slope[idx] * p.v_time[:, None]
        n = int(round(p.jerk_time / self.T)) if p.info.get("model") == "fir" else 0
        if n > 1:
            # the controller's two FIR stages of Tj (a triangle kernel), as the tip's
            # axis_kinematics and core.controller_rotary.rotary_join_speed assume: a rate step
            # dq/ds at a G01 join then shows a jerk of v * d(dq/ds) / Tj^2, not / (Tj T)
            box = np.ones(n) / n
            kernel = np.convolve(box, box)
            rate = np.column_stack([np.convolve(rate[:, j], kernel, mode="same")
                                    for j in range(3)])
        acc = np.diff(rate, axis=0) / self.T
        jrk = np.diff(acc, axis=0) / self.T
        self.moved |= np.ptp(Q, axis=0) > 0
        self.peak_v = np.maximum(self.peak_v, np.abs(rate).max(axis=0))
        self.peak_a = np.maximum(self.peak_a, np.abs(acc).max(axis=0))
        self.peak_j = np.maximum(self.peak_j, np.abs(jrk).max(axis=0))
        self.j2 += (jrk ** 2).sum(axis=0)
        self.nj += len(jrk)
        ratio = np.ones(len(rate))
        for j in range(3):
            lim = self._limits(j)
            if lim is not None:
                ratio = np.maximum(ratio, np.abs(rate[:, j]) / lim[0])
        self.stretched += p.cycle_time + self.T * float((ratio - 1.0).sum())

    def result(self) -> dict:
        axes = {}
        for j in np.flatnonzero(self.moved):
            lim = self._limits(j)
            fig = {"peak_velocity_deg_s": float(self.peak_v[j]),
                   "peak_accel_deg_s2": float(self.peak_a[j]),
                   "peak_jerk_deg_s3": float(self.peak_j[j]),
                   "rms_jerk_deg_s3": float(math.sqrt(self.j2[j] / self.nj)) if self.nj else math.nan}
            if lim is not None:
                fig["limits"] = {"velocity": lim[0], "acceleration": lim[1], "jerk": lim[2]}
                fig["within_limits"] = bool(self.peak_v[j] <= lim[0] and self.peak_a[j] <= lim[1]
                                            and self.peak_j[j] <= lim[2])
            axes[AXES[j]] = fig
        return {"axes": axes, "turn_only_moves": self.turn_only,
                "turn_only_time_s": self.turn_time,
                "cycle_time_rotary_s": self.stretched + self.turn_time}


def moves_rotary(program) -> bool:
    from ..gcode.rotary import moves_rotary as moves

    return moves(program)
