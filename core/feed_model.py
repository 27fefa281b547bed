"""What the feed scheduler works with: what binds the speed (:class:`Limit`), its result
(:class:`FeedProfile`) and the pointwise limits (curvature, jerk, chord error, axes, junctions).

Part of the feed model of :mod:`.feed` (see its docstring for the model)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from .machine import Machine


HOLD_CORNERS = False
"""Stamp every FIR corner before the first pass (constant speed over the filter window)."""

SEGMENT_TIME_FACTOR = 1.02
"""A block must last at least ``1.02 T``: its speed is capped at ``L / (1.02 T)``."""

_RTOL = 1e-3  # a sample "is on" a limit when v >= (1 - _RTOL) * limit
_CHECK_RTOL = 1e-6  # allowed overshoot of the filtered profile over the cap before stamping
_POINT_CAPS = (7, 8, 9)  # Limit.JUNCTION, SEGMENT_TIME, ENDPOINT (defined below)


class Limit(IntEnum):
    """What binds the speed at a sample (``FeedProfile.binding``)."""

    FEED = 0             #: the programmed feed F
    CURVATURE_ACCEL = 1  #: sqrt(A_n / kappa)
    CURVATURE_JERK = 2   #: (J_n / kappa^2)^(1/3)
    CHORD = 3            #: chord error within one period
    AXIS = 4             #: axis velocity limits projected on the tangent
    ACCEL_RAMP = 5       #: below every limit: speeding up or braking (an S-curve with the filter)
    JERK_FILTER = 6      #: held below the limits so that the jerk filter cannot overshoot them
    JUNCTION = 7         #: junction speed (junction-deviation model or exact stop)
    SEGMENT_TIME = 8     #: block shorter than 1.02 periods at this speed
    ENDPOINT = 9         #: rest at the start / end of the path


_STATIC_KINDS = (Limit.FEED, Limit.CURVATURE_ACCEL, Limit.CURVATURE_JERK, Limit.CHORD, Limit.AXIS)


@dataclass(frozen=True, eq=False)
class FeedProfile:
    """Result of :func:`schedule_feed` (arrays on the path grid unless noted).

    Attributes
    ----------
    s : (m,) arc length, mm, non-decreasing; a repeated value marks a corner (two samples with
        the incoming and outgoing tangents).
    v : (m,) scheduled speed, mm/s.
    t : (m,) time at which the tool passes ``s``, s.
    cycle_time : float, s (rest to rest, filter delay included).
    binding : (m,) int8 :class:`Limit` code binding at each sample.
    vlim : (m,) pointwise limit from F, curvature, chord and axes (before the passes), mm/s.
    vlim_kind : (m,) int8 :class:`Limit` of ``vlim``.
    vcap : (m,) ``vlim`` with the junction / segment-time / endpoint caps, mm/s.
    cap_kind : (m,) int8 :class:`Limit` of ``vcap``.
    v_accel : (m,) acceleration-limited profile before jerk handling, mm/s.
    feed : programmed feed, mm/s (the largest, when it varies).
    programmed : (m,) programmed feed at each sample, mm/s.
    kappa : (m,) curvature 1/mm. tangents : (m, 3). points : (m, 3) or None.
    jerk_mode : "none" | "fir" | "fir-strict"; jerk_time : the filter length Tj, s.
    period : sampling period of the time-domain trajectory, s (the machine's T).
    time, s_time, v_time : (N,) the trajectory sampled at ``t = k * period``: arc length and
        speed (the interpolator's output).
    info : dict, diagnostics (stamping iterations, corners, largest v / vcap, ...).
    """

    s: np.ndarray
    v: np.ndarray
    t: np.ndarray
    cycle_time: float
    binding: np.ndarray
    vlim: np.ndarray
    vlim_kind: np.ndarray
    vcap: np.ndarray
    cap_kind: np.ndarray
    v_accel: np.ndarray
    feed: float
    programmed: np.ndarray
    kappa: np.ndarray
    tangents: np.ndarray
    points: np.ndarray | None
    jerk_mode: str
    jerk_time: float
    period: float
    time: np.ndarray
    s_time: np.ndarray
    v_time: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def length(self) -> float:
        return float(self.s[-1] - self.s[0])

    def positions_at(self, s_query) -> np.ndarray:
        """Points on the path at arc lengths ``s_query`` (cubic Hermite on the samples with
        their unit tangents: exact on straight cells, O(ds^4) on curves)."""
        if self.points is None:
            raise ValueError("this profile has no points (pass points= to schedule_feed)")
        return _hermite(self.s, self.points, self.tangents, np.asarray(s_query, dtype=float))


# ----------------------------------------------------------------------------------------------
# pointwise limits
# ----------------------------------------------------------------------------------------------
def _as3(a, name):
    a = np.asarray(a, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"{name} must have shape (m, ndim), got {a.shape}")
    d = a.shape[1]
    if d < 3:
        a = np.hstack([a, np.zeros((a.shape[0], 3 - d))])
    elif d > 3:  # axes beyond X Y Z (rotary) are not part of the path model
        a = a[:, :3]
    return a


def static_limits(kappa, tangents, feed_mm_min, machine: Machine, dkappa=None):
    """Pointwise speed limits (``feed_mm_min`` scalar or per sample). Returns ``(vlim (m,), kind (m,) int8, table (5, m))`` where
    ``table`` rows are the F, curvature-accel, curvature-jerk, chord and axis limits (mm/s)."""
    k = np.abs(np.asarray(kappa, dtype=float))
    tg = _as3(tangents, "tangents")
    m = k.size
    tab = np.empty((5, m))
    tab[0] = np.broadcast_to(np.asarray(feed_mm_min, dtype=float) / 60.0, (m,))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tab[1] = np.where(k > 0, np.sqrt(machine.a_normal / k), np.inf)
        if dkappa is None:
            jk = k * k
        else:
            jk = np.hypot(k * k, np.asarray(dkappa, dtype=float))
        tab[2] = np.where(jk > 0, np.cbrt(machine.j_normal / jk), np.inf)
        d = machine.chord_error
        rho = np.where(k > 0, 1.0 / k, np.inf)
        de = np.minimum(d, rho)
        tab[3] = np.where(k > 0, (2.0 / machine.period) * np.sqrt(np.maximum(2 * rho * de - de * de, 0.0)),
                          np.inf)
        n = np.linalg.norm(tg, axis=1, keepdims=True)
        u = np.abs(np.where(n > 0, tg / n, 0.0))
        tab[4] = np.min(np.where(u > 0, machine.V[None, :] / u, np.inf), axis=1)
    tab[np.isnan(tab)] = np.inf  # NaN from inf/inf -> no limit
    kind = np.argmin(tab, axis=0).astype(np.int8)
    return tab[kind, np.arange(m)], kind, tab


def junction_speed(d_in, d_out, deviation, acceleration):
    """Junction speed of the grbl junction-deviation model (vectorised).

    Parameters
    ----------
    d_in, d_out : (..., 3) unit directions of the incoming and outgoing segments.
    deviation : junction deviation ``delta_j``, mm.
    acceleration : scalar (used as is) or per-axis ``(3,)`` limits, in which case grbl's
        ``limit_value_by_axis_maximum`` is used: ``min_i A_i / |u_i|`` along the unit junction
        vector ``u = (d_out - d_in) / |d_out - d_in|``.

    Returns ``v_j`` (mm/s): ``sqrt(a delta_j sin(theta/2) / (1 - sin(theta/2)))`` with
    ``cos(theta) = -d_in . d_out``; ``inf`` straight on, ``0`` for a reversal (grbl's
    thresholds ``|cos theta| > 0.999999``).
    """
    d_in = np.asarray(d_in, dtype=float)
    d_out = np.asarray(d_out, dtype=float)
    cos_t = -np.einsum("...i,...i->...", d_in, d_out)
    acc = np.asarray(acceleration, dtype=float)
    if acc.ndim == 0:
        a = np.broadcast_to(acc, cos_t.shape)
    else:
        u = d_out - d_in
        un = np.linalg.norm(u, axis=-1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.abs(np.where(un > 0, u / un, 0.0))
            a = np.min(np.where(u > 0, acc / u, np.inf), axis=-1)
    sin_h = np.sqrt(np.clip(0.5 * (1.0 - cos_t), 0.0, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        v2 = a * float(deviation) * sin_h / (1.0 - sin_h)
    v = np.sqrt(np.maximum(v2, 0.0))
    v = np.where(cos_t < -0.999999, np.inf, v)
    v = np.where(cos_t > 0.999999, 0.0, v)
    return v


def _hermite(s, pts, tg, sq):
    m = s.size
    c = np.clip(np.searchsorted(s, sq, side="right") - 1, 0, m - 2)
    h = s[c + 1] - s[c]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(h > 0, (sq - s[c]) / np.where(h > 0, h, 1.0), 0.0)
    x = np.clip(x, 0.0, 1.0)[:, None]
    hh = h[:, None]
    h00 = 2 * x ** 3 - 3 * x ** 2 + 1
    h10 = x ** 3 - 2 * x ** 2 + x
    h01 = -2 * x ** 3 + 3 * x ** 2
    h11 = x ** 3 - x ** 2
    return h00 * pts[c] + h10 * hh * tg[c] + h01 * pts[c + 1] + h11 * hh * tg[c + 1]
