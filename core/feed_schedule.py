"""The scheduler: acceleration passes in ``v^2`` space, the exact piecewise-quadratic trajectory
and the FIR jerk filter (:func:`schedule_feed`).

Part of the feed model of :mod:`.feed` (see its docstring for the model)."""

from __future__ import annotations

import math

import numpy as np

from .machine import Machine
from .feed_model import FeedProfile, Limit, _CHECK_RTOL, _POINT_CAPS, _RTOL, _as3, static_limits


# ----------------------------------------------------------------------------------------------
# the passes, the exact trajectory and the FIR filter
# ----------------------------------------------------------------------------------------------
def _passes(s, cap2, a):
    """Largest ``q <= cap2`` with ``|dq/ds| <= 2 a`` (exact inf-convolution, vectorised).

    ``a`` is a scalar or one value per cell ``(m - 1,)``: with ``S(s) = 2 int_0^s a``, the
    constraint ``dq/ds <= 2 a(s)`` is ``d(q - S)/ds <= 0``, so the same running-minimum
    formulas hold with ``S`` in place of ``2 a s``.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        S = 2.0 * float(a) * s
    else:
        S = np.concatenate([[0.0], np.cumsum(2.0 * a * np.diff(s))])
    fwd = S + np.minimum.accumulate(cap2 - S)
    bwd = -S + np.minimum.accumulate((cap2 + S)[::-1])[::-1]
    return np.maximum(np.minimum(fwd, bwd), 0.0)


class _Trajectory:
    """Exact piecewise constant-acceleration motion through knots ``(s_k, v_k)`` with dwells."""

    def __init__(self, s, v, dwell):
        ds = np.diff(s)
        vs = v[:-1] + v[1:]
        stuck = (ds > 0) & (vs <= 0)
        if np.any(stuck):
            i = int(np.argmax(stuck))
            raise ValueError(f"zero speed limit over a finite stretch at s = {s[i]:.6g} .. {s[i+1]:.6g} mm")
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(ds > 0, 2.0 * ds / np.where(vs > 0, vs, 1.0), 0.0)
            a = np.where(dt > 0, (v[1:] - v[:-1]) / np.where(dt > 0, dt, 1.0), 0.0)
        self.s, self.v, self.dt, self.a, self.dwell = s, v, dt, a, dwell
        step = dwell[:-1] + dt
        self.ta = np.concatenate([[0.0], np.cumsum(step)])       # arrival at knot k
        self.td = self.ta + dwell                                 # departure from knot k
        self.t_end = float(self.td[-1])
        icell = s[:-1] * dt + v[:-1] * dt ** 2 / 2 + a * dt ** 3 / 6
        idwell = s * dwell
        self.icell = icell
        self.Cd = np.concatenate([[0.0], np.cumsum(idwell[:-1] + icell)]) + idwell  # C at td_k
        self.C_end = float(self.Cd[-1])

    def eval(self, tau):
        """``s(tau), v(tau), C(tau) = int_0^tau s``, with rest before 0 and after the end."""
        s, v, a, dt = self.s, self.v, self.a, self.dt
        m = s.size
        k = np.clip(np.searchsorted(self.td, tau, side="right") - 1, 0, m - 2)
        tp = tau - self.td[k]
        incell = tp <= dt[k]
        tc = np.clip(tp, 0.0, dt[k])
        sk, vk, ak = s[k], v[k], a[k]
        pos = np.where(incell, sk + vk * tc + ak * tc ** 2 / 2, s[k + 1])
        vel = np.where(incell, vk + ak * tc, 0.0)
        C = np.where(incell, self.Cd[k] + sk * tc + vk * tc ** 2 / 2 + ak * tc ** 3 / 6,
                     self.Cd[k] + self.icell[k] + s[k + 1] * (tp - dt[k]))
        before = tau < 0
        after = tau >= self.t_end
        pos = np.where(before, s[0], np.where(after, s[-1], pos))
        vel = np.where(before | after, 0.0, vel)
        C = np.where(before, s[0] * tau, np.where(after, self.C_end + s[-1] * (tau - self.t_end), C))
        return pos, vel, C


def _filtered(traj: _Trajectory, h: float, n: int):
    """Trajectory sampled at ``t_i = i h`` after a moving average over ``n h`` (n = 0: none)."""
    Tj = n * h
    N = int(math.ceil((traj.t_end + Tj) / h)) + 1
    t = np.arange(N + 1) * h
    pos, vel, C = traj.eval(t)
    if n == 0:
        return t, pos, vel
    # shifted by n samples: s(t - Tj) and C(t - Tj), rest before t = 0
    pos0 = np.concatenate([np.full(n, traj.s[0]), pos[:-n]])
    C0 = np.concatenate([traj.s[0] * (np.arange(n) - n) * h, C[:-n]])
    sf = (C - C0) / Tj
    vf = (pos - pos0) / Tj
    return t, sf, vf


def _interval_min(n, lo, hi, val):
    """``out[i] = min(val[j] : lo[j] <= i <= hi[j])`` (inf where uncovered), O(n log L)."""
    out = np.full(n, np.inf)
    if lo.size == 0:
        return out
    length = hi - lo + 1
    lev = np.floor(np.log2(length)).astype(np.int64)
    cur = np.full(n, np.inf)
    for L in range(int(lev.max()), -1, -1):
        sel = lev == L
        if np.any(sel):
            w = 1 << L
            np.minimum.at(cur, lo[sel], val[sel])
            np.minimum.at(cur, hi[sel] - w + 1, val[sel])
        if L > 0:
            h = 1 << (L - 1)
            nxt = cur.copy()
            nxt[h:] = np.minimum(nxt[h:], cur[:-h])
            cur = nxt
    return cur


def _stamp(s, vcap, idx, Tj):
    """Cap from stamping ``vcap[q]`` on ``[s_q - vcap_q Tj, s_q + vcap_q Tj]`` for q in idx."""
    r = vcap[idx] * Tj
    lo = np.clip(np.searchsorted(s, s[idx] - r, side="right") - 1, 0, s.size - 1)
    hi = np.maximum(np.clip(np.searchsorted(s, s[idx] + r, side="left"), 0, s.size - 1), lo)
    return _interval_min(s.size, lo, hi, vcap[idx])


# ----------------------------------------------------------------------------------------------
# the scheduler
# ----------------------------------------------------------------------------------------------
def _jerk_time(mode, machine):
    if mode == "none":
        return 0.0, 0
    if mode not in ("fir", "fir-strict"):
        raise ValueError(f"jerk must be 'none', 'fir' or 'fir-strict', got {mode!r}")
    A, J = machine.a_tangential, machine.j_tangential
    if not math.isfinite(A) or not math.isfinite(J):
        if math.isfinite(A):  # infinite jerk allowed: no filter
            return 0.0, 0
        raise ValueError("a jerk filter needs a finite tangential acceleration")
    Tj = (2.0 if mode == "fir-strict" else 1.0) * A / J
    n = int(math.ceil(Tj / machine.period - 1e-9))
    return n * machine.period, n


def schedule_feed(s, kappa, tangents, feed_mm_min, machine: Machine, *, points=None,
                  caps=None, cap_kinds=None, dkappa=None, jerk: str = "fir",
                  scale_rounds: int = 4, max_iter: int = 12, accel=None,
                  hold=None, combined_accel: bool = False, blend_accel=None) -> FeedProfile:
    """Schedule the feed along a path given on a fine grid, rest to rest.

    Parameters
    ----------
    s : (m,) arc length, non-decreasing (repeated values allowed: corners).
    kappa : (m,) curvature, 1/mm.
    tangents : (m, ndim) unit tangents (ndim <= 3 padded with zeros; extra axes ignored).
    feed_mm_min : programmed feed F, mm/min: a scalar or one value per sample.
    machine : :class:`~nurbspost.core.machine.Machine`.
    points : (m, ndim), optional, the path points (needed by :func:`profile_metrics`).
    caps : (m,), optional extra speed caps, mm/s (inf = none), e.g. junction speeds.
    cap_kinds : (m,) or scalar :class:`Limit` of ``caps`` (default ``JUNCTION``).
    dkappa : (m,), optional dkappa/ds: adds the curvature-rate term to the jerk limit.
    jerk : "fir" (default), "fir-strict" or "none"; see the module docstring.
    scale_rounds, max_iter : rounds of cap scaling, then of cap stamping, before stamping every
        sample (see the module docstring).
    accel : (m,), optional tangential acceleration limit per sample, mm/s^2 (default the
        machine's ``a_tangential`` everywhere); a cell uses the smaller of its two ends.
    hold : (m,) bool, optional: samples whose cap is stamped before the first pass (the
        pre-filter speed is then at most ``vcap(q)`` on ``[q - vcap(q) Tj, q + vcap(q) Tj]``,
        i.e. the motion crosses ``q`` at constant speed for the whole filter window).
    combined_accel : bool
        Keep the *total* acceleration within ``A_t``: on curves the tangential limit becomes
        ``sqrt(A_t^2 - (vlim^2 kappa)^2)`` (at least ``A_t / 2``), ``vlim^2 kappa`` bounding the
        normal acceleration at any speed below the limit, and at most ``J_n / (6 kappa vlim)``
        so that the normal jerk of a speed change on a curve, ``3 kappa v a_t``, stays within
        ``J_n / 2`` (it adds to the filter's tangential jerk; the ``jerk`` controller).
    blend_accel : ``(a, r)`` of (m,) arrays, optional, with ``combined_accel``: the corner
        blends' acceleration bound and its ``a / v_c`` (:func:`corner_blend_accel`). It is
        added to the normal acceleration of the combined budget, ``sqrt(A_t^2 - (v^2 kappa +
        a)^2)``, and ``6 r`` to the normal-jerk term: a G01 corner blend shares the budget
        with a speed change exactly as a curve's centripetal acceleration does.

    Returns
    -------
    FeedProfile
    """
    s = np.asarray(s, dtype=float)
    if s.ndim != 1 or s.size < 2:
        raise ValueError(f"need at least 2 samples on a 1-D grid, got shape {s.shape}")
    if np.any(np.diff(s) < 0) or not np.all(np.isfinite(s)):
        raise ValueError("s must be finite and non-decreasing")
    m = s.size
    F = np.asarray(feed_mm_min, dtype=float)
    if F.ndim not in (0, 1) or (F.ndim == 1 and F.shape != (m,)):
        raise ValueError(f"feed must be a scalar or one value per sample ({m},), got shape {F.shape}")
    if not np.all((F > 0) & np.isfinite(F)):
        bad = F if F.ndim == 0 else F[~((F > 0) & np.isfinite(F))][0]
        raise ValueError(f"feed must be a positive number (mm/min), got {float(bad)!r}")
    F_s = np.broadcast_to(F / 60.0, (m,)).copy()
    kappa = np.asarray(kappa, dtype=float)
    tg = _as3(tangents, "tangents")
    if kappa.shape != (m,) or tg.shape[0] != m:
        raise ValueError(f"kappa {kappa.shape} and tangents {tg.shape} must match s ({m},)")
    pts = None if points is None else _as3(points, "points")
    if pts is not None and pts.shape[0] != m:
        raise ValueError(f"points {pts.shape} must match s ({m},)")
    Tj, n = _jerk_time(jerk, machine)
    h = machine.period
    a = machine.a_tangential
    if accel is not None:
        acc = np.broadcast_to(np.asarray(accel, dtype=float), (m,))
        if not np.all(acc > 0):
            raise ValueError("accel must be positive")
        a = np.minimum(acc[:-1], acc[1:])

    vlim, vkind, _ = static_limits(kappa, tg, F, machine, dkappa)
    if combined_accel:
        a0 = float(machine.a_tangential)
        ba, br = (np.zeros(m), np.zeros(m)) if blend_accel is None else (
            np.broadcast_to(np.asarray(blend_accel[0], float), (m,)),
            np.broadcast_to(np.asarray(blend_accel[1], float), (m,)))
        if blend_accel is not None and Tj > 0 and np.any(ba > 0):
            # the jerk filter averages the acceleration over Tj, so a speed change within
            # v Tj of a blend meets it: the blend's bound (a triangle of half-width v_c Tb,
            # as sharp as the filter) is spread over each sample's filter window
            r = np.minimum(vlim, F_s) * Tj
            s_r = s - s[0]
            lo = np.clip(np.searchsorted(s_r, s_r - r, side="left"), 0, m - 1)
            hi = np.maximum(np.clip(np.searchsorted(s_r, s_r + r, side="right") - 1, 0, m - 1), lo)
            ba = -_interval_min(m, lo, hi, -ba)
            br = -_interval_min(m, lo, hi, -br)
        with np.errstate(invalid="ignore", over="ignore"):
            an = np.minimum(np.where(np.isfinite(vlim), vlim * vlim * np.abs(kappa), 0.0) + ba, a0)
        at = np.sqrt(np.maximum(a0 * a0 - an * an, 0.25 * a0 * a0))
        # the normal jerk of a speed change on a curve, 3 kappa v a_t, within J_n / 2 (it adds
        # to the tangential jerk of the filter, orthogonally)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            kv = 6.0 * np.abs(kappa) * np.where(np.isfinite(vlim), vlim, 0.0) + 6.0 * br
            at = np.minimum(at, np.where(kv > 0, machine.j_normal / kv, np.inf))
        at = np.maximum(at, 1e-3 * a0)
        a = np.minimum(np.minimum(at[:-1], at[1:]), a)
    vcap = vlim.copy()
    ckind = vkind.copy()
    if caps is not None:
        caps = np.asarray(caps, dtype=float)
        kinds = np.broadcast_to(np.asarray(Limit.JUNCTION if cap_kinds is None else cap_kinds,
                                           dtype=np.int8), (m,))
        lower = caps < vcap
        vcap = np.where(lower, caps, vcap)
        ckind = np.where(lower, kinds, ckind).astype(np.int8)
    vcap = np.maximum(vcap, 0.0)
    vcap[0] = vcap[-1] = 0.0
    ckind[0] = ckind[-1] = Limit.ENDPOINT
    s0 = s - s[0]

    q_acc = _passes(s0, vcap ** 2, a)
    v_acc = np.sqrt(q_acc)
    info = {"scale_iterations": 0, "stamp_iterations": 0, "stamped": 0, "full_erosion": False}
    interior = np.zeros(m, bool)
    interior[1:-1] = True
    cap_eff = vcap
    if n == 0:
        traj = _Trajectory(s0, v_acc, np.zeros(m))
        time, s_time, v_time = _filtered(traj, h, 0)
        v_out, t_out = v_acc, traj.ta
        cycle = traj.t_end
    else:
        cap_eff = vcap.copy()
        stamped = np.zeros(m, bool)
        if hold is not None:
            held0 = np.asarray(hold, bool) & interior & (vcap > 0)
            if np.any(held0):
                stamped |= held0
                cap_eff = np.minimum(cap_eff, _stamp(s0, vcap, np.flatnonzero(held0), Tj))
        vt = np.sqrt(_passes(s0, cap_eff ** 2, a)) if np.any(stamped) else v_acc
        it = 0
        final = False
        while True:
            stop = interior & (vt <= 0)
            stop[:-1] &= ~((np.diff(s0) == 0) & (vt[1:] <= 0))  # one dwell per corner
            dwell = np.where(stop, Tj + h, 0.0)
            traj = _Trajectory(s0, vt, dwell)
            time, s_time, v_time = _filtered(traj, h, n)
            v_out = np.interp(s0, s_time, v_time)
            viol = (v_out > vcap * (1 + _CHECK_RTOL) + 1e-9) & (vcap > 0)
            new = viol & ~stamped
            if final or not np.any(new):
                break
            # offenders at point caps (corners, block ends) get stamps (exact and permanent);
            # the others, on smoothly varying limits, first get their neighbourhood scaled down
            # by the overshoot ratio, which keeps the shape of the limit (cheaper in time than
            # a flat stamp, but not guaranteed to settle: stamps take over after scale_rounds)
            stampit = new & np.isin(ckind, _POINT_CAPS)
            scale = new & ~stampit
            if it >= scale_rounds:
                stampit, scale = new, scale & False
            if it >= scale_rounds + max_iter:  # stamp everything: guaranteed
                stampit = interior & (vcap > 0) & ~stamped
                info["full_erosion"] = True
                final = True
            if np.any(scale):
                idx = np.flatnonzero(scale)
                f = vcap[idx] / v_out[idx] * (1.0 - 1e-4)
                r = v_out[idx] * Tj
                lo = np.clip(np.searchsorted(s0, s0[idx] - r, side="right") - 1, 0, m - 1)
                hi = np.maximum(np.clip(np.searchsorted(s0, s0[idx] + r, side="left"), 0, m - 1), lo)
                cap_eff = cap_eff * np.minimum(_interval_min(m, lo, hi, f), 1.0)
                info["scale_iterations"] += 1
            if np.any(stampit):
                stamped |= stampit
                info["stamp_iterations"] += 1
                cap_eff = np.minimum(cap_eff, _stamp(s0, vcap, np.flatnonzero(stamped), Tj))
            vt = np.sqrt(_passes(s0, cap_eff ** 2, a))
            it += 1
        info["stamped"] = int(stamped.sum())
        t_out = np.interp(s0, s_time, time)
        cycle = traj.t_end + Tj
        # exact stops: the filter output is at rest at the dwell knots
        v_out = np.where(interior & (vt <= 0), 0.0, v_out)
        v_out[0] = v_out[-1] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(vcap > 0, v_out / vcap, np.where(v_out > 0, np.inf, 0.0))
    info["max_v_over_cap"] = float(np.max(ratio))

    on = v_out >= vcap * (1 - _RTOL)
    held = (cap_eff < vcap * (1 - _RTOL)) & (v_out >= cap_eff * (1 - _RTOL))
    binding = np.where(on, ckind, np.where(held, Limit.JERK_FILTER, Limit.ACCEL_RAMP))
    return FeedProfile(
        s=s, v=v_out, t=t_out, cycle_time=float(cycle), binding=binding.astype(np.int8),
        vlim=vlim, vlim_kind=vkind, vcap=vcap, cap_kind=ckind, v_accel=v_acc,
        feed=float(F_s.max()), programmed=F_s,
        kappa=kappa, tangents=tg, points=pts, jerk_mode=jerk, jerk_time=Tj, period=h,
        time=time, s_time=s_time + s[0], v_time=v_time, info=info)
