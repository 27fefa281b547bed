"""Curvature-smoothing preset points (paper section 1.2).

The curvature of a polyline is estimated by the circle through each point and its two
neighbours. Where that radius is below the smallest radius the machine can run at the wanted
feed, ``R_c``, the middle point is moved toward the circle's centre ``O`` by at most the
allowed radial error ``xi_p``: this lowers the point's height above the chord of its neighbours
and so enlarges the circle. Moved points are the *curvature-smoothing preset points*; the fitter
must interpolate them exactly (paper section 1.3.3), so their shift is the whole fitting error
there.

Geometry of one step
--------------------
Work in the frame of the chord ``P_{i-1} P_{i+1}`` (length ``c``, midpoint ``M``): ``x`` along
the chord, ``h > 0`` the height of ``P_i`` above it. The centre of the three-point circle lies at
signed distance ``k = (c^2/4 - x^2 - h^2) / (2 h)`` beyond the chord, ``R = sqrt(c^2/4 + k^2)``.
When ``k > 0`` (turning angle below 90 degrees, ``P_i`` on the minor arc) moving ``P_i`` toward
``O`` lowers its height and increases ``R`` monotonically until the chord is reached. The target
locus, the points whose circle with the two neighbours has radius exactly ``R_c``, is the minor
arc of the circle of radius ``R_c`` through ``P_{i-1}, P_{i+1}`` (centre ``O_c`` at
``k_c = sqrt(R_c^2 - c^2/4)`` beyond the chord). The ray from ``P_i`` toward ``O`` leaves the
target disc's outside (``R < R_c``) and crosses the chord inside the chord segment, so it meets
that arc at a unique first distance::

    t* = q / (|b| + sqrt(b^2 - q)),  q = 2 h (k_c - k),  |b| = (x^2 + (k + h)(h + k_c)) / R

(the cancellation-free root of ``|P_i + t n - O_c|^2 = R_c^2``). The shift is
``d_p = min(xi_p, t*)``. For a point midway between its neighbours ``t*`` equals the sagitta
difference ``s(R) - s(R_c)``, ``s(R) = R - sqrt(R^2 - c^2/4)``, which is the brief's formula;
off the middle the sagitta difference is only a first-order estimate and may under-shoot
``R_c``, while ``t*`` reaches it exactly (up to rounding) whenever ``t* <= xi_p``. Note
``R >= c/2`` for any three points, so ``R < R_c`` implies ``R_c > c/2`` and ``k_c`` is real.

Points with a turning angle of 90 degrees or more (``k <= 0``, on the major arc) are left alone:
moving them toward ``O`` first *decreases* the radius, and they are corners that
:func:`nurbspost.core.segment.split_regions` cuts anyway.

Order. As in the paper the points are treated once, in path order, each with its already
adjusted predecessor and its not yet adjusted successor; a point's final radius can therefore
still change a little when its successor moves later. Apply it per segment region; the first and
last point of the array never move.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from .vertices import _as_points, _check_distinct, _cross_norm, _positive

__all__ = [
    "DEFAULT_NORMAL_ACCEL",
    "min_radius_from_feed",
    "preset_points",
    "sagitta",
    "three_point_radius",
]

DEFAULT_NORMAL_ACCEL = 1000.0
"""Default normal (centripetal) acceleration limit, mm/s^2 (about 0.1 g)."""


def three_point_radius(points) -> np.ndarray:
    """Radius of the circle through each interior point and its two neighbours.

    ``R = a b c / (4 area) = |u| |w| |w - u| / (2 |u x w|)`` with ``u = P_{i-1} - P_i``,
    ``w = P_{i+1} - P_i`` (differences taken at the middle point, so large absolute coordinates
    cost no accuracy; ``|u x w|`` via the cross-product norm in 3-D).

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        Chain of ``m >= 2`` points, ndim 2 or 3, without consecutive duplicates.

    Returns
    -------
    ndarray, shape (m,)
        ``inf`` at both ends and at exactly collinear points.

    Examples
    --------
    >>> three_point_radius([[1, 0], [0, 1], [-1, 0], [-2, -1]])
    array([inf,  1., inf, inf])
    """
    if kernels.ENABLED:  # the same floats, one compiled pass (it checks what _as_points does)
        q = points if isinstance(points, np.ndarray) else np.asarray(points, dtype=float)
        if q.dtype == np.float64 and q.ndim == 2 and q.shape[1] in (2, 3) and q.shape[0] >= 2:
            out, first = kernels.three_point_radius(np.ascontiguousarray(q))
            if first < 0:
                return out
    p = _as_points(points)
    d = np.diff(p, axis=0)
    _check_distinct(p, np.linalg.norm(d, axis=1))
    out = np.full(p.shape[0], np.inf)
    if p.shape[0] > 2:
        u, w = -d[:-1], d[1:]
        cr = _cross_norm(u, w)
        num = np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1) * np.linalg.norm(w - u, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):  # collinear: 0/0 -> inf below
            out[1:-1] = np.where(cr > 0, num / (2.0 * cr), np.inf)
    return out


def sagitta(radius, chord):
    """Height ``R - sqrt(R^2 - c^2/4)`` of the minor arc of radius ``R`` over a chord ``c``.

    Evaluated as ``(c^2/4) / (R + sqrt(R^2 - c^2/4))`` (no cancellation for ``R >> c``);
    ``0`` for ``R = inf``.

    Examples
    --------
    >>> float(sagitta(5.0, 8.0))
    2.0
    """
    r = np.asarray(radius, dtype=float)
    c = np.asarray(chord, dtype=float)
    if np.any(c < 0) or np.any(r < c / 2):
        raise ValueError(f"need chord >= 0 and radius >= chord / 2, got radius={radius!r}, chord={chord!r}")
    q = 0.25 * c * c
    with np.errstate(invalid="ignore"):
        s = q / (r + np.sqrt(r * r - q))
    return np.where(np.isinf(r), 0.0, s)


def min_radius_from_feed(feed_mm_min, normal_accel_mm_s2=DEFAULT_NORMAL_ACCEL):
    """Smallest radius ``R_c = v^2 / a_n`` that can be run at a feed without exceeding ``a_n``.

    Parameters
    ----------
    feed_mm_min : float or array_like
        Feed in mm/min (``v = F / 60`` mm/s).
    normal_accel_mm_s2 : float, default 1000
        Allowed normal acceleration in mm/s^2 (1000 mm/s^2 ~ 0.1 g, a conservative figure for
        machining centres).

    Examples
    --------
    >>> float(min_radius_from_feed(6000.0))
    10.0
    """
    f = np.asarray(feed_mm_min, dtype=float)
    if np.any(~(f > 0)) or not np.all(np.isfinite(f)):
        raise ValueError(f"feed_mm_min must be positive and finite, got {feed_mm_min!r}")
    a = _positive(normal_accel_mm_s2, "normal_accel_mm_s2")
    r = (f / 60.0) ** 2 / a
    return float(r) if r.ndim == 0 else r


def preset_points(points, min_radius, max_shift, min_sagitta=0.0, radius=None):
    """Curvature-smoothing preset points: lift three-point radii below ``min_radius``.

    For each interior point in path order (with its already adjusted predecessor): if the
    three-point radius ``R`` is below ``R_c = min_radius`` and the turning angle is below 90
    degrees, move the point toward the circle's centre by ``d_p = min(xi_p, t*)``, where ``t*`` is
    the exact distance along that direction at which the radius becomes ``R_c`` (module notes).

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        One segment region, ``m >= 2`` points, ndim 2 or 3, without consecutive duplicates.
    min_radius : float
        ``R_c`` in mm, e.g. :func:`min_radius_from_feed`.
    max_shift : float
        ``xi_p``, the largest allowed shift of a point (mm, ``>= 0``; ``0`` disables the
        smoothing). Recommended ``tol / 2``: the fitted curve interpolates the preset points, so
        their shift is the fit's error there, and half the tolerance is left for the fit of the
        neighbouring points, which the shifted curve also moves.
    min_sagitta : float, default 0
        Points whose distance ``h`` to the chord of their neighbours is below this are left
        alone: the three-point radius ``R ~ c^2 / (8 h)`` then measures the rounding of the
        coordinates, not the path (relative error ``~ resolution / h``). The fitter passes twice
        the coordinate resolution.
    radius : ndarray, shape (m,), optional
        :func:`three_point_radius` of ``points``, when the caller has it (it is not computed
        again; the caller's computation validated the points).

    Returns
    -------
    adjusted : ndarray, shape (m, ndim)
        New array; unmoved points are bit-identical to the input.
    preset_mask : ndarray of bool, shape (m,)
        True at the moved points.

    Notes
    -----
    Cost: one vectorised radius pass, then a scalar loop over only the points whose radius is
    below ``R_c`` and the successors of moved points (whose radius the move changed).

    Examples
    --------
    The golden triple of the paper's Table 2 (R = 53.984 mm) lifted to R_c = 121.025 mm:

    >>> import numpy as np
    >>> p = np.array([[211.083, 128.179], [211.049, 127.566], [211.008, 126.953]])
    >>> q, mask = preset_points(p, 121.025, 0.0025)
    >>> mask.tolist(), round(float(three_point_radius(q)[1]), 3)
    ([False, True, False], 121.025)
    >>> round(float(np.linalg.norm(q[1] - p[1])) * 1000, 3)  # shift in micrometres
    1.935
    """
    p = _as_points(points)
    rc = _positive(min_radius, "min_radius")
    xi = float(max_shift)
    if not (np.isfinite(xi) and xi >= 0):
        raise ValueError(f"max_shift must be a finite number >= 0, got {max_shift!r}")
    m, ndim = p.shape
    if radius is None:
        radius = three_point_radius(p)  # validates distinct points
    out = p.copy()
    mask = np.zeros(m, dtype=bool)
    if m < 3 or xi == 0.0:
        return out, mask
    cand = np.flatnonzero(radius < rc).tolist()
    if not cand:
        return out, mask
    # plain-float 3-D copy of the touched rows only: fast scalar arithmetic in the loop
    if ndim == 2:
        rows = lambda j: (float(out[j, 0]), float(out[j, 1]), 0.0)  # noqa: E731
    else:
        rows = lambda j: (float(out[j, 0]), float(out[j, 1]), float(out[j, 2]))  # noqa: E731
    rc2 = rc * rc
    sqrt = math.sqrt
    ci, ncand = 0, len(cand)
    i, moved = -1, False
    while True:
        if moved and i + 1 <= m - 2:
            i += 1
        else:
            while ci < ncand and cand[ci] <= i:
                ci += 1
            if ci == ncand:
                break
            i = cand[ci]
        moved = False
        ax, ay, az = rows(i - 1)
        px, py, pz = rows(i)
        bx, by, bz = rows(i + 1)
        ex, ey, ez = bx - ax, by - ay, bz - az
        c = sqrt(ex * ex + ey * ey + ez * ez)
        ex, ey, ez = ex / c, ey / c, ez / c
        rx, ry, rz = px - 0.5 * (ax + bx), py - 0.5 * (ay + by), pz - 0.5 * (az + bz)
        x = rx * ex + ry * ey + rz * ez
        wx, wy, wz = rx - x * ex, ry - x * ey, rz - x * ez
        h = sqrt(wx * wx + wy * wy + wz * wz)
        if h == 0.0 or h < min_sagitta:
            continue  # collinear (R = inf), or a radius made by coordinate rounding
        half = 0.5 * c
        rr = sqrt(rx * rx + ry * ry + rz * rz)
        k = (half - rr) * (half + rr) / (2.0 * h)
        if k <= 0.0:
            continue  # turning angle >= 90 deg: moving toward O would shrink R
        R = sqrt(half * half + k * k)
        if R >= rc:
            continue
        kc = sqrt(rc2 - half * half)
        q = 2.0 * h * (kc - k)
        nb = (x * x + (k + h) * (h + kc)) / R  # |b|
        t = q / (nb + sqrt(max(nb * nb - q, 0.0)))
        d = t if t < xi else xi
        # unit vector toward O: (-x e - (h + k) w/h) / R
        f = d / R
        g = (h + k) / h
        nx, ny, nz = px - f * (x * ex + g * wx), py - f * (x * ey + g * wy), pz - f * (x * ez + g * wz)
        out[i, 0], out[i, 1] = nx, ny
        if ndim == 3:
            out[i, 2] = nz
        mask[i] = True
        moved = True
    return out, mask
