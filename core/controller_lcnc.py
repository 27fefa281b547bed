"""The ``linuxcnc`` controller model: LinuxCNC 2.9's naive CAM detector, its blend arcs and
look-ahead (read from tp.c / blendmath.c / emccanon.cc).

Part of the controller models of :mod:`.controller`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .feed import curve_profile
from .machine import Machine
from .path import PLANE_AXES, Arc, Line


LCNC_TAN_RATIO = 0.5          # BLEND_ACC_RATIO_TANGENTIAL
LCNC_NORMAL_RATIO = math.sqrt(1 - 0.25)  # BLEND_ACC_RATIO_NORMAL = 0.866
LCNC_SHARP_DEG = 2.0          # tpSetupTangent: anti-parallel within 2 deg -> exact stop
LCNC_GAP_CYCLES = 4           # ARC_BLEND_GAP_CYCLES (lcnc_time.sh INI)
LCNC_MAX_CHAIN = 101          # emccanon.cc linkable: chained_points.size() > 100 -> flush

def _dir(e):
    d = np.asarray(e.end[:3], float) - np.asarray(e.start[:3], float)
    n = float(np.linalg.norm(d))
    return d / n if n > 0 else d


def naive_cam_merge(points, tol):
    """LinuxCNC's naive CAM detector on a G1 chain: indices of the points kept.

    A point is absorbed while the line from the group's start to the newest point passes
    within ``tol`` of every point in between (``emccanon.cc: linkable``, at most
    :data:`LCNC_MAX_CHAIN` points per group). Returns the indices into ``points`` of the ends
    of the merged lines (the first point included).
    """
    P = np.asarray(points, float)
    n = len(P)
    keep = [0]
    if n < 2 or tol <= 0:
        return list(range(n))
    start = 0
    chain_end = 1  # chained points start+1 .. chain_end (inclusive) are candidates
    j = 2
    while j < n:
        B = P[start]
        M = P[j] - B
        mm = float(M @ M)
        mids = P[start + 1:j]
        ok = j - start <= LCNC_MAX_CHAIN and mm > 0
        if ok:
            t0 = np.clip(((mids - B) @ M) / mm, 0.0, 1.0)
            D = np.linalg.norm(mids - (B + t0[:, None] * M), axis=1)
            ok = bool(np.all(D <= tol))
        if ok:
            chain_end = j
            j += 1
            continue
        keep.append(chain_end)
        start = chain_end
        chain_end = start + 1
        j = chain_end + 1
    if keep[-1] != n - 1:
        keep.append(n - 1)
    return keep


def linuxcnc_blend(elements, feeds, tol, machine: Machine):
    """Elements as LinuxCNC 2.9 executes them: merged G1 lines with tangent blend arcs at the
    line-line corners (see the module docstring). Returns ``(elements, feeds, kinds)`` with
    ``kinds`` ``"line"``, ``"arc"`` (G2/G3 and blend arcs, a blend arc with the line remainder
    it consumed as its straight start) or ``"spline"`` (NURBS / G5), and
    ``stops`` the indices of elements after which the planner stops (sharp corners)."""
    # 1. naive CAM merge of runs of lines with one feed
    merged, mfeeds = [], []
    i = 0
    n = len(elements)
    while i < n:
        if type(elements[i]) is Line:
            j = i
            while j + 1 < n and type(elements[j + 1]) is Line and feeds[j + 1] == feeds[i]:
                j += 1
            pts = np.vstack([elements[i].start[:3]] + [e.end[:3] for e in elements[i:j + 1]])
            ks = naive_cam_merge(pts, tol)
            for a, b in zip(ks[:-1], ks[1:]):
                merged.append(Line(pts[a], pts[b]))
                mfeeds.append(feeds[i])
            i = j + 1
        else:
            merged.append(elements[i])
            mfeeds.append(feeds[i])
            i += 1
    # 2. blend arcs at line-line corners
    a_max = float(min(machine.acceleration))
    a_n = LCNC_NORMAL_RATIO * a_max
    out, ofeeds, kinds, stops, stop_after = [], [], [], set(), []
    starts = [np.asarray(e.start[:3], float) for e in merged]
    ends = [np.asarray(e.end[:3], float) for e in merged]
    trim_start = np.zeros(len(merged))
    trim_end = np.zeros(len(merged))
    blends = {}
    for k in range(len(merged) - 1):
        e1, e2 = merged[k], merged[k + 1]
        if type(e1) is not Line or type(e2) is not Line:
            continue
        u1, u2 = _dir(e1), _dir(e2)
        c = float(np.clip(u1 @ u2, -1.0, 1.0))
        phi = math.acos(c)
        if phi < 1e-6:
            continue
        if phi > math.pi - math.radians(LCNC_SHARP_DEG):
            stops.add(k)
            continue
        theta = (math.pi - phi) / 2
        L1, L2 = e1.length(), e2.length()
        d_tol = math.cos(theta) * tol / (1 - math.sin(theta))
        d_geom = min(L1 - trim_start[k], 0.5 * L1, 0.5 * L2, d_tol)
        R_geom = math.tan(theta) * d_geom
        v_goal = min(mfeeds[k], mfeeds[k + 1]) / 60.0
        v_plan = min(math.sqrt(a_n * R_geom), v_goal)
        a_par = 0.5 * a_max
        v_tri = math.sqrt(2 * a_par * d_geom)
        s_blend = min(v_tri, v_plan) / a_par * v_plan
        R_blend = min(s_blend / phi, R_geom)
        R = max(v_plan * v_plan / a_n, R_blend)
        R = min(R, R_geom)
        d = R / math.tan(theta)
        if R <= 1e-12:
            stops.add(k)
            continue
        trim_end[k] = d
        trim_start[k + 1] = d
        P = ends[k]
        a0 = P - u1 * d
        a1 = P + u2 * d
        # centre: along the bisector normal, R from both tangent points
        nrm = u2 - u1
        nrm = nrm / np.linalg.norm(nrm)
        centre = P + nrm * (R / math.sin(theta))
        blends[k] = (a0, a1, centre, u1, u2, R, v_plan)
    lead = {}
    for k, e in enumerate(merged):
        if type(e) is Line:
            s0 = starts[k] + _dir(e) * trim_start[k]
            s1 = ends[k] - _dir(e) * trim_end[k]
            rest = e.length() - trim_start[k] - trim_end[k]
            # blendCheckConsume: a line left shorter than ARC_BLEND_GAP_CYCLES periods at the
            # blend speed is consumed by the blend arc at its end: it becomes the straight
            # start of that segment (SphericalArc.line_length), run at the arc's tangential
            # acceleration and within its speed v_plan. Only the line before a blend can be
            # consumed, so the run's last line never is.
            consumed = k in blends and rest < LCNC_GAP_CYCLES * machine.period * blends[k][6]
            if consumed:
                lead[k] = s0
            elif rest > 1e-9:
                out.append(Line(s0, s1))
                ofeeds.append(mfeeds[k])
                kinds.append("line")
        else:
            out.append(e)
            ofeeds.append(mfeeds[k])
            kinds.append("spline" if type(e) is not Arc else "arc")
        if k in stops:
            stop_after.append(len(out) - 1)
        if k in blends:
            a0, a1, centre, u1, u2, R, _ = blends[k]
            out.append(_BlendArc(a0, a1, centre, u1, u2, R, lead.get(k)))
            ofeeds.append(min(mfeeds[k], mfeeds[k + 1]))
            kinds.append("arc")
    return out, ofeeds, kinds, stop_after


class _BlendArc:
    """A circular arc in any plane through ``a0`` (tangent ``u1``) and ``a1`` (tangent ``u2``),
    radius ``R``, centre ``centre``, with an optional straight lead-in from ``lead`` to ``a0``
    (the consumed line remainder, ``SphericalArc.line_length``): one planner segment."""

    def __init__(self, a0, a1, centre, u1, u2, R, lead=None):
        self.arc_start, self.end, self.center = np.asarray(a0), np.asarray(a1), np.asarray(centre)
        self.u1, self.u2, self.R = np.asarray(u1), np.asarray(u2), float(R)
        self.sweep = math.acos(float(np.clip(self.u1 @ self.u2, -1, 1)))
        self.lead = None if lead is None else np.asarray(lead, float)
        self.line_length = 0.0 if lead is None else float(np.linalg.norm(self.arc_start - self.lead))
        self.start = self.arc_start if lead is None else self.lead

    def length(self):
        return self.R * self.sweep + self.line_length


def _as_arc_or_nurbs(e):
    """A blend arc as an exact rational quadratic NURBS (any plane); with a lead-in line, one
    curve of two pieces (the line as a straight quadratic, a double knot, then the arc)."""
    from .curve import NurbsCurve

    a0 = e.arc_start
    P = a0 + e.u1 * (e.R * math.tan(e.sweep / 2))  # the corner of the tangent lines
    w = math.cos(e.sweep / 2)
    if e.line_length <= 1e-12:
        return NurbsCurve(2, [0, 0, 0, 1, 1, 1], np.vstack([a0, P, e.end]), [1.0, w, 1.0])
    # knot spans proportional to the pieces' lengths (keeps the parameter speed near uniform)
    t = e.line_length / e.length()
    return NurbsCurve(2, [0, 0, 0, t, t, 1, 1, 1],
                      np.vstack([e.lead, 0.5 * (e.lead + a0), a0, P, e.end]), [1.0, 1.0, 1.0, w, 1.0])


def _linuxcnc_profile(elements, feeds, machine, *, tol, ds, depth, model_override=None):
    a_max = float(min(machine.acceleration))
    m = dataclasses.replace(machine, normal_acceleration=LCNC_NORMAL_RATIO * a_max,
                            normal_jerk=math.inf, chord_error=1e9)
    if model_override == "exact-stop":
        els, fds, kinds, stops = list(elements), list(feeds), [
            "line" if type(e) is Line else "arc" if type(e) is Arc else "spline" for e in elements], []
    else:
        els, fds, kinds, stops = linuxcnc_blend(list(elements), list(feeds), tol, machine)
    conv = [(_as_arc_or_nurbs(e) if isinstance(e, _BlendArc) else e) for e in els]
    acc = []
    for i, (e, k) in enumerate(zip(els, kinds)):
        if k == "line":
            d = np.abs(_dir(e))
            with np.errstate(divide="ignore"):
                acc.append(float(np.min(np.where(d > 0, machine.A / np.where(d > 0, d, 1), np.inf))))
        elif type(e) is Arc and i < len(els) - 1:
            acc.append(arc_tangential_ratio(e, machine) * arc_acceleration(e, machine))
        else:
            acc.append(LCNC_TAN_RATIO * a_max)
    if acc and model_override != "exact-stop":
        # the last segment of a run keeps the parabolic-blend term condition (no successor
        # replaced it): tcGetOverallMaxAccel halves its acceleration, and the optimizer limits
        # its predecessor's final speed to findVPeak(a, L) = sqrt(a L) (tpRunOptimization,
        # tpCalculateOptimizationInitialVel)
        acc[-1] *= 0.5
    p = curve_profile(conv, np.asarray(fds, float), m, junction_deviation=tol,
                      model=model_override or "junction", ds=ds, jerk="none",
                      accel=np.asarray(acc), junction_accel="normal", gap_tol=1.0)
    # look-ahead depth: at the end of element i, a stop must be possible within the next
    # `depth` elements; and the planner stops at sharp corners.
    _apply_lookahead(p, conv, np.asarray(acc), depth, stops, m)
    p.info["controller"] = "linuxcnc"
    p.info["lcnc_elements"] = len(conv)
    return p


def lookahead_end_speed2(lens, acc, depth):
    """Square of the largest speed at the end of each element that LinuxCNC's optimizer allows.

    ``tpRunOptimization`` walks back from the newest queued segment over ``depth + 1``
    segments each time one is queued: the newest one (not finalized, it may still lose up to
    half its length to the next blend) gives its predecessor ``findVPeak(a, L) = sqrt(a L)``
    (``tpCalculateOptimizationInitialVel``), every finalized one ``vs_back = sqrt(v_f^2 + 2 a L)``
    (``tpComputeOptimalVelocity``), each with **its own** tangential acceleration ``a``
    (``tcGetTangentialMaxAccel``). Element ``k``'s final speed is last raised when element
    ``k + depth + 1`` is queued, so (without the other caps, which the scheduler's own passes
    apply)::

        v_end(k)^2 <= sum_{j=k+1}^{k+depth} 2 a_j L_j + a_{k+depth+1} L_{k+depth+1}

    with the sum cut at the last element of the run, which always counts ``a L`` (the program's
    last segment is never finalized by a successor). ``lens``, ``acc`` (n,); returns (n,), the
    last element's 0 (it ends at rest). Linear cost (cumulative sums).
    """
    lens = np.asarray(lens, float)
    acc = np.asarray(acc, float)
    n = lens.size
    two = np.concatenate([[0.0], np.cumsum(2.0 * acc * lens)])
    idx = np.arange(n)
    last = np.minimum(idx + 1 + depth, n - 1)        # the half-counted element
    full = two[last] - two[np.minimum(idx + 1, n)]  # elements k+1 .. last-1, 2 a L each
    out = np.maximum(full, 0.0) + (acc * lens)[last]
    out[-1] = 0.0
    return out


def arc_acceleration(arc, machine: Machine) -> float:
    """The acceleration LinuxCNC's interpreter gives a planar arc: the smaller limit of the
    plane's two axes (``emccanon.cc: ARC_FEED``, ``a_max_axes``; helical arcs: the same, the
    helix axis adds no bound in this model)."""
    i, j, _ = PLANE_AXES[arc.plane]
    return float(min(machine.A[i], machine.A[j]))


def arc_tangential_ratio(arc, machine: Machine) -> float:
    """Share of the acceleration LinuxCNC 2.9 gives a G2/G3 arc (or a G5 biarc arc) along its
    path, ``acc_ratio_tan`` of ``pmCircleActualMaxVel`` (``blendmath.c``), applied when the arc
    is finalized (``tcFinalizeLength``: once its successor is queued, so never to a run's last
    segment, which keeps the default 0.5).

    The arc's maximum speed is ``v_m = min(v_axes, sqrt(0.866 a R), L / (1.02 T))`` (the
    interpreter's planar cap and axis limits, ``tcClampVelocityByLength``). If ``v_m^2 / R``
    reaches ``0.866 a`` the ratio is ``BLEND_ACC_RATIO_TANGENTIAL`` = 0.5; below it is
    ``sqrt(1 - (v_m^2 / (R a))^2)``: an arc whose speed the axes limit, not its radius, keeps
    most of the acceleration for speed changes (R100 at V 166.7, A 1000: 0.96).
    """
    i, j, _ = PLANE_AXES[arc.plane]
    a = arc_acceleration(arc, machine)
    R = max(float(arc.radius), 1e-12)
    v_axes = float(min(machine.V[i], machine.V[j]))
    v_m = min(v_axes, math.sqrt(LCNC_NORMAL_RATIO * a * R),
              float(arc.length()) / (1.02 * machine.period))
    a_n = v_m * v_m / R
    if a_n >= LCNC_NORMAL_RATIO * a:
        return LCNC_TAN_RATIO
    return math.sqrt(1.0 - (a_n / a) ** 2)


def _apply_lookahead(p, elements, acc, depth, stops, machine):
    """Re-schedule ``p`` with the look-ahead and sharp-corner caps (in place of ``p``'s
    arrays: a new profile is computed and its fields copied)."""
    from .feed import schedule_feed

    lens = np.array([float(e.length()) for e in elements])
    if lens.size == 0:
        return
    ends_s = np.cumsum(lens)
    v_la = np.sqrt(lookahead_end_speed2(lens, acc, depth))
    cap = np.full(p.s.size, np.inf)
    s_rel = p.s - p.s[0]
    # samples at (or just before) each element end
    k_end = np.clip(np.searchsorted(s_rel, ends_s - 1e-9, side="left"), 0, p.s.size - 1)
    for st in stops:
        if 0 <= st < lens.size:
            v_la[st] = 0.0
    np.minimum.at(cap, k_end, v_la)
    if np.all(np.isinf(cap)):
        return
    caps = np.minimum(p.vcap, cap)
    kinds = np.where(cap < p.vcap, 7, p.cap_kind).astype(np.int8)
    acc_cell = np.empty(p.s.size)
    eid = np.clip(np.searchsorted(ends_s, s_rel, side="left"), 0, lens.size - 1)
    acc_cell[:] = acc[eid]
    q = schedule_feed(p.s, p.kappa, p.tangents, p.programmed * 60.0, machine, points=p.points,
                      caps=caps, cap_kinds=kinds, jerk="none", accel=acc_cell)
    for f in dataclasses.fields(q):
        if f.name != "info":
            object.__setattr__(p, f.name, getattr(q, f.name))
    p.info.update(lookahead_depth=depth)
