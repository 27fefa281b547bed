"""Feed scheduling along a path: speed limits, look-ahead passes, jerk filter, metrics.

The path is given (or built) as a dense polyline with arc length ``s``, curvature ``kappa``
and unit tangents; the same scheduler serves G01 programs (:func:`polyline_profile`) and
paths of NURBS / lines / arcs (:func:`curve_profile`), so the two are compared under one
model. Units: mm, s, mm/s (programmed feeds are mm/min).

Model
-----
1. **Pointwise limit** ``vlim(s)``: the minimum of

   * the programmed feed ``F``;
   * curvature / acceleration ``sqrt(A_n / kappa)``;
   * curvature / jerk ``(J_n / kappa^2)^(1/3)`` (the centripetal jerk ``v^3 kappa^2`` of
     steady motion on a circle; with ``dkappa`` given, ``(J_n / sqrt(kappa^4 + kappa'^2))^(1/3)``
     also covers the ``v^3 dkappa/ds`` term of a varying curvature);
   * chord error ``(2/T) sqrt(2 rho delta - delta^2)``, ``rho = 1/kappa`` (the chord cut in one
     period ``T`` has sagitta ``delta``; for ``rho < delta`` the chord is capped at the diameter);
   * axis velocity ``min_i V_i / |t_i|``;

   and then point caps from the program structure (:class:`Limit` ``JUNCTION``,
   ``SEGMENT_TIME``, ``ENDPOINT``): the result is ``vcap(s)``.
2. **Acceleration passes** in ``v^2`` space. With ``q = v^2`` the tangential acceleration
   limit is ``|dq/ds| <= 2 a``; the largest such ``q <= vcap^2`` is the inf-convolution
   ``q(s) = min_j (vcap_j^2 + 2 a |s - s_j|)``, computed exactly (for samples on any
   non-decreasing grid) as ``min(fwd, bwd)`` with
   ``fwd = 2 a s + minimum.accumulate(vcap^2 - 2 a s)`` and the mirror image backwards. Between
   samples ``v^2`` is linear in ``s`` (constant acceleration), so times are exact per cell.
3. **Jerk** (``jerk="fir"`` or ``"fir-strict"``): the acceleration-limited motion ``s(t)`` is
   passed through a moving-average (FIR, "linear jerk filter", the "bell-shaped acc/dec after
   interpolation" of CNC controllers) of length ``Tj`` in time, computed exactly from the
   piecewise-quadratic ``s(t)``: ``v_f(t) = (s(t) - s(t - Tj)) / Tj``. The path is unchanged
   (it is a re-timing), ``|a_f| <= a`` and the tangential jerk is ``(a(t) - a(t-Tj)) / Tj``.

   * ``"fir"``: ``Tj = A_t / J_t`` (rounded up to a whole number of periods). An isolated
     speed change becomes exactly the time-optimal 7-phase S-curve when the change is at least
     ``A_t^2 / J_t`` (time ``dv/A + A/J``; smaller changes take ``Tj`` longer than a trapezoid,
     slightly above optimal). The tangential jerk stays within ``J_t`` wherever the
     acceleration-limited profile does not swing by more than ``A_t`` within ``Tj``; it can
     reach **up to 2 J_t** where it does: a speed peak between an acceleration and a braking
     ramp with no cruise of at least ``Tj`` in between (short moves), and stretches that follow
     a fast-varying limit curve (``vlim`` of a curve whose curvature changes quickly).
   * ``"fir-strict"``: ``Tj = 2 A_t / J_t``; the tangential jerk is within ``J_t``
     everywhere, at the price of slower ramps.
   * ``"none"``: the acceleration-limited (trapezoidal) profile; infinite jerk at ramp ends.

   The filter averages speeds over ``Tj`` and so would overshoot ``vcap`` where the limit dips
   (corners, curvature peaks). The scheduler therefore lowers the cap before filtering and
   iterates until no output sample exceeds its own ``vcap`` (checked on every grid sample):

   * a **stamp** at sample ``q`` sets the cap to ``vcap(q)`` on ``[q - vcap(q) Tj, q + vcap(q)
     Tj]``. Then the filter window (duration ``Tj``) around ``q`` covers at most
     ``vcap(q) Tj`` mm, so the filtered speed at ``q`` is ``<= vcap(q)`` exactly and for good.
     Offenders at point caps (junctions, block-time caps) are stamped at once;
   * offenders on smoothly varying limits (curvature) first get the cap around them (same
     radius) scaled down by their overshoot ratio, ``scale_rounds`` times, which keeps the
     shape of the limit and costs less time than flat stamps; remaining offenders are then
     stamped, and after ``max_iter`` stamp rounds every sample is (which is guaranteed).
   * at a zero cap (exact stop, reversal) the motion dwells for ``Tj`` plus one period, so the
     filter output comes to rest there too.

   Hence ``v <= vcap`` holds on the output (``info["max_v_over_cap"]`` reports it).

   **Not guaranteed** (the model's limits): the axis jerk at G01 corners (the junction model
   lets the velocity direction jump, so axis acceleration and jerk spike at the corner; this is
   what the per-axis metrics are for); the normal jerk terms ``3 kappa v a_t`` (speed changing
   on a curve) and, unless ``dkappa`` is given, ``v^3 dkappa/ds`` (curvature changing, unbounded
   at curvature jumps between G1-joined elements); torsion terms of 3-D curves; and the
   combination of tangential and normal acceleration (each is within its own limit).

G01 junctions
-------------
The junction-deviation model of grbl / Marlin (``planner.c``): a virtual arc tangent to both
segments deviates ``delta_j`` from the corner, and its centripetal acceleration is held to the
acceleration limit: ``v_j^2 = a_j delta_j sin(theta/2) / (1 - sin(theta/2))`` with ``theta``
the angle between the *reversed incoming* direction and the outgoing one (grbl's
``junction_cos_theta = -d_in . d_out``): ``theta = 180 deg`` straight on (no limit),
``theta -> 0`` a full reversal (``v_j = 0``). In terms of the deflection ``phi = 180 deg -
theta``, ``sin(theta/2) = cos(phi/2)``. The junction speed is also capped by the neighbours'
cruise limits, and each segment by ``L / (1.02 T)`` (a block lasts at least about one period).
``model="exact-stop"`` instead stops at every junction (G61), the other bound.
``a_j`` is by default the machine's normal acceleration limit, the same one the curvature
limit of curves uses (``junction_accel="normal"``, fair G01-vs-NURBS comparisons); grbl itself
projects the per-axis limits on the junction vector (``junction_accel="axis"``), which allows
up to ``sqrt(2)`` more on a 90 deg corner of equal axes. Curve paths (:func:`curve_profile`)
use the same junction model at corners between elements and the same block-time cap.

Where it lives: :mod:`.feed_model` (limits, the profile), :mod:`.feed_schedule` (passes,
trajectory, jerk filter), :mod:`.feed_corners` (FIR corner speeds), :mod:`.feed_paths`
(G01 programs, element paths), :mod:`.feed_metrics` (metrics); this module is their face.
"""

from __future__ import annotations

from .feed_model import FeedProfile, Limit, junction_speed, static_limits
from .feed_schedule import schedule_feed
from .feed_corners import (corner_blend_accel, curvature_jump_speed,
                           fir_corner_speed, triangle_sum)
from .feed_paths import apply_point_caps, curve_profile, polyline_profile
from .feed_metrics import axis_kinematics, profile_metrics

__all__ = [
    "Limit", "FeedProfile", "static_limits", "junction_speed", "schedule_feed",
    "polyline_profile", "curve_profile", "profile_metrics", "axis_kinematics", "apply_point_caps",
    "corner_blend_accel", "fir_corner_speed", "curvature_jump_speed", "triangle_sum",
]
