"""Feed profiles of whole paths: G01 programs (:func:`polyline_profile`) and paths of NURBS /
Line / Arc elements (:func:`curve_profile`).

Part of the feed model of :mod:`.feed` (see its docstring for the model)."""

from __future__ import annotations

import math

import numpy as np

from .machine import Machine
from .feed_model import FeedProfile, HOLD_CORNERS, Limit, SEGMENT_TIME_FACTOR, _as3, junction_speed
from .feed_schedule import _jerk_time, schedule_feed
from .feed_corners import corner_blend_accel, curvature_jump_speed, fir_corner_speed


# ----------------------------------------------------------------------------------------------
# G01 programs
# ----------------------------------------------------------------------------------------------
def _junction_caps(d_in, d_out, model, deviation, machine, junction_accel, s=None, jerk="fir",
                   stop_slow=False, return_time=False):
    if model == "exact-stop":
        return np.zeros(len(d_in))
    if model == "fir":
        Tj, _ = _jerk_time(jerk, machine)
        if Tj <= 0:  # no jerk filter: nothing to spread the corner over
            v = _junction_caps(d_in, d_out, "junction", deviation, machine, junction_accel)
            return (v, np.zeros(len(v))) if return_time else v
        return fir_corner_speed(d_in, d_out, deviation, machine, Tj, s=s, stop_slow=stop_slow,
                                return_time=return_time)
    if model == "tangent":  # tangent joins only (corners already rounded by the caller)
        return np.full(len(d_in), np.inf)
    if model != "junction":
        raise ValueError(f"model must be 'junction', 'fir', 'tangent' or 'exact-stop', got {model!r}")
    if junction_accel == "normal":
        acc = machine.a_normal
    elif junction_accel == "axis":
        acc = machine.A
    else:
        raise ValueError(f"junction_accel must be 'normal' or 'axis', got {junction_accel!r}")
    return junction_speed(d_in, d_out, deviation, acc)


def apply_point_caps(s, caps, kinds, point_caps, kind=None):
    """Lower ``caps`` (in place) to ``v`` at the samples at arc lengths ``s_pos`` (both samples
    of a corner), for ``point_caps = (s_pos (k,), v (k,))`` relative to ``s[0]``; ``kinds`` of
    the lowered samples become ``kind`` (default JUNCTION)."""
    if point_caps is None:
        return
    sp, v = (np.asarray(x, dtype=float).ravel() for x in point_caps)
    if sp.size == 0:
        return
    sr = s - s[0]
    lo = np.clip(np.searchsorted(sr, sp - 1e-9, side="left"), 0, s.size - 1)
    hi = np.clip(np.searchsorted(sr, sp + 1e-9, side="right") - 1, 0, s.size - 1)
    for ix in (lo, hi, np.minimum(lo + 1, hi)):
        low = v < caps[ix]
        np.minimum.at(caps, ix, v)
        kinds[ix[low]] = Limit.JUNCTION if kind is None else kind


def polyline_profile(points, feed, machine: Machine, junction_deviation=None,
                     model: str = "junction", *, ds: float = 0.01, jerk: str = "fir",
                     junction_accel: str = "normal", combined_accel: bool = False,
                     stop_slow: bool = False, accel=None, point_caps=None) -> FeedProfile:
    """Feed profile of a G01 chain through ``points`` (n, ndim) at feed ``feed`` (mm/min; a
    scalar or one value per segment, ``(n - 1,)``).

    Each segment is cut into ``max(2, ceil(L/ds))`` equal cells (curvature 0, its own direction); each
    vertex appears twice (incoming / outgoing tangent) and both samples get the junction cap.
    ``model="junction"``: grbl junction deviation with ``junction_deviation`` (mm; default the
    machine's chord error; pass the fit tolerance for fit comparisons) and acceleration
    ``junction_accel``: ``"normal"`` = the machine's normal acceleration limit, the one the
    curvature limit of curves uses (fair comparisons), ``"axis"`` = grbl's per-axis projection
    on the junction vector. ``model="exact-stop"``: v = 0 at every vertex. Every segment is
    capped at ``L / (1.02 T)``. Consecutive duplicate points are dropped. ``accel`` (one value
    per segment, mm/s^2) overrides the tangential acceleration per segment; ``point_caps``
    ``(s, v)`` caps the speed at arc lengths ``s`` (vertices; :func:`apply_point_caps`).
    """
    P = _as3(np.atleast_2d(np.asarray(points, dtype=float)), "points")
    if P.shape[0] < 2:
        raise ValueError(f"need at least 2 points, got {P.shape[0]}")
    seg = np.diff(P, axis=0)
    L = np.linalg.norm(seg, axis=1)
    keep = L > 1e-12
    if not np.any(keep):
        raise ValueError("all points coincide: the path has zero length")
    P = P[np.concatenate([[True], keep])]
    fd = np.asarray(feed, dtype=float)
    if fd.ndim == 1:
        if fd.shape != keep.shape:
            raise ValueError(f"feed must be a scalar or one value per segment ({keep.size},), "
                             f"got shape {fd.shape}")
        fd = fd[keep]
    ac = None if accel is None else np.asarray(accel, dtype=float)
    if ac is not None:
        if ac.shape != keep.shape:
            raise ValueError(f"accel must have one value per segment ({keep.size},), got {ac.shape}")
        ac = ac[keep]
    seg, L = seg[keep], L[keep]
    d = seg / L[:, None]
    ns = L.size
    k = np.maximum(2, np.ceil(L / float(ds))).astype(np.int64)  # >= 2: room to move between stops
    cnt = k + 1
    offs = np.cumsum(cnt) - cnt
    sid = np.repeat(np.arange(ns), cnt)
    j = np.arange(int(cnt.sum())) - offs[sid]
    frac = j / k[sid]
    s0 = np.concatenate([[0.0], np.cumsum(L)])
    s = s0[sid] + L[sid] * frac
    ends = offs + k
    s[ends] = s0[1:]
    pts = P[sid] + d[sid] * (L[sid] * frac)[:, None]
    pts[ends] = P[1:]
    tg = d[sid]
    caps = (L / (SEGMENT_TIME_FACTOR * machine.period))[sid]
    kinds = np.full(s.size, Limit.SEGMENT_TIME, dtype=np.int8)
    dev = machine.chord_error if junction_deviation is None else float(junction_deviation)
    hold = None
    blend = None
    events = {}
    if ns > 1:
        vj = _junction_caps(d[:-1], d[1:], model, dev, machine, junction_accel, s=s0[1:-1],
                            jerk=jerk, stop_slow=stop_slow, return_time=(model == "fir"))
        Tb = None
        if model == "fir":
            vj, Tb = vj
        for idx in (ends[:-1], offs[1:]):
            low = vj < caps[idx]
            caps[idx] = np.where(low, vj, caps[idx])
            kinds[idx] = np.where(low, Limit.JUNCTION, kinds[idx])
        if model == "fir":
            turn = np.linalg.norm(d[1:] - d[:-1], axis=1) > 0
            hold = np.zeros(s.size, bool)
            hold[ends[:-1][turn]] = hold[offs[1:][turn]] = HOLD_CORNERS
            events["corners"] = (s0[1:-1][turn], (d[1:] - d[:-1])[turn], Tb[turn])
            if combined_accel:
                blend = corner_blend_accel(s, s0[1:-1][turn], (d[1:] - d[:-1])[turn], vj[turn],
                                           Tb[turn])
    apply_point_caps(s, caps, kinds, point_caps)
    prof = schedule_feed(s, np.zeros(s.size), tg, fd[sid] if fd.ndim else fd, machine,
                         points=pts, caps=caps,
                         cap_kinds=kinds, jerk=jerk, hold=hold, combined_accel=combined_accel,
                         blend_accel=blend, accel=None if ac is None else ac[sid])
    prof.info.update(segments=int(ns), model=model, junction_deviation=dev, events=events)
    return prof


# ----------------------------------------------------------------------------------------------
# paths of NURBS / Line / Arc elements
# ----------------------------------------------------------------------------------------------
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)


def _sample_nurbs(c, ds, chord_tol):
    u_c, _ = c.sample_by_chord(chord_tol)
    u_c = np.unique(u_c)
    p_c = c(u_c)
    lens = np.linalg.norm(np.diff(p_c, axis=0), axis=1)
    k = np.maximum(1 if lens.size > 1 else 2, np.ceil(lens / ds)).astype(np.int64)
    offs = np.cumsum(k) - k
    cid = np.repeat(np.arange(k.size), k)
    j = np.arange(int(k.sum())) - offs[cid]
    du = np.diff(u_c)
    u = np.concatenate([u_c[:-1][cid] + du[cid] * (j / k[cid]), u_c[-1:]])
    # exact arc length: 4-point Gauss-Legendre per cell
    lo, hi = u[:-1, None], u[1:, None]
    uq = 0.5 * (hi - lo) * _GL_X[None, :] + 0.5 * (hi + lo)
    sp = np.linalg.norm(c(uq, 1), axis=-1)
    sl = np.concatenate([[0.0], np.cumsum((0.5 * (hi - lo) * _GL_W[None, :] * sp).sum(axis=1))])
    p, d1, d2 = c.derivatives(u, 2)
    s1 = np.einsum("ij,ij->i", d1, d1)
    s2 = np.einsum("ij,ij->i", d2, d2)
    s12 = np.einsum("ij,ij->i", d1, d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kap = np.where(s1 > 0, np.sqrt(np.maximum(s1 * s2 - s12 * s12, 0.0)) / s1 ** 1.5, 0.0)
        tg = d1 / np.sqrt(s1)[:, None]
    return sl, p, tg, kap


def _sample_arc(e, ds):
    from .path import PLANE_AXES

    L = e.length()
    n = max(2, int(math.ceil(L / ds)))
    u = np.linspace(0.0, 1.0, n + 1)
    p = e.at(u)
    i, j, kx = PLANE_AXES[e.plane]
    a0, sweep = e._angles()
    r0 = e.radius
    c = e.center
    r1 = float(np.hypot(e.end[i] - c[i], e.end[j] - c[j]))
    ang = a0 + sweep * u
    r = r0 + (r1 - r0) * u
    d1 = np.empty_like(p)
    d1[:] = e.end - e.start
    d1[:, i] = (r1 - r0) * np.cos(ang) - r * sweep * np.sin(ang)
    d1[:, j] = (r1 - r0) * np.sin(ang) + r * sweep * np.cos(ang)
    d1[:, kx] = e.end[kx] - e.start[kx]
    tg = d1 / np.linalg.norm(d1, axis=1, keepdims=True)
    hpitch = (e.end[kx] - e.start[kx]) / abs(sweep) if sweep else 0.0
    kap = np.full(u.size, r0 / (r0 * r0 + hpitch * hpitch) if r0 > 0 else 0.0)
    return u * L, p, tg, kap


def _sample_line(e, ds):
    L = e.length()
    n = max(2, int(math.ceil(L / ds)))
    f = np.linspace(0.0, 1.0, n + 1)
    d = (e.end - e.start) / L
    p = e.start + (e.end - e.start) * f[:, None]
    return f * L, p, np.broadcast_to(d, p.shape).copy(), np.zeros(f.size)


def _end_curvature(e):
    """Curvature vectors ``dT/ds`` (1/mm, (2, 3)) at the start and end of an element."""
    from .curve import NurbsCurve
    from .path import Arc

    out = np.zeros((2, 3))
    if isinstance(e, NurbsCurve):
        lo, hi = e.domain
        for k, u in enumerate((lo, hi)):
            _, d1, d2 = (np.asarray(x, float)[0] for x in e.derivatives(np.array([u]), 2))
            d1, d2 = _as3(d1[None], "d")[0], _as3(d2[None], "d")[0]
            s1 = float(d1 @ d1)
            if s1 > 0:
                t = d1 / math.sqrt(s1)
                out[k] = (d2 - (d2 @ t) * t) / s1
    elif isinstance(e, Arc):
        from .path import PLANE_AXES

        i, j, _ = PLANE_AXES[e.plane]
        for k, p in enumerate((e.start, e.end)):
            r = np.zeros(3)
            r[i], r[j] = e.center[i] - p[i], e.center[j] - p[j]
            rr = float(r @ r)
            if rr > 0:
                out[k] = r / rr
    return out


def curve_profile(elements, feed, machine: Machine, *, junction_deviation=None,
                  model: str = "junction", ds: float = 0.01, chord_tol: float = 1e-4,
                  jerk: str = "fir", junction_accel: str = "normal", curvature_rate: bool = False,
                  gap_tol: float = 1e-3, accel=None, combined_accel: bool = False,
                  stop_slow: bool = False, point_caps=None) -> FeedProfile:
    """Feed profile of a path made of ``NurbsCurve`` / ``Line`` / ``Arc`` elements, rest to rest,
    at ``feed`` mm/min (a scalar or one value per element).

    Each element is sampled by arc length with step at most ``ds`` (NURBS: ``sample_by_chord
    (chord_tol)`` refined to ``ds``, finer where the chord tolerance needs it; arc length by
    Gauss quadrature, curvature and tangents from the curve's derivatives; arcs ``1/R``
    (helices ``r / (r^2 + h^2)``); lines 0). At each join the end tangent of one element and
    the start tangent of the next are compared and the junction model of
    :func:`polyline_profile` caps the speed (no cap when they agree; ``model="exact-stop"``
    stops at every join). Each element (a block) is capped at ``L / (1.02 T)``.
    ``curvature_rate=True`` passes ``dkappa/ds`` (per element, finite differences) to the jerk
    limit. Joins farther apart than ``gap_tol`` mm raise ``ValueError``. ``accel`` (one value
    per element, mm/s^2) overrides the tangential acceleration limit per element;
    ``point_caps`` ``(s, v)`` caps the speed at arc lengths ``s`` (joins).
    ``model="fir"`` (the ``jerk`` controller): corners by :func:`fir_corner_speed` and tangent
    joins where the curvature vector jumps by :func:`curvature_jump_speed`, both held over the
    filter window; the events are kept in ``info["events"]`` for :func:`axis_kinematics`.
    """
    from .curve import NurbsCurve
    from .path import Arc, Line

    elements = list(elements)
    fd = np.asarray(feed, dtype=float)
    if fd.ndim == 1 and fd.shape != (len(elements),):
        raise ValueError(f"feed must be a scalar or one value per element ({len(elements)},), "
                         f"got shape {fd.shape}")
    parts = []
    for idx, e in enumerate(elements):
        if isinstance(e, NurbsCurve):
            sl, p, tg, kap = _sample_nurbs(e, float(ds), float(chord_tol))
        elif isinstance(e, Arc):
            sl, p, tg, kap = _sample_arc(e, float(ds))
        elif isinstance(e, Line):
            if e.length() <= 1e-12:
                continue
            sl, p, tg, kap = _sample_line(e, float(ds))
        else:
            raise TypeError(f"element {idx}: expected NurbsCurve, Line or Arc, got {type(e).__name__}")
        if sl[-1] <= 1e-12:
            continue
        parts.append((idx, sl, _as3(p, "points"), _as3(tg, "tangents"), kap, _end_curvature(e)))
    if not parts:
        raise ValueError("the path has zero length")
    for (i0, _, p0, *_), (i1, _, p1, *_) in zip(parts[:-1], parts[1:]):
        gap = float(np.linalg.norm(p1[0] - p0[-1]))
        if gap > gap_tol:
            raise ValueError(f"elements {i0} and {i1} do not join: gap {gap:.6g} mm > {gap_tol} mm")
    dev = machine.chord_error if junction_deviation is None else float(junction_deviation)
    lens = np.array([pt[1][-1] for pt in parts])
    start = np.concatenate([[0.0], np.cumsum(lens)[:-1]])
    s = np.concatenate([pt[1] + st for pt, st in zip(parts, start)])
    pts = np.concatenate([pt[2] for pt in parts])
    tg = np.concatenate([pt[3] for pt in parts])
    kap = np.concatenate([pt[4] for pt in parts])
    sizes = np.array([pt[1].size for pt in parts])
    offs = np.cumsum(sizes) - sizes
    ends = offs + sizes - 1
    eid = np.repeat(np.arange(len(parts)), sizes)
    caps = (lens / (SEGMENT_TIME_FACTOR * machine.period))[eid]
    kinds = np.full(s.size, Limit.SEGMENT_TIME, dtype=np.int8)
    corners = 0
    hold = None
    blend = None
    events = {}
    if len(parts) > 1:
        d_in, d_out = tg[ends[:-1]], tg[offs[1:]]
        cosang = np.clip(np.einsum("ij,ij->i", d_in, d_out), -1, 1)
        kink = cosang < math.cos(1e-6)
        corners = int(np.sum(kink))
        vj = np.full(len(d_in), np.inf)
        Tb = np.zeros(len(d_in))
        if np.any(kink):
            r = _junction_caps(d_in[kink], d_out[kink], model, dev, machine, junction_accel,
                               s=s[ends[:-1]][kink], jerk=jerk, stop_slow=stop_slow,
                               return_time=(model == "fir"))
            if model == "fir":
                vj[kink], Tb[kink] = r
            else:
                vj[kink] = r
        if model == "fir":
            Tj, _ = _jerk_time(jerk, machine)
            K_in = np.array([pt[5][1] for pt in parts[:-1]]).reshape(-1, 3)
            K_out = np.array([pt[5][0] for pt in parts[1:]]).reshape(-1, 3)
            dK = K_out - K_in
            jump = np.linalg.norm(dK, axis=1) > 1e-9  # at corners too: both steps are blended
            if np.any(jump) and Tj > 0:
                vj[jump] = np.minimum(vj[jump], curvature_jump_speed(dK[jump], machine, Tj))
            hold = np.zeros(s.size, bool)
            hold[ends[:-1][kink | jump]] = hold[offs[1:][kink | jump]] = HOLD_CORNERS
            events["corners"] = (s[ends[:-1]][kink] - s[0], (d_out - d_in)[kink], Tb[kink])
            events["accel_steps"] = (s[ends[:-1]][jump] - s[0], dK[jump])
            if combined_accel and np.any(kink):
                blend = corner_blend_accel(s, s[ends[:-1]][kink], (d_out - d_in)[kink],
                                           vj[kink], Tb[kink])
        for ix in (ends[:-1], offs[1:]):
            low = vj < caps[ix]
            caps[ix] = np.where(low, vj, caps[ix])
            kinds[ix] = np.where(low, Limit.JUNCTION, kinds[ix])
    dk = None
    if curvature_rate:
        dk = np.zeros(s.size)
        for o, n_ in zip(offs, sizes):
            if n_ > 2:
                ss = s[o:o + n_]
                dk[o:o + n_] = np.gradient(kap[o:o + n_], ss)
    if fd.ndim:
        fd = fd[np.array([pt[0] for pt in parts])][eid]
    accel_s = None
    if accel is not None:
        ac = np.asarray(accel, dtype=float)
        if ac.shape != (len(elements),):
            raise ValueError(f"accel must have one value per element ({len(elements)},), got {ac.shape}")
        accel_s = ac[np.array([pt[0] for pt in parts])][eid]
    apply_point_caps(s, caps, kinds, point_caps)
    prof = schedule_feed(s, kap, tg, fd, machine, points=pts, caps=caps, cap_kinds=kinds,
                         dkappa=dk, jerk=jerk, accel=accel_s, hold=hold,
                         combined_accel=combined_accel, blend_accel=blend)
    prof.info.update(elements=len(parts), corners=corners, model=model, junction_deviation=dev,
                     events=events)
    return prof
