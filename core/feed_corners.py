"""FIR corner smoothing: the ``jerk`` controller's speed at G01 corners and curvature jumps.

Part of the feed model of :mod:`.feed` (see its docstring for the model)."""

from __future__ import annotations


import numpy as np

from .machine import Machine


# ----------------------------------------------------------------------------------------------
# FIR corner smoothing (the ``jerk`` controller's G01 corners)
# ----------------------------------------------------------------------------------------------
def _window_sums(s, w, W):
    """For each i: ``sum_j w_j`` and ``sum_j w_j (1 - |s_j - s_i| / W_i)`` over
    ``|s_j - s_i| < W_i`` (``s`` non-decreasing, ``w`` (n, k) >= 0, ``W`` (n,) > 0), by prefix sums."""
    n = s.size
    P0 = np.vstack([np.zeros((1, w.shape[1])), np.cumsum(w, axis=0)])
    P1 = np.vstack([np.zeros((1, w.shape[1])), np.cumsum(w * s[:, None], axis=0)])
    lo = np.searchsorted(s, s - W, side="right")
    hi = np.searchsorted(s, s + W, side="left")
    mid = np.arange(n) + 1  # [lo, i] left incl. i, (i, hi) right
    sw = P0[hi] - P0[lo]
    left = s[:, None] * (P0[mid] - P0[lo]) - (P1[mid] - P1[lo])
    right = (P1[hi] - P1[mid]) - s[:, None] * (P0[hi] - P0[mid])
    with np.errstate(invalid="ignore", divide="ignore"):
        tri = sw - (left + right) / W[:, None]
    return sw, np.maximum(tri, 0.0)


def triangle_sum(x, centre, half_width, height):
    """``sum_j height_j (1 - |x - centre_j| / half_width_j)+`` at every ``x`` (vectorised).

    Each triangle is three ramps, ``(h/w) [(x - c + w)+ - 2 (x - c)+ + (x - c - w)+]``; a sum of
    ramps ``sum_k a_k (x - b_k)+`` is ``A(x) x - B(x)`` with ``A, B`` the prefix sums of ``a_k``
    and ``a_k b_k`` over the breakpoints ``b_k <= x``: cost ``O((m + n) log n)``. Triangles
    with ``half_width <= 0`` or ``height == 0`` add nothing.
    """
    x = np.asarray(x, dtype=float)
    c = np.asarray(centre, dtype=float).ravel()
    w = np.asarray(half_width, dtype=float).ravel()
    h = np.asarray(height, dtype=float).ravel()
    ok = (w > 0) & (h != 0) & np.isfinite(w) & np.isfinite(h)
    if not np.any(ok):
        return np.zeros(x.shape)
    c, w, h = c[ok], w[ok], h[ok]
    slope = h / w
    b = np.concatenate([c - w, c, c + w])
    a = np.concatenate([slope, -2.0 * slope, slope])
    order = np.argsort(b, kind="stable")
    b, a = b[order], a[order]
    A = np.concatenate([[0.0], np.cumsum(a)])
    B = np.concatenate([[0.0], np.cumsum(a * b)])
    k = np.searchsorted(b, x, side="right")
    return np.maximum(A[k] * x - B[k], 0.0)


def corner_blend_accel(s, s_corner, dd, v_c, Tb):
    """Upper bound of the ``jerk`` controller's corner-blend acceleration along the path.

    A corner at ``s_corner`` crossed at speed ``v <= v_c`` has the axis-velocity step
    ``v dd`` passed through the triangle kernel of half-width ``Tb`` (:func:`fir_corner_speed`):
    its acceleration ``v |dd| (1 - |tau| / Tb) / Tb`` at ``tau = (s - s_corner) / v`` is at most
    ``v_c |dd| / Tb (1 - |s - s_corner| / (v_c Tb))+`` (larger ``v``, wider and higher). The
    blends of neighbouring corners add up (their vector sum is at most the sum of these
    magnitudes; on a polyline of a circle of radius ``R`` the sum tends to ``v_c^2 / R``, the
    curve's own centripetal acceleration). Returns ``(a, r)`` on ``s``: ``a`` the bound, mm/s^2,
    and ``r`` the same sum divided by ``v_c`` (the ``a_n / v`` of the normal-jerk term), 1/s.
    Exact stops (``v_c = 0``) blend nothing.
    """
    s_corner = np.asarray(s_corner, dtype=float)
    nd = np.linalg.norm(np.asarray(dd, dtype=float), axis=-1)
    v_c = np.asarray(v_c, dtype=float)
    Tb = np.asarray(Tb, dtype=float)
    fin = np.isfinite(v_c) & (v_c > 0) & (Tb > 0)
    w = np.where(fin, v_c * Tb, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        hr = np.where(fin, nd / np.where(Tb > 0, Tb, 1.0), 0.0)
    r = triangle_sum(s, s_corner, w, hr)
    a = triangle_sum(s, s_corner, w, np.where(fin, v_c, 0.0) * hr)
    return a, r


def fir_corner_speed(d_in, d_out, deviation, machine: Machine, Tj: float, s=None,
                     stop_slow: bool = False, return_time: bool = False):
    """Corner speeds of the ``jerk`` controller: FIR corner smoothing (vectorised).

    Model (kinematic corner smoothing by FIR filtering, Tajima & Sencer, *Kinematic corner
    smoothing for high speed machine tools*, Int. J. Machine Tools & Manufacture 108 (2016)
    27-43): the tool crosses a G01 vertex at constant speed ``v`` (the scheduler holds the
    speed over the filter window, ``hold=`` of :func:`schedule_feed`), and the axis-velocity
    step ``dv = v (d_out - d_in)`` is passed through the controller's two FIR stages, the
    acceleration stage and the jerk filter, both of length ``Tj`` (the jerk filter time,
    ``A_t / J_t`` rounded up to whole periods). Their kernel is the triangle of half-width
    ``Tj``, ``k(tau) = (Tj - |tau|) / Tj^2``, so across the corner (``u = |tau| / Tj <= 1``)

    * axis velocity ``v d_in + dv K(tau)`` (``K`` the kernel's integral, 0 -> 1 over ``2 Tj``),
    * axis acceleration ``dv k(tau)``: peak ``v |d_out,i - d_in,i| / Tj``,
    * axis jerk ``dv k'(tau) = +-dv / Tj^2``: peak ``v |d_out,i - d_in,i| / Tj^2``,
    * position ``corner + v tau m + (dv / 2) g(tau)``, ``g = Tj (1 - u)^3 / 3``: the corner is
      rounded by ``(v |d_out - d_in| / 2) Tj / 3 = v Tj sin(phi / 2) / 3`` (``phi`` the deflection;
      ``|d_out - d_in| = 2 sin(phi/2)``). A single FIR stage (box kernel) gives
      ``v Tj sin(phi/2) / 4`` but an unbounded jerk; the second stage is what bounds it.

    The corner speed is the largest ``v`` for which the rounding stays within ``deviation`` and
    every axis within its acceleration and jerk limits::

        v_c = min( 3 deviation / (Tj sin(phi/2)),  min_i A_i Tj / |dd_i|,  a_n Tj / |dd|,
                   min_i J_i Tj^2 / |dd_i| )

    (``dd = d_out - d_in``), where ``Tj`` is the blend time ``Tb`` of the corner: at least the
    filter time ``Tj``, longer where that is faster (a controller may spread a corner over a
    longer blend, Tajima & Sencer choose the filter times per corner): the best ``Tb`` alone is
    where the rounding bound ``6 deviation / (Tb |dd|)`` meets the acceleration bound (``v =
    sqrt(6 deviation A_i / (|dd| |dd_i|))``) or the jerk bound (``v = (36 deviation^2 J_i /
    (|dd|^2 |dd_i|))^(1/3)``), ``Tb = max(Tj, 6 deviation / (v |dd|))``; so a stiffer machine
    (larger ``J``, shorter ``Tj``) never takes corners slower. ``A_i`` here is the axis limit scaled by
    the machine's normal-acceleration share (``a_normal / min_i A_i``, at most 1): a corner
    blend is a normal acceleration and gets the same budget as the curvature limit of curves:
    per axis, and as a vector, ``v |dd| / Tb <= a_n`` (a curve's ``v^2 kappa <= a_n`` bounds the
    vector too; a 90 degree corner's blend is ``sqrt(2)`` times its per-axis figure). The
    blends also share the acceleration budget with the speed changes near them, as a curve's
    centripetal acceleration does (:func:`corner_blend_accel`, ``blend_accel`` of
    :func:`schedule_feed`).
    ``return_time=True`` returns
    ``(v_c, Tb)``. With ``s`` (arc length of each corner) the blends of neighbouring
    corners closer than ``v Tj`` are superposed (the model is linear): with the triangle
    weights ``w_j = (1 - |s_j - s_c| / (v_c Tj))+`` (an upper bound of both ``k`` and ``g``
    for neighbours met ``|s_j - s_c| / v`` earlier or later; exact for the acceleration, twice
    the cubic ``g`` weight on average for the rounding), ``v_c`` is the largest speed with
    ``v_c <= min_i A_i Tj / sum_j w_j |dd_j,i|`` and ``v_c <= 6 deviation / (Tj sum_j w_j
    |dd_j|)`` (bisection; the sums grow with the window ``v_c Tj``). On a polyline of a circle
    of radius ``R`` this tends to ``v^2 / R <= A`` and ``v <= sqrt(6 R deviation) / Tj``
    (the continuum rounding of the filter, ``v^2 Tj^2 / (12 R)``, allows ``sqrt(2)`` more).
    With ``s``, a corner slower than ``v_stop = A_t Tj / 2`` with no other corner within
    ``2 v_stop Tj`` is taken as an exact stop (``v_c = 0``): the scheduler crosses a slow corner
    at ``v_c`` over the whole filter window (about ``2 Tj``), which costs more than a stop's
    dwell ``Tj + T``; dense slow corners (a polyline of a curve) are crawled through, unless
    ``stop_slow``: then every corner slower than ``v_stop`` is an exact stop (the other
    strategy, which :func:`nurbspost.core.controller.schedule_run` tries per cutting run).
    Returns ``v_c`` (mm/s; ``inf`` straight on, 0 for a reversal).
    """
    d_in = np.asarray(d_in, dtype=float)
    d_out = np.asarray(d_out, dtype=float)
    if Tj <= 0:
        raise ValueError("FIR corner smoothing needs a jerk filter (Tj > 0)")
    dd = np.abs(d_out - d_in)
    nd = np.linalg.norm(d_out - d_in, axis=-1)
    # the corner's blend is a normal acceleration: it gets the same budget as curves
    # (a_normal, as a share of the weakest axis)
    A = machine.A * min(1.0, machine.a_normal / float(np.min(machine.A)))
    a_n = float(machine.a_normal)
    J = machine.J
    dev = float(deviation)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # the best blend time for this corner alone: rounding 6 dev / (Tb nd) meets the
        # acceleration A Tb / |dd_i| or the jerk J Tb^2 / |dd_i| bound
        v_ra = np.min(np.where(dd > 0, np.sqrt(6.0 * dev * A / (nd[..., None] * dd)), np.inf), axis=-1)
        # the blend's acceleration vector v dd / Tb within a_normal as a whole (a curve's
        # normal acceleration is bounded as a vector, sqrt(a_normal / kappa))
        v_ra = np.minimum(v_ra, np.where(nd > 0, np.sqrt(6.0 * dev * a_n) / nd, np.inf))
        v_rj = np.min(np.where(dd > 0, np.cbrt(36.0 * dev * dev * J / (nd[..., None] ** 2 * dd)),
                               np.inf), axis=-1)
        v_star = np.minimum(v_ra, v_rj)
        T_star = np.where((nd > 0) & np.isfinite(v_star), 6.0 * dev / (v_star * nd), Tj)
    Tb = np.maximum(T_star, Tj)  # the filter spreads every corner over at least Tj
    with np.errstate(divide="ignore", invalid="ignore"):
        v_round = np.where(nd > 0, 6.0 * dev / (Tb * nd), np.inf)
        v_acc = np.min(np.where(dd > 0, A * Tb[..., None] / dd, np.inf), axis=-1)
        v_acc = np.minimum(v_acc, np.where(nd > 0, a_n * Tb / nd, np.inf))
        v_jerk = np.min(np.where(dd > 0, J * (Tb * Tb)[..., None] / dd, np.inf), axis=-1)
    v = np.minimum(v_round, np.minimum(v_acc, v_jerk))
    if s is not None:
        s = np.asarray(s, dtype=float)
        fin = np.isfinite(v) & (v > 0)
        w = np.c_[dd, nd]

        def bound(vv):
            _, tri = _window_sums(s, w, np.maximum(np.where(fin, vv * Tb, 0.0), 1e-300))
            with np.errstate(divide="ignore", invalid="ignore"):
                va = np.min(np.where(tri[:, :3] > 0, A * Tb[:, None] / tri[:, :3], np.inf), axis=-1)
                va = np.minimum(va, np.where(tri[:, 3] > 0, a_n * Tb / tri[:, 3], np.inf))
                vr = np.where(tri[:, 3] > 0, 6.0 * dev / (Tb * tri[:, 3]), np.inf)
            return np.minimum(va, vr)

        # largest v <= v_isolated with bound(v) >= v (bound decreases as the window grows):
        # bisection on a log scale, keeping the low end valid
        hi = np.where(fin, v, 0.0)
        ok_hi = bound(hi) >= hi
        lo = np.where(ok_hi, hi, np.minimum(hi, bound(hi)))  # bound(v0) <= v0 is valid
        for _ in range(24):
            mid = np.sqrt(np.maximum(lo, 1e-12) * np.maximum(hi, 1e-12))
            good = bound(mid) >= mid
            lo = np.where(good & ~ok_hi, np.maximum(lo, mid), lo)
            hi = np.where(~good & ~ok_hi, mid, hi)
        v = np.where(fin, lo, v)
        # an isolated slow corner is cheaper as an exact stop: crossing the filter window at
        # v_c costs about 2 Tj, a stop's dwell Tj + T plus short ramps
        v_stop = 0.5 * machine.a_tangential * Tj
        gap = 2.0 * v_stop * Tj
        has = nd > 1e-12
        sc = s[has]
        prev_gap = np.full(s.size, np.inf)
        next_gap = np.full(s.size, np.inf)
        if sc.size > 1:
            g = np.diff(sc)
            pg = np.concatenate([[np.inf], g])
            ng = np.concatenate([g, [np.inf]])
            prev_gap[has], next_gap[has] = pg, ng
        isolated = ((prev_gap > gap) & (next_gap > gap)) | bool(stop_slow)
        v = np.where(fin & isolated & (v < v_stop), 0.0, v)
    cos_t = np.einsum("...i,...i->...", d_in, d_out)
    v = np.where(cos_t < -0.999999, 0.0, v)
    return (v, Tb) if return_time else v


def curvature_jump_speed(dK, machine: Machine, Tj: float):
    """Speed at a tangent join where the curvature vector jumps by ``dK`` (1/mm, (n, 3)):
    the axis-acceleration step ``v^2 dK`` is spread over the jerk filter time ``Tj``, so the
    axis jerk ``v^2 |dK_i| / Tj`` stays within ``J_i``: ``v <= min_i sqrt(J_i Tj / |dK_i|)``."""
    dK = np.abs(np.asarray(dK, dtype=float))
    if Tj <= 0:
        return np.full(dK.shape[:-1], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.min(np.where(dK > 0, np.sqrt(machine.J * Tj / dK), np.inf), axis=-1)
