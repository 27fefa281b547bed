"""Trajectory feature points of a segment region (paper section 1.3.1).

The initial feature set of a region, from which the fitter builds its knot vector, is: start,
end, curvature-smoothing preset points (:mod:`nurbspost.core.smoothing`), inflection points and
the curvature maxima between inflections.

Inflections (paper eq. 5)
-------------------------
``D12(x, y) = (x2 - x1)(y - y1) + (y1 - y2)(x - x1)`` is the cross product
``(P2 - P1) x (P - P1)``; on four consecutive points ``D12(P3) = u1 x u2`` and
``D23(P4) = u2 x u3`` (``u_j`` the segment vectors), i.e. the signed turn at ``P2`` and at
``P3``. ``P3`` is an inflection when the two signs differ. 3-D chains are tested in their XY, YZ
and ZX projections and the union is taken, as in the paper (so a helix has inflections: those
of its side views); indices of the union one vertex apart (the same inflection seen by two views)
are merged into one by the midpoint rule below.

Noise. Cutter-location coordinates are rounded to a resolution ``delta`` (0.001 mm), which moves
each coordinate by up to ``delta / 2``. The signed turn ``D = u_a x u_b`` at a vertex then changes
by at most ``F = (delta / 2) sqrt(2) (L_a + L_b + c)`` (first order; ``c = |u_a + u_b|``): the
middle point enters with lever ``c``, the outer points with ``L_b`` and ``L_a``. Along nearly
straight stretches the true ``|D| = L_a L_b sin(theta)`` is far below ``F`` and its sign is
meaningless. Only turns with ``|D| > noise_factor * F`` are *significant*; the sign test is applied
to consecutive significant turns, skipping insignificant vertices. Since ``F`` bounds the rounding
error, rounding alone cannot create a sign change between significant turns. ``delta`` is never
taken below ``4 eps max|coordinate|`` (plus ``4 eps L_a L_b`` for the cross product's own
rounding), so even ``resolution=0`` ignores turns that exist only in floating-point roundoff.

Sampling finer than the resolution. The signal-to-noise ratio of a turn is about
``L^2 kappa / (3 delta) ~ 2.8 e / delta`` for chords of sagitta ``e``: CAM output with a chord
error of several resolutions (5-10 um at 1 um) is fine, but a chain sampled so densely that its
chord error is below ``delta`` has no significant turns, and then no inflection is reported (the
safe failure: a missing feature point, never a spurious one).

Reported index. If the two significant turns of opposite sign are at adjacent vertices ``a`` and
``b = a + 1`` the paper's ``P3 = b`` is reported (the curve's zero of curvature lies on segment
``(a, b)``). If insignificant vertices lie between them, the vertex in the middle of the gap is
reported, ``ceil((a + b) / 2)``, which is the same rule and which finds the inflection of a
symmetric S exactly.

Curvature maxima
----------------
The discrete curvature is ``kappa = 1 / three_point_radius`` (0 on straight stretches). The
stretches are the pieces between consecutive inflections and the ends. A *maximum* must be one:
the curvature has to fall off on both sides *inside* its stretch (topographic prominence with the
stretch boundaries as infinitely high walls). When the curvature grows monotonically toward a
boundary -- an ellipse vertex at the chain's start, or a 3-D curvature peak where a projection
has its inflection -- the boundary, already a feature point, stands for it, and no point next to
it is reported (neighbouring feature points make needlessly short knot spans). A maximum is
*significant* when its curvature exceeds the noise bound ``2 F / (L_a L_b c)`` at that vertex
(``F`` as above with the chain's ndim) and its prominence exceeds twice that bound (noise can
raise a peak and lower its valleys by one bound each).

The paper keeps one maximum per stretch: the largest significant one. That misses repeated
same-sign features (the four fillets of a rounded rectangle have no inflection between them), so
by default every significant maximum with prominence at least ``min_prominence`` times its
curvature is kept too (``0.5``: the curvature at least halves on both sides before a higher peak
or a stretch boundary). ``min_prominence=None`` gives the paper's one-per-stretch rule.
"""

from __future__ import annotations

import numpy as np

from . import kernels
from .vertices import _as_points, _check_distinct
from .smoothing import three_point_radius

__all__ = [
    "DEFAULT_RESOLUTION",
    "curvature_maxima",
    "feature_points",
    "inflection_points",
]

DEFAULT_RESOLUTION = 0.001
"""Coordinate resolution of the input (mm): G-code with 3 decimals."""

_PROJECTIONS = ((0, 1), (1, 2), (2, 0))
_EPS = np.finfo(float).eps


def _check_noise(resolution, noise_factor):
    r, f = float(resolution), float(noise_factor)
    if not (np.isfinite(r) and r >= 0):
        raise ValueError(f"resolution must be a finite number >= 0, got {resolution!r}")
    if not (np.isfinite(f) and f >= 0):
        raise ValueError(f"noise_factor must be a finite number >= 0, got {noise_factor!r}")
    return r, f


def _kernel_points(points):
    """``points`` as the kernels take them (a C-contiguous float64 (m, 2 or 3) array, m >= 2),
    or None: the numpy code then validates them (and raises what it raises)."""
    if not kernels.ENABLED:
        return None
    p = points
    if not (isinstance(p, np.ndarray) and p.dtype == np.float64):
        p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2:
        return None
    return np.ascontiguousarray(p)


def _kernel_noise(resolution, noise_factor, min_prominence=None):
    """``(resolution, noise_factor, min_prominence)`` as floats when they are valid
    (``min_prominence`` None as -1), else None (the numpy code raises)."""
    try:
        r, f = _check_noise(resolution, noise_factor)
    except (TypeError, ValueError):
        return None
    if min_prominence is None:
        return r, f, -1.0
    mp = float(min_prominence)
    return (r, f, mp) if 0 <= mp <= 1 else None


def _effective_resolution(p: np.ndarray, resolution: float) -> float:
    """``resolution``, but never below the rounding of the doubles themselves."""
    return max(resolution, 4.0 * _EPS * float(np.abs(p).max()))


def _signed_turns(q: np.ndarray, resolution: float):
    """Signed turns ``D`` at the interior vertices of a 2-D chain and their rounding bound."""
    resolution = _effective_resolution(q, resolution)
    d = np.diff(q, axis=0)
    ua, ub = d[:-1], d[1:]
    D = ua[:, 0] * ub[:, 1] - ua[:, 1] * ub[:, 0]
    la = np.linalg.norm(ua, axis=1)
    lb = np.linalg.norm(ub, axis=1)
    c = np.linalg.norm(ua + ub, axis=1)
    F = (resolution / 2.0) * np.sqrt(2.0) * (la + lb + c) + 4.0 * _EPS * la * lb
    return D, F


def _inflections_2d(q: np.ndarray, resolution: float, noise_factor: float) -> np.ndarray:
    D, F = _signed_turns(q, resolution)
    idx = np.flatnonzero(np.abs(D) > noise_factor * F)  # significant turns (vertex - 1)
    if idx.size < 2:
        return np.empty(0, dtype=np.int64)
    s = np.signbit(D[idx])
    ch = np.flatnonzero(s[1:] != s[:-1])
    a, b = idx[ch] + 1, idx[ch + 1] + 1
    return (a + b + 1) // 2


def inflection_points(points, *, resolution=DEFAULT_RESOLUTION, noise_factor=1.0) -> np.ndarray:
    """Indices of the inflection points of a chain by the sign test of paper eq. (5).

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        Chain of points, ndim 2 or 3, without consecutive duplicates.
    resolution : float, default 0.001
        Coordinate resolution (mm) of the input; ``0`` treats the points as exact (only exactly
        zero turns are ignored).
    noise_factor : float, default 1.0
        Multiplier of the rounding bound ``F`` below which a turn is insignificant (module
        notes). 1 is the worst-case bound of pure rounding; raise it for noisier data.

    Returns
    -------
    ndarray of int
        Sorted point indices (``P3`` of the paper's four-point window; for 3-D the union over the
        XY, YZ, ZX projections, neighbouring indices merged).

    Examples
    --------
    A sampled sine turns left before ``x = 0`` and right after it; the zero of curvature lies on
    segment (5, 6) and the paper's ``P3`` is point 6:

    >>> import numpy as np
    >>> x = np.linspace(-3.0, 3.0, 12)
    >>> inflection_points(np.c_[x, np.sin(x)])
    array([6])
    """
    q = _kernel_points(points)  # compiled: the same indices (kernels_features)
    args = _kernel_noise(resolution, noise_factor) if q is not None else None
    if args is not None and kernels.valid_points(q):
        if q.shape[0] < 4:
            return np.empty(0, dtype=np.int64)
        return kernels.inflections(q, args[0], args[1])
    p = _as_points(points)
    _check_distinct(p, np.linalg.norm(np.diff(p, axis=0), axis=1))
    resolution, noise_factor = _check_noise(resolution, noise_factor)
    if p.shape[0] < 4:
        return np.empty(0, dtype=np.int64)
    if p.shape[1] == 2:
        return _inflections_2d(p, resolution, noise_factor).astype(np.int64)
    found = np.unique(np.concatenate(
        [_inflections_2d(p[:, list(ax)], resolution, noise_factor) for ax in _PROJECTIONS]))
    if found.size < 2:
        return found.astype(np.int64)
    # one inflection seen by two views at neighbouring vertices: keep one (same midpoint rule)
    new = np.r_[True, np.diff(found) > 1]
    first = found[new]
    last = found[np.r_[new[1:], True]]
    return ((first + last + 1) // 2).astype(np.int64)


def _local_maxima(k: np.ndarray) -> np.ndarray:
    """Indices ``i`` with ``k[i-1] < k[i] >= k[i+1]`` (the first sample of a flat top)."""
    return np.flatnonzero((k[1:-1] > k[:-2]) & (k[1:-1] >= k[2:])) + 1


def _prominences(k: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Topographic prominence of ``k[peaks]`` (as ``scipy.signal.peak_prominences``).

    The base on each side is the minimum of ``k`` between the peak and the nearest strictly higher
    sample on that side (or the border). Sparse tables of block maxima and minima give the nearest
    higher sample by binary lifting and the range minimum in O(1): O(m log m) vectorised work, no
    per-sample Python loop and no quadratic worst case.
    """
    n = k.size
    mx, mn = [k], [k]
    while (2 * (1 << (len(mx) - 1))) <= n:
        h = 1 << (len(mx) - 1)
        mx.append(np.maximum(mx[-1][:-h], mx[-1][h:]))  # mx[l][i] = max k[i : i + 2^l]
        mn.append(np.minimum(mn[-1][:-h], mn[-1][h:]))
    v = k[peaks]
    lo, hi = peaks.copy(), peaks.copy()
    for lev in range(len(mx) - 1, -1, -1):
        w = 1 << lev
        tab = mx[lev]
        st = lo - w
        ok = st >= 0
        ok[ok] = tab[st[ok]] <= v[ok]
        lo[ok] = st[ok]
        st = hi + 1
        ok = st + w <= n
        ok[ok] = tab[st[ok]] <= v[ok]
        hi[ok] += w

    def range_min(a, b):  # min k[a : b + 1]
        lev = np.floor(np.log2(b - a + 1)).astype(np.int64)
        out = np.empty(a.size)
        for l_ in np.unique(lev):
            s = lev == l_
            out[s] = np.minimum(mn[l_][a[s]], mn[l_][b[s] - (1 << l_) + 1])
        return out

    return v - np.maximum(range_min(lo, peaks), range_min(peaks, hi))


def _curvature_and_noise(p: np.ndarray, resolution: float, radius=None):
    kappa = 1.0 / (three_point_radius(p) if radius is None else radius)
    noise = np.zeros_like(kappa)
    if p.shape[0] > 2:
        d = np.diff(p, axis=0)
        la = np.linalg.norm(d[:-1], axis=1)
        lb = np.linalg.norm(d[1:], axis=1)
        c = np.linalg.norm(d[:-1] + d[1:], axis=1)
        delta = _effective_resolution(p, resolution)
        F = (delta / 2.0) * np.sqrt(p.shape[1]) * (la + lb + c) + 4.0 * _EPS * la * lb
        noise[1:-1] = 2.0 * F / (la * lb * c)
    return kappa, noise


def _radius_arg(radius, m):
    """The caller's radii as a float64 (m,) array, or None (the numpy code takes them)."""
    r = np.asarray(radius)
    return r if r.dtype == np.float64 and r.shape == (m,) else None


def _maxima_fast(q, inflections, args, radius):
    """:func:`curvature_maxima` by the kernel for valid points ``q``, or None when the numpy
    code must run (inflections out of range, radii of another shape)."""
    m = q.shape[0]
    if inflections is None:
        infl = kernels.inflections(q, args[0], args[1]) if m >= 4 else np.empty(0, dtype=np.int64)
    else:
        infl = np.asarray(inflections, dtype=np.int64).ravel()
        if infl.size and (infl.min() < 0 or infl.max() > m - 1):
            return None
    if m < 3:
        return np.empty(0, dtype=np.int64)
    r = three_point_radius(q) if radius is None else _radius_arg(radius, m)
    if r is None:
        return None
    return kernels.maxima(q, np.ascontiguousarray(infl), np.ascontiguousarray(r), *args)


def curvature_maxima(points, inflections=None, *, resolution=DEFAULT_RESOLUTION, noise_factor=1.0,
                     min_prominence=0.5, radius=None) -> np.ndarray:
    """Curvature maxima between inflections (and between the ends and the inflections).

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        Chain of points, ndim 2 or 3, without consecutive duplicates.
    inflections : array_like of int, optional
        Stretch boundaries; default :func:`inflection_points` with the same noise settings.
    resolution, noise_factor : float
        Coordinate resolution and noise multiplier, as in :func:`inflection_points`; they set the
        curvature noise bound ``2 F / (L_a L_b c)`` per vertex.
    min_prominence : float or None, default 0.5
        Besides the largest significant maximum of each stretch, keep every significant maximum
        whose prominence is at least ``min_prominence`` times its curvature. ``None``: the
        paper's rule, only the largest of each stretch.
    radius : ndarray, shape (m,), optional
        :func:`~nurbspost.core.smoothing.three_point_radius` of ``points`` when the caller has
        it (not computed again).

    Returns
    -------
    ndarray of int
        Sorted point indices, never a stretch boundary (end or inflection) nor its neighbour.

    Examples
    --------
    The vertex of a parabola:

    >>> import numpy as np
    >>> x = np.linspace(-2.0, 3.0, 51)
    >>> curvature_maxima(np.c_[x, x**2])
    array([20])
    """
    q = _kernel_points(points)  # compiled: the same indices (kernels_features)
    args = _kernel_noise(resolution, noise_factor, min_prominence) if q is not None else None
    if args is not None and kernels.valid_points(q):
        out = _maxima_fast(q, inflections, args, radius)
        if out is not None:
            return out
    p = _as_points(points)
    m = p.shape[0]
    _check_distinct(p, np.linalg.norm(np.diff(p, axis=0), axis=1))
    resolution, noise_factor = _check_noise(resolution, noise_factor)
    if min_prominence is not None:
        min_prominence = float(min_prominence)
        if not (0 <= min_prominence <= 1):
            raise ValueError(f"min_prominence must lie in [0, 1] or be None, got {min_prominence!r}")
    if inflections is None:
        inflections = inflection_points(p, resolution=resolution, noise_factor=noise_factor)
    infl = np.asarray(inflections, dtype=np.int64).ravel()
    if infl.size and (infl.min() < 0 or infl.max() > m - 1):
        bad = infl[(infl < 0) | (infl > m - 1)][0]
        raise ValueError(f"inflection index {int(bad)} outside 0..{m - 1}")
    if m < 3:
        return np.empty(0, dtype=np.int64)
    kappa, noise = _curvature_and_noise(p, resolution, radius)
    floor = noise_factor * noise
    breaks = np.unique(np.concatenate([[0, m - 1], infl]))
    # stretch boundaries are walls: a maximum must fall off on both sides inside its stretch
    k = kappa.copy()
    k[breaks] = np.inf
    peaks = _local_maxima(k)
    peaks = peaks[np.isfinite(k[peaks])]  # not the walls themselves
    if peaks.size == 0:
        return np.empty(0, dtype=np.int64)
    prom = _prominences(k, peaks)
    kp, fp = k[peaks], floor[peaks]
    significant = (kp > fp) & (prom > 2.0 * fp)
    peaks, prom, kp = peaks[significant], prom[significant], kp[significant]
    # the paper's maximum: the largest significant peak of each stretch
    stretch = np.searchsorted(breaks, peaks, side="right") - 1
    order = np.lexsort((-kp, stretch))
    _, first = np.unique(stretch[order], return_index=True)
    out = [peaks[order[first]]]
    if min_prominence is not None:
        out.append(peaks[prom >= min_prominence * kp])
    return np.unique(np.concatenate(out)).astype(np.int64)


def _features_fast(points, preset_mask, resolution, noise_factor, min_prominence, radius):
    """:func:`feature_points` in one kernel call, or None where the numpy code must run (and
    raise what it raises): kernels off, points or arguments it would reject."""
    q = _kernel_points(points)
    args = _kernel_noise(resolution, noise_factor, min_prominence) if q is not None else None
    if args is None:
        return None
    m = q.shape[0]
    if preset_mask is None:
        mask = np.zeros(0, dtype=bool)
    else:
        mask = np.asarray(preset_mask)
        if mask.shape != (m,) or mask.dtype != bool:
            return None
    if radius is None:
        if not kernels.valid_points(q):
            return None
        radius = three_point_radius(q)
    r = _radius_arg(radius, m)
    if r is None:
        return None
    status, out = kernels.feature_set(q, np.ascontiguousarray(mask), np.ascontiguousarray(r), *args)
    return out if status == kernels.FEATURES_OK else None


def feature_points(points, preset_mask=None, *, inflections=None, maxima=None,
                   resolution=DEFAULT_RESOLUTION, noise_factor=1.0, min_prominence=0.5,
                   radius=None) -> np.ndarray:
    """Initial feature set of a segment region (paper 1.3.1).

    Start, end, curvature-smoothing preset points, inflections and curvature maxima.

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        The region's points, after :func:`nurbspost.core.smoothing.preset_points`.
    preset_mask : array_like of bool, shape (m,), optional
        The preset points (second output of ``preset_points``).
    inflections, maxima : array_like of int, optional
        Precomputed :func:`inflection_points` / :func:`curvature_maxima`; computed when omitted.
    resolution, noise_factor, min_prominence
        Passed to :func:`inflection_points` and :func:`curvature_maxima`.
    radius : ndarray, shape (m,), optional
        The points' three-point radii, passed to :func:`curvature_maxima`.

    Returns
    -------
    ndarray of int
        Sorted unique point indices, always containing ``0`` and ``m - 1``.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.linspace(-2.0, 3.0, 51)
    >>> mask = np.zeros(51, dtype=bool); mask[30] = True
    >>> feature_points(np.c_[x, x**2], mask)
    array([ 0, 20, 30, 50])
    """
    if inflections is None and maxima is None:  # compiled: the same indices (kernels_features)
        out = _features_fast(points, preset_mask, resolution, noise_factor, min_prominence, radius)
        if out is not None:
            return out
    p = _as_points(points)
    m = p.shape[0]
    parts = [np.array([0, m - 1], dtype=np.int64)]
    if preset_mask is not None:
        mask = np.asarray(preset_mask)
        if mask.shape != (m,) or mask.dtype != bool:
            raise ValueError(f"preset_mask must be a bool array of shape ({m},), got {mask.dtype} {mask.shape}")
        parts.append(np.flatnonzero(mask))
    if inflections is None:
        inflections = inflection_points(p, resolution=resolution, noise_factor=noise_factor)
    inflections = np.asarray(inflections, dtype=np.int64).ravel()
    if maxima is None:
        maxima = curvature_maxima(p, inflections, resolution=resolution, noise_factor=noise_factor,
                                  min_prominence=min_prominence, radius=radius)
    for name, idx in (("inflections", inflections), ("maxima", np.asarray(maxima, dtype=np.int64).ravel())):
        if idx.size and (idx.min() < 0 or idx.max() > m - 1):
            raise ValueError(f"{name} index {int(idx[(idx < 0) | (idx > m - 1)][0])} outside 0..{m - 1}")
        parts.append(idx)
    return np.unique(np.concatenate(parts)).astype(np.int64)
