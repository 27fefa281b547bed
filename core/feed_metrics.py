"""Metrics of a feed profile: machining time, speed drops, axis kinematics.

Part of the feed model of :mod:`.feed` (see its docstring for the model)."""

from __future__ import annotations

import math

import numpy as np

from .machine import AXES, Machine
from .feed_model import FeedProfile, Limit, _hermite


STILL_AXIS_MM = 1e-6
"""An axis whose path samples stay within this span (mm; 1 nm, a thousandth of the finest
controller step) has no motion in :func:`axis_kinematics`: a constant Y evaluated on a NURBS
curve varies by ~1e-16 mm, which the period's second differences turned into jerks of 1e-5."""


# ----------------------------------------------------------------------------------------------
# metrics
# ----------------------------------------------------------------------------------------------
def _tangent_at(p: FeedProfile, sq):
    """Unit tangent of the path at arc lengths ``sq``, the outgoing one at a corner (a repeated
    ``s``).

    With the profile's points, the derivative of :meth:`FeedProfile.positions_at`'s cubic
    Hermite (exact on straight cells, continuous across samples, its rate of turn within
    O(ds^2) of ``kappa N``); without them, linear between the sample tangents. The linear
    tangent turns at a constant rate per cell, so its rate jumps by about ``ds |d(kappa N)/ds|``
    at every sample: at the period's finite differences that step showed as axis-jerk spikes of
    tens of percent on tight curves (10^5 raster: 2.11 J where the Hermite tangent gives 1.49 J),
    a measurement artefact, not motion.
    """
    s, tg = p.s, p.tangents
    m = s.size
    c = np.clip(np.searchsorted(s, sq, side="right") - 1, 0, m - 2)
    h = s[c + 1] - s[c]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.clip(np.where(h > 0, (sq - s[c]) / np.where(h > 0, h, 1.0), 0.0), 0.0, 1.0)
    x = x[:, None]
    if p.points is None:
        t = (1 - x) * tg[c] + x * tg[c + 1]
    else:
        pts = p.points
        hh = np.where(h > 0, h, 1.0)[:, None]
        t = ((6 * x * x - 6 * x) / hh * (pts[c] - pts[c + 1]) + (3 * x * x - 4 * x + 1) * tg[c]
             + (3 * x * x - 2 * x) * tg[c + 1])
        t = np.where((h > 0)[:, None], t, tg[c])
    n = np.linalg.norm(t, axis=1, keepdims=True)
    return np.where(n > 0, t / np.where(n > 0, n, 1.0), 0.0)


def _blend_corrections(V, p: FeedProfile, Tj: float, chunk: int = 4000):
    """Add the ``jerk`` controller's corner and curvature-jump blends to the axis velocities
    ``V`` (N, 3) sampled at ``p.time`` (see :func:`fir_corner_speed`, :func:`axis_kinematics`)."""
    ev = p.info.get("events") or {}
    t, st, vt = p.time, p.s_time - p.s[0], p.v_time
    T = p.period
    N = t.size
    for key in ("corners", "accel_steps"):
        if key not in ev:
            continue
        sc, dvec = ev[key][0], ev[key][1]
        if len(sc) == 0:
            continue
        sc = np.asarray(sc, float)
        dvec = np.asarray(dvec, float)
        Tc = np.asarray(ev[key][2], float) if len(ev[key]) > 2 else np.full(sc.size, Tj)
        Tc = np.maximum(Tc, Tj)
        # first sample at or past the event (the sharp V switches there), and the crossing time
        k0 = np.clip(np.searchsorted(st, sc, side="left"), 1, N - 1)
        s_a, s_b = st[k0 - 1], st[k0]
        with np.errstate(divide="ignore", invalid="ignore"):
            fr = np.clip(np.where(s_b > s_a, (sc - s_a) / (s_b - s_a), 1.0), 0.0, 1.0)
        tc = t[k0 - 1] + fr * T
        vc = vt[k0 - 1] + fr * (vt[k0] - vt[k0 - 1])
        half = float(Tc.max()) if key == "corners" else Tj / 2
        nk = int(math.ceil(half / T)) + 1
        offs = np.arange(-nk, nk + 1)
        for a in range(0, sc.size, chunk):
            b = min(a + chunk, sc.size)
            idx = k0[a:b, None] + offs[None, :]
            ok = (idx >= 0) & (idx < N)
            idx_c = np.clip(idx, 0, N - 1)
            tau = t[idx_c] - tc[a:b, None]
            H = (idx >= k0[a:b, None]).astype(float)
            if key == "corners":  # velocity step v dd through the triangle kernel (two FIR stages)
                u = np.clip(tau / Tc[a:b, None], -1.0, 1.0)
                Kc = np.where(u < 0, 0.5 * (1 + u) ** 2, 1 - 0.5 * (1 - u) ** 2)
                w = (Kc - H) * vc[a:b, None]
            else:  # acceleration step v^2 dK spread over Tj (integral of box CDF minus step)
                x = np.clip(tau + Tj / 2, 0.0, Tj)
                B1 = x * x / (2 * Tj) - np.maximum(tau, 0.0)
                B1 = np.where(tau >= Tj / 2, 0.0, B1)
                w = B1 * (vc[a:b, None] ** 2)
            w = np.where(ok, w, 0.0)
            for i in range(3):
                np.add.at(V[:, i], idx_c.ravel(), (w * dvec[a:b, i, None]).ravel())
    return V


def axis_kinematics(p: FeedProfile, machine: Machine | None = None) -> dict:
    """Axis velocity, acceleration and jerk of the scheduled motion, sampled at the period.

    The axis velocity is ``v(t) T(s(t))`` at ``t = k T`` (``T`` the profile's period; the
    path's tangent, the outgoing one at a corner); acceleration and jerk are its first and
    second differences / ``T``. Under the ``jerk`` controller (``model="fir"`` profiles, whose
    ``info["events"]`` hold the corners and curvature jumps) the controller's blends are added
    first: each corner's velocity step ``v dd`` is replaced by its passage through the two FIR
    stages (:func:`fir_corner_speed`) and each tangent join's acceleration step ``v^2 dK`` by a
    ramp over ``Tj`` (:func:`curvature_jump_speed`); the blends of neighbouring events add up.
    Other models keep the steps (a velocity step shows as an acceleration of about
    ``v |dd| / T``: the honest figure for a controller that does not blend).

    Returns ``{"amax", "jmax", "a2", "j2": (3,) arrays, "na", "nj": sample counts}``.
    """
    T = p.period
    out = {"na": 0, "nj": 0, "amax": np.zeros(3), "a2": np.zeros(3), "jmax": np.zeros(3),
           "j2": np.zeros(3)}
    if p.time.size < 4:
        return out
    V = p.v_time[:, None] * _tangent_at(p, p.s_time)
    if p.info.get("model") == "fir" and p.jerk_time > 0:
        V = _blend_corrections(V, p, p.jerk_time)
    if p.points is not None:  # an axis held within 1 nm does not move (evaluation noise)
        V[:, np.ptp(p.points, axis=0) <= STILL_AXIS_MM] = 0.0
    acc = np.diff(V, axis=0) / T
    jrk = np.diff(acc, axis=0) / T
    out.update(na=acc.shape[0], nj=jrk.shape[0], amax=np.abs(acc).max(axis=0),
               a2=(acc ** 2).sum(axis=0), jmax=np.abs(jrk).max(axis=0), j2=(jrk ** 2).sum(axis=0))
    return out


def _local_minima(v, tol):
    """Indices of interior local minima of ``v`` (plateau-aware: one index per flat bottom)."""
    if v.size < 3:
        return np.array([], dtype=np.int64)
    dv = np.diff(v)
    sign = np.where(dv > tol, 1, np.where(dv < -tol, -1, 0))
    nz = np.flatnonzero(sign)
    if nz.size < 2:
        return np.array([], dtype=np.int64)
    sg = sign[nz]
    turn = np.flatnonzero((sg[:-1] < 0) & (sg[1:] > 0))
    return nz[turn] + 1  # first sample of the bottom (after the last descending step)


def profile_metrics(profile: FeedProfile, machine: Machine | None = None, span: str = "all") -> dict:
    """Summary numbers of a feed profile.

    ``span="all"`` measures the whole path; ``"cruise"`` only from the first to the last
    sample where the speed sits on a limit (start and stop ramps excluded; for comparing the
    steady part, e.g. a constant-speed circle; "on a limit" here means within 1e-6 of ``vcap``).
    Keys:

    * ``cycle_time_s``: rest-to-rest time (whole path, whatever ``span``).
    * ``mean_feed_ratio``: time-averaged speed over F, i.e. ``length / cycle_time / F``
      (whole path); with a varying F, the time at the programmed feeds over the cycle time.
    * ``feed_cv``: coefficient of variation of ``v`` weighted by length, ``std_s(v) / mean_s(v)``.
    * ``feed_dips``: number of local minima of ``v(s)`` (plateau-aware, path ends excluded) where
      ``v`` is more than 10 % below the local limit ``vlim`` = pointwise min of the F, curvature,
      chord and axis limits before the passes (junction and segment-time caps are *not* part of
      it, so G01 corner slow-downs count as dips).
    * ``peak_accel``, ``rms_accel``, ``peak_jerk``: per axis ``{"X": .., "Y": .., "Z": ..}``,
      mm/s^2 and mm/s^3, from finite differences of the axis positions at ``t = k T`` (T the
      machine's period, default the profile's): 2nd differences / T^2, 3rd / T^3.
    * ``min_radius_mm``: 1 / max curvature (inf on straight paths; G01 segments have none).
    * ``curvature_limited_share``: share of path length where a curvature limit binds
      (``binding`` in CURVATURE_ACCEL, CURVATURE_JERK, after the passes).
    * ``binding_share``: share of path length per :class:`Limit` name.
    * ``length_mm``, ``peak_feed``, ``span``.
    """
    p = profile
    T = p.period if machine is None else machine.period
    s, v = p.s, p.v
    if span == "all":
        i0, i1 = 0, s.size - 1
    elif span == "cruise":
        on = np.flatnonzero((p.v >= p.vcap * (1 - 1e-6)) & (p.vcap > 0))
        i0, i1 = (int(on[0]), int(on[-1])) if on.size else (0, s.size - 1)
    else:
        raise ValueError(f"span must be 'all' or 'cruise', got {span!r}")
    sl = slice(i0, i1 + 1)
    ss, vv = s[sl], v[sl]
    w = np.zeros(ss.size)
    dss = np.diff(ss)
    w[:-1] += dss / 2
    w[1:] += dss / 2
    W = w.sum()
    if W > 0:
        mean = float((w * vv).sum() / W)
        std = float(np.sqrt((w * (vv - mean) ** 2).sum() / W))
    else:
        mean, std = float(vv.mean()), float(vv.std())
    cv = std / mean if mean > 0 else 0.0

    mins = _local_minima(v, 1e-9 * max(1.0, float(v.max())))
    mins = mins[(mins > i0) & (mins < i1)]
    dips = int(np.sum(v[mins] < 0.9 * p.vlim[mins]))

    # time-domain axis kinematics at t = k T
    s_lo, s_hi = s[i0], s[i1]
    tk = np.arange(0.0, p.cycle_time + T / 2, T)
    sk = np.interp(tk, p.time, p.s_time)
    sel = (sk >= s_lo) & (sk <= s_hi)
    if span == "cruise":
        ix = np.flatnonzero(sel)
        sk = sk[ix[0]:ix[-1] + 1] if ix.size else sk[:0]
    peak_a, rms_a, peak_j = {}, {}, {}
    if span == "all" and p.time.size >= 4:
        k = axis_kinematics(p, machine)
        for i, ax in enumerate(AXES):
            peak_a[ax] = float(k["amax"][i])
            rms_a[ax] = float(np.sqrt(k["a2"][i] / max(k["na"], 1)))
            peak_j[ax] = float(k["jmax"][i])
    elif p.points is not None and sk.size >= 4:
        X = _hermite(p.s, p.points, p.tangents, sk)
        acc = np.diff(X, 2, axis=0) / T ** 2
        jrk = np.diff(X, 3, axis=0) / T ** 3
        for i, ax in enumerate(AXES):
            peak_a[ax] = float(np.max(np.abs(acc[:, i])))
            rms_a[ax] = float(np.sqrt(np.mean(acc[:, i] ** 2)))
            peak_j[ax] = float(np.max(np.abs(jrk[:, i])))
    else:
        for ax in AXES:
            peak_a[ax] = rms_a[ax] = peak_j[ax] = float("nan")

    kmax = float(np.max(np.abs(p.kappa[sl]))) if ss.size else 0.0
    bw = w if W > 0 else np.ones(ss.size) / max(1, ss.size)
    bsum = bw.sum()
    bind = p.binding[sl]
    share = {lim.name: float(bw[bind == lim].sum() / bsum) for lim in Limit}
    curv = share[Limit.CURVATURE_ACCEL.name] + share[Limit.CURVATURE_JERK.name]
    L = p.length
    dsa = np.diff(s)
    ideal = float(np.sum(dsa * 0.5 * (1 / p.programmed[:-1] + 1 / p.programmed[1:])))
    return {
        "span": span,
        "length_mm": L,
        "cycle_time_s": p.cycle_time,
        "mean_feed_ratio": (ideal / p.cycle_time) if p.cycle_time > 0 else 0.0,
        "feed_cv": cv,
        "feed_dips": dips,
        "peak_feed": float(vv.max()) if vv.size else 0.0,
        "peak_accel": peak_a,
        "rms_accel": rms_a,
        "peak_jerk": peak_j,
        "min_radius_mm": (1.0 / kmax) if kmax > 0 else float("inf"),
        "curvature_limited_share": curv,
        "binding_share": share,
    }
