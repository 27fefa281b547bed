"""Rotary-axis limits for the controller models: rotary joins and the rotary caps of the
jerk/junction schedules.

Part of the controller models of :mod:`.controller`."""

from __future__ import annotations


import numpy as np

from .machine import Machine


ROTARY_AXES = "ABC"
ROTARY_SPEED_CHANGE_SHARE = 0.5
"""Share of a rotary axis' acceleration given to the tip's speed changes (``a_t |dq/ds|``);
the rest is the joins' (the rate steps ``v dslope`` spread by the filter). The two add on the
axis, so a fixed split keeps their sum within ``A``: simpler than the tip's shared budget
(:func:`nurbspost.core.feed.corner_blend_accel`), and conservative where no join is near."""


def _rotary_limit_arrays(machine: Machine):
    """``(V, A, J)`` (3,) of the rotary axes A, B, C (deg/s, deg/s^2, deg/s^3; inf: no limit)."""
    out = np.full((3, 3), np.inf)
    for j, ax in enumerate(ROTARY_AXES):
        lim = machine.rotary_limits(ax)
        if lim is not None:
            out[:, j] = lim
    return out[0], out[1], out[2]


def rotary_join_speed(s_join, dslope, A, J, Tj, v_max):
    """Speed at the joins of a run where the rotary rate per mm ``dq/ds`` steps by ``dslope``
    (n, 3) deg/mm, under the ``jerk`` controller: the rotary rate steps by ``v dslope``, which
    the FIR filter spreads over ``Tj`` (triangle kernel, as a corner's axis-velocity step), so
    its acceleration ``v |dslope_i| / Tj`` and jerk ``v |dslope_i| / Tj^2`` stay within the
    axis' ``A_i`` and ``J_i``, the steps of the joins within ``v Tj`` superposed (triangle
    weights; on a polyline of a smooth rotary motion this tends to ``v^2 |d^2q/ds^2| <= A``).
    ``v_max`` (n,) caps the search. Returns (n,) mm/s (inf where nothing steps)."""
    from .feed_corners import _window_sums

    s_join = np.asarray(s_join, float)
    w = np.abs(np.asarray(dslope, float))
    n = s_join.size
    if n == 0 or Tj <= 0:
        return np.full(n, np.inf)
    lim_a = A * Tj
    lim_j = J * Tj * Tj
    with np.errstate(divide="ignore", invalid="ignore"):
        iso = np.min(np.where(w > 0, np.minimum(lim_a, lim_j) / w, np.inf), axis=1)
    hi = np.minimum(iso, np.asarray(v_max, float))
    fin = np.isfinite(hi) & (hi > 0)
    if not np.any(fin):
        return np.where(np.any(w > 0, axis=1), hi, np.inf)

    def bound(v):
        _, tri = _window_sums(s_join, w, np.maximum(np.where(fin, v * Tj, 0.0), 1e-300))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.min(np.where(tri > 0, np.minimum(lim_a, lim_j) / tri, np.inf), axis=1)

    lo = np.where(fin, np.minimum(hi, bound(hi)), 0.0)
    ok = bound(hi) >= hi
    lo = np.where(ok, hi, lo)
    for _ in range(24):
        mid = np.sqrt(np.maximum(lo, 1e-12) * np.maximum(hi, 1e-12))
        good = bound(mid) >= mid
        lo = np.where(good & ~ok, np.maximum(lo, mid), lo)
        hi = np.where(~good & ~ok, mid, hi)
    out = np.where(fin, lo, np.inf)
    return np.where(np.any(w > 0, axis=1), out, np.inf)


def rotary_schedule_limits(lengths, rotary, machine: Machine, Tj: float, feeds):
    """What the rotary axes' limits impose on the tip schedule of one run.

    ``rotary = (slope_max, slope_in, slope_out)``, each (n, 3) deg/mm: per element the largest
    ``|dq/ds|`` of each rotary axis and its value at the element's start and end (a G01 block:
    the constant ``(q_end - q_start) / L``). Returns ``(feeds, accel, point_caps)``:

    * the feed per element within the rotary velocities, ``v |dq/ds| <= V_i``;
    * the tangential acceleration per element within theirs, ``a_t |dq/ds| <= A_i / 2`` (the
      rotary acceleration of a speed change; inf where no axis turns);
    * under a jerk filter (``Tj > 0``) the join caps of :func:`rotary_join_speed` at the
      elements' ends (``(s, v)``) with the other half ``A_i / 2`` (the two add on the axis:
      :data:`ROTARY_SPEED_CHANGE_SHARE`), else None; and under the filter the speed changes'
      rotary jerk ``a_t |dq/ds| / Tj`` within ``J_i`` (``a_t <= J_i Tj / |dq/ds|``; the FIR
      guarantee of up to twice that on short moves holds here as for the tip).

    Within a curve element the variation of ``dq/ds`` is not modelled (its largest value caps
    the element); G01 programs, whose rotary rate steps only at block ends, are modelled
    exactly this way.
    """
    V, A, J = _rotary_limit_arrays(machine)
    smax, s_in, s_out = (np.abs(np.asarray(x, float)) if k == 0 else np.asarray(x, float)
                         for k, x in enumerate(rotary))
    with np.errstate(divide="ignore", invalid="ignore"):
        v_cap = np.min(np.where(smax > 0, V / smax, np.inf), axis=1)
        a_cap = np.min(np.where(smax > 0, ROTARY_SPEED_CHANGE_SHARE * A / smax, np.inf), axis=1)
    # (1 - 1e-9): mm/min -> mm/s and back must not round the rotary rate above V
    feeds = np.minimum(np.asarray(feeds, float), 60.0 * v_cap * (1.0 - 1e-9))
    if Tj > 0:
        # the filter ramps a speed change's acceleration over Tj, so the rotary jerk of the
        # change is a_t |dq/ds| / Tj: within J_i for a_t <= J_i Tj / |dq/ds|
        with np.errstate(divide="ignore", invalid="ignore"):
            a_cap = np.minimum(a_cap, np.min(np.where(smax > 0, J * Tj / smax, np.inf), axis=1))
    caps = None
    if Tj > 0 and len(lengths) > 1 and np.any(np.isfinite(A) | np.isfinite(J)):
        ends = np.cumsum(np.asarray(lengths, float))[:-1]
        d = s_in[1:] - s_out[:-1]
        vmax = np.minimum(feeds[:-1], feeds[1:]) / 60.0
        v = rotary_join_speed(ends, d, (1.0 - ROTARY_SPEED_CHANGE_SHARE) * A, J, Tj, vmax)
        keep = np.isfinite(v)
        caps = (ends[keep], v[keep])
    return feeds, a_cap, caps
