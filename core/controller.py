"""Named controller models: how a CNC control turns a program into motion.

Every model plans each cutting run rest to rest on the path the program describes, under the
limits of one :class:`~nurbspost.core.machine.Machine`, and applies **the same limits to G01
programs and to curves** (lines, arcs and NURBS are elements of one path; a G01 vertex and a
non-tangent join between curves are both corners). Select with ``analyze --controller NAME``
or the ``controller`` key of the machine TOML.

``jerk`` (default): a jerk-limited high-end CNC of the kind that runs G06.2
    Pointwise limits of :func:`nurbspost.core.feed.static_limits` (F, ``sqrt(A_n / kappa)``,
    ``(J_n / kappa^2)^(1/3)``, chord error, axis velocity), tangential acceleration ``A_t``
    in the look-ahead passes, then the FIR jerk filter of length ``Tj = A_t / J_t`` (the
    "bell-shaped acc/dec" of such controls; :func:`nurbspost.core.feed.schedule_feed`,
    ``jerk="fir"``: the tangential jerk is within ``J_t`` except on short moves and fast
    varying limits, where it can reach **up to 2 J_t**; that is the guarantee this model
    states and ``within_limits`` checks). Corners (G01 vertices, non-tangent joins) by FIR
    corner smoothing (Tajima & Sencer 2016; :func:`nurbspost.core.feed.fir_corner_speed`):
    the axis-velocity step is spread over the filter stages, rounding the corner by
    ``v Tj sin(phi/2) / 3`` (two stages; one stage would give ``/ 4`` and unbounded jerk), so
    ``v_c = min(3 delta_j / (Tj sin(phi/2)), A_i Tj / |dd_i|, a_n Tj / |dd|, J_i Tj^2 / |dd_i|)``
    (``a_n = 0.866 A`` as for curves, per axis and for the blend's acceleration vector) with the
    neighbouring corners' blends superposed (the scheduler keeps the filtered speed at the
    corner within ``v_c``; its stamps hold it over the filter window). Near corners the speed
    changes get ``sqrt(A^2 - a_b^2)`` with ``a_b`` the blends' acceleration (bounded by
    :func:`nurbspost.core.feed.corner_blend_accel`), exactly as on curves with ``a_b = v^2
    kappa``: **one acceleration budget for G01 corners and curves**. An isolated corner
    slower than ``A_t Tj / 2`` is an exact stop; per cutting run the faster of two strategies
    for the other slow corners is used: crawl through them at ``v_c`` (about ``2 Tj`` per
    corner window) or stop at each (dwell ``Tj + T``). Joins where the curvature jumps (line
    to arc, curve to curve, at corners too): ``v^2 |dK_i| <= J_i Tj``
    (:func:`nurbspost.core.feed.curvature_jump_speed`), the acceleration step ramped over
    ``Tj``. Curves: normal acceleration within ``0.866 A``, tangential within
    ``sqrt(A^2 - a_n^2)`` and ``J / (6 kappa v)`` (the normal jerk of a speed change within
    ``J / 2``), the
    ``v^3 dkappa/ds`` term in the curvature-jerk limit. Block rate: every block (G01 segment,
    arc, NURBS curve) lasts at least ``1.02 T``: ``v <= L / (1.02 T)``.

``linuxcnc``: LinuxCNC 2.9's trajectory planner (``tpmod``) as it behaves
    Source: LinuxCNC 2.9.0 ``src/emc/tp/tp.c``, ``blendmath.c``, ``tc.c`` and the interpreter's
    ``emccanon.cc``; calibrated against the real planner (``bench/lcnc_calibrate.py``,
    ``bench/lcnc_calibration.json``). No jerk limit (trapezoidal). Modelled:

    * *naive CAM detector* (``G64 P Q``, here ``Q = P = delta_j``): consecutive G1 moves merge
      into one line while every intermediate point stays within ``delta_j`` of it (at most
      101 points per merged line), as ``emccanon.cc: linkable`` does;
    * *G64 blending* of line-line corners by a tangent blend arc (``blendComputeParameters``):
      with ``theta = (pi - phi) / 2``, ``d = min(delta_j cos(theta) / (1 - sin(theta)),
      L_prev / 2, L_next / 2)``, ``R = d tan(theta)``, blend speed ``sqrt(0.866 A R)``; the
      lines are trimmed by the blend's tangent length; corners sharper than 178 deg
      deflection stop;
    * *arcs* (G2/G3 and blend arcs): speed ``<= sqrt(0.866 A R)``
      (``BLEND_ACC_RATIO_NORMAL = sqrt(1 - 0.5^2)``); blend arcs and a run's last arc have
      tangential acceleration ``A / 2`` (``BLEND_ACC_RATIO_TANGENTIAL``), other G2/G3 arcs
      ``A sqrt(1 - (v_m^2 / (R A))^2)`` when the axes cap their speed ``v_m`` below
      ``sqrt(0.866 A R)`` (:func:`arc_tangential_ratio`); lines the full ``A`` along their
      direction (``min_i A_i / |d_i|``);
    * *look-ahead depth* ``D`` (``ARC_BLEND_OPTIMIZATION_DEPTH``, default 50, the ``depth``
      key): the speed at the end of a segment allows a stop within the next ``D`` segments,
      each at its own tangential acceleration, and within half of the one after them
      (:func:`lookahead_end_speed2`; ``tpRunOptimization``). The last segment of a run keeps
      its parabolic term condition (half acceleration) and gives its predecessor
      ``sqrt(a L)``;
    * *block rate*: ``v <= L / (1.02 T)`` (``TP_MIN_SEGMENT_CYCLES``);
    * G5 cubic splines are executed as arcs (the interpreter's biarc conversion): a NURBS
      element is scheduled with the arc rules (``A / 2`` tangential, ``0.866 A`` normal).

``junction``: grbl / Marlin junction deviation
    The first model of this project: pointwise limits, the jerk filter along the path, and G01
    corners by the virtual-arc junction speed ``sqrt(a delta_j sin(theta/2) / (1 -
    sin(theta/2)))`` (:func:`nurbspost.core.feed.junction_speed`): the velocity direction
    jumps at each vertex, so the axis acceleration and jerk spike there (shown, not hidden:
    ``within_limits`` is false on most G01 programs).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .feed import FeedProfile, curve_profile, polyline_profile
from .machine import CONTROLLERS, Machine
from .path import Arc, Line
from .controller_lcnc import (_linuxcnc_profile, arc_tangential_ratio, linuxcnc_blend,
                              lookahead_end_speed2, naive_cam_merge)
from .controller_rotary import _rotary_limit_arrays, rotary_schedule_limits

__all__ = ["CONTROLLERS", "schedule_run", "naive_cam_merge", "linuxcnc_blend", "limit_check",
           "lookahead_end_speed2", "arc_tangential_ratio", "JERK_BOUND"]

JERK_BOUND = {"jerk": 2.0, "junction": 2.0, "linuxcnc": math.inf}
"""The jerk guarantee of each model, in units of the machine's jerk limit (``within_limits``
checks the axis jerk against ``bound * J_i``; LinuxCNC 2.9 does not limit jerk at all)."""

JERK_NORMAL_RATIO = math.sqrt(1 - 0.25)
"""``jerk``: normal acceleration within 0.866 A so that curves keep at least A / 2 tangential
(total within A; ``combined_accel`` of :func:`nurbspost.core.feed.schedule_feed`)."""


def schedule_run(elements, feeds, machine: Machine, controller: str, *, tol: float,
                 ds: float = 0.01, jerk: str = "fir", depth: int = 50,
                 model_override: str | None = None, rotary=None) -> FeedProfile:
    """Feed profile of one cutting run (``elements`` Line / Arc / NurbsCurve, ``feeds`` mm/min
    per element) under ``controller`` (see the module docstring); ``tol`` is the junction
    deviation / G64 tolerance, mm. ``model_override="exact-stop"`` stops at every join.
    ``rotary`` (``(slope_max, slope_in, slope_out)``, (n, 3) deg/mm per element, see
    :func:`rotary_schedule_limits`) makes ``jerk`` and ``junction`` respect the machine's
    rotary velocity and acceleration limits (and, under ``jerk``, the rotary jerk at joins);
    ``linuxcnc`` the rotary velocity (its interpreter limits each line by all its axes,
    ``getStraightVelocity``; the rotary acceleration and LinuxCNC's rules for blending moves
    with rotary motion are not modelled)."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    n_in = len(elements)
    elements, feeds = _resolve_dialect(list(elements), list(np.asarray(feeds, float)), controller)
    feeds = np.asarray(feeds, float)
    if rotary is not None and len(elements) != n_in:
        rotary = None  # a G5 expanded into biarcs: no rotary words on an XY-only dialect
    only_lines = all(type(e) is Line for e in elements)
    if controller in ("jerk", "junction"):
        model = model_override or ("fir" if controller == "jerk" else "junction")
        kw = dict(junction_deviation=tol, model=model, ds=ds, jerk=jerk)
        m = machine
        if controller == "jerk":
            kw["combined_accel"] = True
            if machine.normal_acceleration is None:
                m = dataclasses.replace(machine, normal_acceleration=JERK_NORMAL_RATIO
                                        * float(min(machine.acceleration)))
        rot_info = None
        if rotary is not None:
            from .feed_schedule import _jerk_time

            Tj = _jerk_time(jerk, m)[0] if model == "fir" else 0.0
            lens = [float(e.length()) for e in elements]
            feeds, a_rot, caps = rotary_schedule_limits(lens, rotary, m, Tj, feeds)
            if np.any(np.isfinite(a_rot)):
                kw["accel"] = np.minimum(a_rot, m.a_tangential)
            if caps is not None and caps[0].size:
                kw["point_caps"] = caps
            rot_info = {"rotary_limited": True}

        def run(**extra):
            if only_lines:
                pts = np.vstack([elements[0].start[:3]] + [e.end[:3] for e in elements])
                return polyline_profile(pts, feeds, m, **kw, **extra)
            return curve_profile(elements, feeds, m, curvature_rate=(controller == "jerk"), **kw,
                                 **extra)

        p = run()
        p.info["corner_strategy"] = "crawl"
        if model == "fir" and _has_slow_corners(p, m):
            # the other corner strategy: an exact stop at every slow corner; a controller
            # plans whichever is faster (here chosen per cutting run)
            q = run(stop_slow=True)
            if q.cycle_time < p.cycle_time:
                p = q
                p.info["corner_strategy"] = "stop"
        p.info["controller"] = controller
        if rot_info:
            p.info.update(rot_info)
        return p
    if rotary is not None:  # the velocity only (rotary blending rules are not modelled)
        V, _, _ = _rotary_limit_arrays(machine)
        smax = np.abs(np.asarray(rotary[0], float))
        with np.errstate(divide="ignore", invalid="ignore"):
            feeds = np.minimum(feeds, 60.0 * (1.0 - 1e-9)
                               * np.min(np.where(smax > 0, V / smax, np.inf), axis=1))
    return _linuxcnc_profile(elements, feeds, machine, tol=tol, ds=ds, depth=depth,
                             model_override=model_override)


def _has_slow_corners(p, machine):
    """Whether a ``fir`` profile has a corner capped in (0, A_t Tj / 2) (crawled through)."""
    from .feed import Limit

    if not (p.info.get("events") or {}).get("corners", [[]])[0].__len__():
        return False
    v_stop = 0.5 * machine.a_tangential * p.jerk_time
    j = (p.cap_kind == Limit.JUNCTION) & (p.vcap > 0)
    return bool(np.any(p.vcap[j] < v_stop))


def _resolve_dialect(elements, feeds, controller):
    """LinuxCNC G5 / G5.2 elements (``nurbspost.core.lcnc.ExecutedPath``): under ``linuxcnc``
    the lines and biarcs LinuxCNC 2.9 plans for them, under the other controllers the NURBS
    curve they command."""
    out, fo = [], []
    for e, f in zip(elements, feeds):
        if hasattr(e, "curve") and hasattr(e, "centers") and hasattr(e, "line"):
            if controller != "linuxcnc":
                out.append(e.curve)
                fo.append(f)
                continue
            P = np.asarray(e.points, float)
            for i in range(len(P) - 1):
                a, b = P[i], P[i + 1]
                if np.linalg.norm(b - a) <= 1e-12:
                    continue
                if bool(e.line[i]):
                    out.append(Line(a, b))
                else:
                    c = np.array([e.centers[i][0], e.centers[i][1], a[2]])
                    out.append(Arc(a, b, c, "G17", not bool(e.ccw[i])))
                fo.append(f)
        else:
            out.append(e)
            fo.append(f)
    return out, fo


def limit_check(kin: dict, machine: Machine, controller: str) -> dict:
    """Largest axis acceleration and jerk of a schedule against the machine's limits.

    ``kin`` has ``amax`` and ``jmax`` (3,) (from :func:`nurbspost.core.feed.axis_kinematics`,
    combined over runs). Acceleration is checked against ``A_i``, jerk against
    ``JERK_BOUND[controller] * J_i`` (the model's guarantee); both with a 0.1 % allowance for
    the finite differences. Returns ``within_limits``, the ratios and the worst excess
    (``{"quantity", "axis", "value", "limit", "ratio"}``, ratio = value / machine limit).
    """
    A, J = machine.A, machine.J
    amax = np.asarray(kin["amax"], float)
    jmax = np.asarray(kin["jmax"], float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ra = np.where(np.isfinite(A), amax / A, 0.0)
        rj = np.where(np.isfinite(J), jmax / J, 0.0)
    bound = JERK_BOUND[controller]
    ia, ij = int(np.argmax(ra)), int(np.argmax(rj))
    acc_ok = bool(ra[ia] <= 1.001)
    jerk_ok = bool(rj[ij] <= bound * 1.001)
    axes = ("X", "Y", "Z")
    worst_a = {"quantity": "acceleration", "axis": axes[ia], "value": float(amax[ia]),
               "limit": float(A[ia]), "ratio": float(ra[ia])}
    worst_j = {"quantity": "jerk", "axis": axes[ij], "value": float(jmax[ij]),
               "limit": float(J[ij]), "ratio": float(rj[ij])}
    worst = worst_a if ra[ia] >= rj[ij] / (bound if math.isfinite(bound) else math.inf) else worst_j
    return {
        "within_limits": acc_ok and jerk_ok,
        "max_axis_accel_mm_s2": float(amax.max()),
        "max_axis_jerk_mm_s3": float(jmax.max()),
        "accel_ratio": float(ra[ia]),
        "jerk_ratio": float(rj[ij]),
        "jerk_bound": bound,
        "worst_excess": worst,
    }
