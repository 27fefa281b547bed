"""What the vertices of a G01 chain say, measured one vertex at a time: segment lengths,
turning angles, the three-point sagitta (paper eq. 1), the turning no smooth curve through the
neighbours explains (:func:`excess_turning`) and the chord tolerance the CAM system evidently
used (:func:`estimate_chord_tolerance`); and the validation helpers the fitter's modules share.

:mod:`.segment` decides from these where a chain is cut into regions (its module notes give the
model); this module holds no decision. Split out of ``segment.py`` (issue 9: one idea per file).
"""

from __future__ import annotations

import numpy as np

from . import kernels

__all__ = [
    "estimate_chord_tolerance",
    "excess_turning",
    "segment_lengths",
    "turning_angles",
    "vertex_sagitta",
]

# -- validation helpers (shared with smoothing.py and features.py) ------------------------------
def _as_points(points, min_points: int = 2, name: str = "points") -> np.ndarray:
    """Validated float copy-free view ``(m, ndim)`` of ``points`` (ndim 2 or 3)."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (m, 2) or (m, 3), got {p.shape}")
    if p.shape[0] < min_points:
        raise ValueError(f"{name} needs at least {min_points} points, got {p.shape[0]}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name}[{i}] is not finite: {p[i].tolist()}")
    return p


def _check_distinct(p: np.ndarray, lengths: np.ndarray, name: str = "points") -> None:
    zero = lengths == 0.0
    if zero.any():
        i = int(np.argmax(zero))
        raise ValueError(
            f"{name}[{i}] and {name}[{i + 1}] coincide at {p[i].tolist()}: the direction of a "
            f"zero-length segment is undefined; remove consecutive duplicate points first")


def _positive(value, name: str) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _cross_norm(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``|u x w|`` row-wise for 2-D or 3-D vectors."""
    if u.shape[1] == 2:
        return np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    return np.linalg.norm(np.cross(u, w), axis=1)


# -- public API -------------------------------------------------------------------------------
def segment_lengths(points) -> np.ndarray:
    """Lengths ``|P_{i+1} - P_i|`` of the ``m - 1`` segments of a chain.

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        Chain of ``m >= 2`` points, ndim 2 or 3.

    Returns
    -------
    ndarray, shape (m - 1,)

    Examples
    --------
    >>> segment_lengths([[0, 0], [3, 4], [3, 5]])
    array([5., 1.])
    """
    p = _as_points(points)
    return np.linalg.norm(np.diff(p, axis=0), axis=1)


def turning_angles(points) -> np.ndarray:
    """Turning angle (radians, in ``[0, pi]``) at every point of a chain.

    The angle between the directions of the segments entering and leaving each interior point,
    computed as ``atan2(|u x v|, u . v)`` (accurate for tiny and for near-reversal angles). The two
    end points get ``0``.

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        Chain of ``m >= 2`` points, ndim 2 or 3, without consecutive duplicates.

    Returns
    -------
    ndarray, shape (m,)

    Raises
    ------
    ValueError
        Bad shape, non-finite values, or two consecutive points coincide.

    Examples
    --------
    >>> import numpy as np
    >>> np.degrees(turning_angles([[0, 0], [1, 0], [1, 1], [2, 1]]))
    array([ 0., 90., 90.,  0.])
    """
    p = _as_points(points)
    d = np.diff(p, axis=0)
    _check_distinct(p, np.linalg.norm(d, axis=1))
    out = np.zeros(p.shape[0])
    if p.shape[0] > 2:
        u, v = d[:-1], d[1:]
        out[1:-1] = np.arctan2(_cross_norm(u, v), np.einsum("ij,ij->i", u, v))
    return out


def vertex_sagitta(points) -> np.ndarray:
    """Eq. (1) error at each vertex: sagitta of the longer adjacent segment on the 3-point circle.

    ``0`` at the ends and at collinear vertices; the quantity :func:`split_regions` compares with
    the tolerance.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.radians([0, 10, 20])
    >>> s = vertex_sagitta(np.c_[np.cos(t), np.sin(t)] * 50)
    >>> bool(np.isclose(s[1], 50 * (1 - np.cos(np.radians(5)))))
    True
    """
    p = _as_points(points)
    d = np.diff(p, axis=0)
    lengths = np.linalg.norm(d, axis=1)
    _check_distinct(p, lengths)
    out = np.zeros(p.shape[0])
    if p.shape[0] > 2:
        u, w = -d[:-1], d[1:]
        cr = _cross_norm(u, w)
        c = np.linalg.norm(w - u, axis=1)
        half = 0.5 * np.maximum(lengths[:-1], lengths[1:])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = lengths[:-1] * lengths[1:] * c / (2.0 * cr)
            s = half * half / (r + np.sqrt(np.maximum(r * r - half * half, 0.0)))
        out[1:-1] = np.where(cr > 0, s, 0.0)
    return out


def estimate_chord_tolerance(points, *, max_turn=np.radians(30.0), noise=0.001, margin=1.5,
                             quantile=0.75) -> float:
    """Heuristic estimate of the chord tolerance a chain was discretised with.

    ``margin`` times the ``quantile`` of :func:`vertex_sagitta` over the vertices that look like
    samples of a curve: turning angle at most ``max_turn`` (sharper turns are corners in any CAM
    practice) and sagitta above ``noise`` (straight stretches, where rounding alone makes the
    sagitta, say nothing about the tolerance). CAM chord-error discretisation puts many curved
    vertices near its tolerance, but adaptive subdivision (and re-checks after rounding) leaves
    many well below it, so a median reads low (a 10 um arc re-checked after rounding: half its
    vertices at 2.5 um); the upper quartile stays near the tolerance and still ignores the
    corners below ``max_turn``, which a 90 % quantile would not (3-D raster: 23 um median,
    32 um upper quartile, 91 um at 90 %). The margin keeps the vertices at the top
    from sitting on the sharp threshold. ``0`` when no vertex qualifies. Repeated consecutive
    points (zero-length steps) are left out first: they have no direction and no sagitta.

    Examples
    --------
    A semicircle of radius 50 mm in 60 points has chords of sagitta 17.7 um:

    >>> import numpy as np
    >>> s = np.linspace(0, np.pi, 60)
    >>> round(estimate_chord_tolerance(np.c_[50 * np.cos(s), 50 * np.sin(s)]), 4)
    0.0266
    """
    p = _as_points(points)
    if not (0 < float(max_turn) <= np.pi):
        raise ValueError(f"max_turn must lie in (0, pi] radians, got {max_turn!r}")
    if not (float(noise) >= 0 and float(margin) >= 1 and 0 < float(quantile) <= 1):
        raise ValueError(f"need noise >= 0, margin >= 1 and 0 < quantile <= 1, got "
                         f"noise={noise!r}, margin={margin!r}, quantile={quantile!r}")
    p = p[np.r_[True, np.any(p[1:] != p[:-1], axis=1)]]
    if len(p) < 3:
        return 0.0
    s = vertex_sagitta(p)[1:-1]
    th = turning_angles(p)[1:-1]
    use = (th <= max_turn) & (s > noise)
    return float(margin * np.quantile(s[use], quantile)) if use.any() else 0.0


def excess_turning(points, tol=None, *, sagitta_factor: float = 2.0):
    """Turning at each interior vertex that a smooth curve through its neighbours does not
    explain.

    The discrete curvature of vertex ``i`` is ``k_i = theta_i / h_i`` (``theta_i`` its turning
    angle, ``h_i = (L_a + L_b) / 2`` the arc length it stands for), in the plane of its two
    segments (binormal ``b_i``). A smooth curve has a curvature that varies smoothly along its
    arc length, so the neighbours predict ``P_i = (L_b k'_{i-1} + L_a k'_{i+1}) / (L_a + L_b)``
    (linear interpolation at the vertex's arc length; the one neighbour at the ends of the
    chain, 0 for a single vertex), where ``k'_j = k_j (b_j . b_i)`` is the neighbour's
    curvature in this vertex's plane: a neighbour turning the other way counts negative, one
    turning in a perpendicular plane not at all. The excess turning is
    ``|theta_i - P_i h_i|`` (at most ``pi``).

    On a smooth curve sampled at any (adaptive) steps the excess is of the order of the
    curvature's second difference times the step, whatever the length ratios; at a real corner
    it is the corner's angle less what the neighbours turn. A vertex *next to* a corner
    inherits half the corner as an excess, but turns less than its prediction; only a vertex
    that turns at least as much as predicted, ``theta_i >= |P_i h_i|``, can be a corner (second
    array: ``unexplained``; the absolute value keeps a straight vertex, whose plane is only
    rounding noise, from counting a neighbour's turn as its own). A zig-zag of alternating
    turns of one size predicts the opposite turn and every vertex of it is a corner.

    An explanation must itself be a curve the points sample within the tolerance: where the
    predicted curvature ``|P_i|`` would give the longer of the vertex's chords a sagitta
    ``L_long^2 |P_i| / 8`` above ``sagitta_factor * tol`` (a U-turn in two 90 degree vertices
    over a 2 um step "explains" each by the other), the whole turning angle is the excess and
    the vertex counts as unexplained. ``tol=None`` skips this.

    Returns
    -------
    excess : ndarray, shape (m - 2,)
        Radians, in ``[0, pi]``.
    unexplained : ndarray of bool, shape (m - 2,)

    Examples
    --------
    A smooth arc sampled at steps growing 4x from one segment to the next has no excess; the
    90 degree corner of an L has it all, its neighbours (which turn less than predicted) half
    or (at the end of the chain, one neighbour only) all:

    >>> import numpy as np
    >>> s = np.cumsum([0, 0.01, 0.04, 0.01, 0.04, 0.01])
    >>> ex, _ = excess_turning(np.c_[10 * np.cos(s), 10 * np.sin(s)])
    >>> bool(ex.max() < 1e-9)
    True
    >>> ex, up = excess_turning([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1], [3, 2]])
    >>> np.degrees(ex).round(3).tolist(), up.tolist()
    ([0.0, 45.0, 90.0, 90.0], [True, False, True, False])
    """
    p = _as_points(points, min_points=3)
    d = np.diff(p, axis=0)
    length = np.linalg.norm(d, axis=1)
    _check_distinct(p, length)
    e = d / length[:, None]
    if e.shape[1] == 2:
        e = np.c_[e, np.zeros(len(e))]
    u, v = e[:-1], e[1:]
    cr = np.cross(u, v)
    sn = np.linalg.norm(cr, axis=1)
    theta = np.arctan2(sn, np.einsum("ij,ij->i", u, v))
    b = np.where(sn[:, None] > 0, cr / np.where(sn > 0, sn, 1.0)[:, None], 0.0)
    la, lb = length[:-1], length[1:]
    h = 0.5 * (la + lb)
    k = theta / h
    n = len(k)
    pred = np.zeros(n)
    if n >= 2:
        flat = sn == 0  # no plane of its own: the neighbours count by their size
        prev_k = np.r_[k[1], k[:-1]]            # the end vertices use their one neighbour
        prev_b = np.vstack([b[1:2], b[:-1]])
        next_k = np.r_[k[1:], k[-2]]
        next_b = np.vstack([b[1:], b[-2:-1]])
        cp = np.where(flat, 1.0, np.einsum("ij,ij->i", prev_b, b))
        cn = np.where(flat, 1.0, np.einsum("ij,ij->i", next_b, b))
        w = lb / (la + lb)
        w[0], w[-1] = 0.0, 1.0
        pred = w * prev_k * cp + (1.0 - w) * next_k * cn
    turn = pred * h
    excess = np.minimum(np.abs(theta - turn), np.pi)
    unexplained = theta >= np.abs(turn) * (1.0 - 1e-6)
    if tol is not None:
        implausible = np.maximum(la, lb) ** 2 * np.abs(pred) / 8.0 > sagitta_factor * float(tol)
        excess = np.where(implausible, theta, excess)
        unexplained = unexplained | implausible
    return excess, unexplained


ROUNDING_OFFSET = 0.3
"""Median of :func:`noise_offset` per unit of the rounding step on points rounded to a grid
(measured on chord-error sampled designs rounded to 1 um: 0.20-0.29 um; exact points 0.06)."""


def noise_offset(points) -> float:
    """Median, over the interior vertices, of the normal offset that each vertex's excess
    turning (:func:`excess_turning`) stands for, ``x L_a L_b / (2 (L_a + L_b))`` (the offset of
    the vertex from the chord of its neighbours that turns its direction by ``x``): the part
    of the points' zig-zag that no smooth curve through the neighbours explains. On a smooth
    curve sampled at any steps it is the rounding (:data:`ROUNDING_OFFSET` times the grid
    step); points carrying noise beyond their rounding show it here. The median ignores the
    few real features of a region. 0 with fewer than 5 points. Repeated points are left out.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.arange(0.0, 30.0, 0.01)
    >>> smooth = np.round(np.c_[x, 3 * np.sin(x / 5)], 3)
    >>> noisy = smooth + np.random.default_rng(1).integers(-1, 2, smooth.shape) * 0.001
    >>> print(f"{1e3 * noise_offset(smooth):.2f} {1e3 * noise_offset(noisy):.2f}")
    0.13 0.63
    """
    if kernels.ENABLED:  # compiled around numpy's arctan2: the same float (kernels_points)
        q = np.asarray(points, dtype=float)
        if q.ndim == 2 and q.shape[1] in (2, 3) and q.shape[0] >= 2:
            status, length, cross, sn, dot = kernels.turn_parts(np.ascontiguousarray(q))
            if status == 2:
                return 0.0
            if status == 0:
                v = kernels.noise_median(length, cross, sn, np.arctan2(sn, dot))
                if v == v:
                    return float(v)
    p = _as_points(points)
    p = p[np.r_[True, np.any(p[1:] != p[:-1], axis=1)]]
    if len(p) < 5:
        return 0.0
    excess, _ = excess_turning(p)
    lengths = np.linalg.norm(np.diff(p, axis=0), axis=1)
    la, lb = lengths[:-1], lengths[1:]
    return float(np.median(excess * la * lb / (2.0 * (la + lb))))
