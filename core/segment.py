"""Segment regions of a G01 cutter-location chain (paper section 1.1).

A chain of short line segments is cut at the vertices where it cannot be the sampling of one
smooth curve within the tolerance; each piece (a *region*) is fitted on its own, so real corners
of the design stay sharp.

The model (paper eqs. (1)-(3))
------------------------------
Let a vertex ``P_i`` join segments of lengths ``L_a = |P_i - P_{i-1}|`` and
``L_b = |P_{i+1} - P_i|`` with turning angle ``theta`` (the angle between the two segment
directions, ``0`` for a straight continuation, ``pi`` for a reversal). The smooth curve the fitter
would lay through the three points is, locally, the circle through them. Its *fitting error* in
the paper's sense is the chord-height (sagitta) error of that circle over the longer segment::

    e = R - sqrt(R^2 - L_long^2 / 4),   R = |P_{i+1} - P_{i-1}| / (2 sin theta)

* Equal lengths ``L`` give ``e = (L / 2) tan(theta / 4)``: this is the paper's eq. (3)
  (``L / (2 tan(90deg - theta/4))``). It is also the distance from the vertex of the largest
  tangent blending arc that fits in the half segments (tangent points at the segment
  midpoints), so "the blending arc fits within tol" and "the circle through the points has
  sagitta within tol" are the same statement.
* Unequal lengths give the paper's eq. (1). Note that eq. (1) as printed puts the angle *between*
  the segments (``pi - theta``) into the law of cosines; written with the turning angle it is the
  sagitta above, of the chord ``L_{i+1}``, and it grows with the length ratio (paper, after eq. 2).

What is judged: the turning no smooth curve explains
---------------------------------------------------
The paper applies eq. (3) to the whole turning angle and eq. (1) to the whole length ratio.
On chord-error (adaptive) CAM sampling both fire on smooth curves: turning angles follow the
curvature and lengths change wherever the curvature does. A vertex is therefore judged on its
*excess turning* (:func:`excess_turning`): its turning angle less the turning that its
neighbours' discrete curvature predicts for its segment lengths (curvature linearly
interpolated along the arc length, in the vertex's plane). The excess is what a smooth curve
through the neighbours cannot explain; on a smooth curve sampled at any steps it is of the
order of the curvature's second difference times the step. The boundary is classified as

``"corner"``
    the vertex turns at least as much as its neighbours predict and its excess ``x`` exceeds
    ``eps_theta(L_short) = 4 arctan(2 tol / L_short)``: eq. (3) solved for the angle, i.e. the
    sagitta ``(L_short / 2) tan(x / 4)`` that rounding the excess at the scale of its shorter
    segment would cost exceeds ``tol``. ``L_short = min(L_a, L_b)`` because the blending arc
    must fit in the shorter segment. A vertex beside a corner inherits part of the corner as
    excess but turns *less* than predicted: it is never the corner.
``"corner"`` also: an unexplained excess above ``SHARP_ANGLE`` (60 degrees) that eq. (3) at
    the fitting tolerance calls a corner, whatever ``chord_tol`` says; and, at any segment
    length, a *reversal*, ``theta > pi / 2`` (the leaving
    segment runs against the entering one, ``u . v < 0``). Eq. (3) alone would let a reversal on
    segments shorter than ``~4.8 tol`` pass as smooth (``eps_theta > pi`` there), but the
    three-point circle of a reversal has a diameter of about its segment (exactly the segment
    for ``A -> B -> A``): the "smooth curve" would loop back within one sampling step. CAM
    output reverses on purpose (zig-zag facing, back-and-forth finishing on one line, a walk
    on the rounding grid); a smooth curve sampled at 4 points or more per turn never does.
``"ratio"`` (a tangent-continuous join, never a corner)
    not a corner, but ``L_long / L_short > max(eps_rl(phi, L_short), min_ratio)`` where
    ``phi = min(theta, excess)`` and ``eps_rl`` is the ratio at which eq. (1) at ``phi``
    reaches ``tol``: a long segment bridging a real, unexplained direction change. A length
    ratio alone never splits: a collinear vertex (``theta = 0``) or a smooth curve's vertex
    (``excess ~ 0``) has ``eps_rl = inf``.

Closed form of the ratio threshold: with the shorter length ``a``, the longer chord ``b`` whose
sagitta on the three-point circle equals ``tol`` is (tangent half-angle substitution)::

    b* = 2 (tol cos phi + sqrt(tol^2 + a tol sin phi)) / sin phi,   eps_rl = b* / a

(``b* = a`` exactly at ``phi = eps_theta(a)``; ``b* ~ 4 tol / phi`` for small ``phi``;
``eps_rl = inf`` at ``phi = 0``.)

Why a minimum ratio. Smooth data sampled with neighbouring lengths varying up to 5x (and
rounded to the controller grid) leaves a small excess from discretisation alone; the floor
``min_ratio`` (default 6) keeps such vertices whole.

``angle_threshold`` (a fixed angle for every vertex) restores the paper's rule: the whole
turning angle is judged, not the excess.

Choosing the tolerance. The test assumes the chain samples its design curve within ``tol``. If
the CAM chord tolerance is larger than the fitting tolerance, coarse stretches where the
curvature changes quickly (a coarse fillet meeting a line) show an excess above ``tol``. Pass
``chord_tol`` (the input's chord tolerance, or ``"auto"`` for :func:`estimate_chord_tolerance`,
as :func:`nurbspost.core.fit.fit_chain` does); the test then uses ``max(tol, chord_tol)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .vertices import (  # noqa: F401 - re-exported: segment.py was their home
    _as_points, _check_distinct, _cross_norm, _positive, estimate_chord_tolerance,
    excess_turning, segment_lengths, turning_angles, vertex_sagitta)

__all__ = [
    "DEFAULT_MIN_RATIO",
    "REVERSAL_ANGLE",
    "SHARP_ANGLE",
    "Regions",
    "corner_thresholds",
    "estimate_chord_tolerance",
    "excess_turning",
    "segment_lengths",
    "split_regions",
    "turning_angles",
    "vertex_sagitta",
]

DEFAULT_MIN_RATIO = 6.0
"""Smallest length ratio that can ever make a ``"ratio"`` boundary (see module notes):
above the 5x that adaptive sampling of a smooth curve produces between neighbours."""

SHARP_ANGLE = np.pi / 3
"""Excess turning above which an unexplained vertex that eq. (3) at the *fitting* tolerance
calls a corner stays one when a coarser ``chord_tol`` relaxes the test: a smooth curve sampled
within a chord error ``e`` turns ``8 e / L`` at a step ``L``, so 60 degrees means a radius
below ``L / 1.05``. The raster ends of CAM finishing (a 90 degree turn on 0.07 mm segments,
judged at a 48 um estimated chord tolerance) are corners."""

REVERSAL_ANGLE = np.pi / 2
"""Turning angle above which a vertex is a corner at any segment length: the chain doubles
back (see module notes)."""


def corner_thresholds(tol, seg_length, theta, *, min_ratio=DEFAULT_MIN_RATIO):
    """Angle and length-ratio thresholds of a vertex, from the paper's eqs. (1)-(3).

    Parameters
    ----------
    tol : float
        Chord-height tolerance (mm) within which the chain is taken to sample a smooth curve.
    seg_length : float or array_like
        The *shorter* of the two segments meeting at the vertex (mm), ``> 0``.
    theta : float or array_like
        Turning angle at the vertex (radians, ``[0, pi]``); the ratio threshold of eq. (1)
        depends on it. Broadcast against ``seg_length``.
    min_ratio : float, default 6.0
        Floor of the returned ratio threshold (see the module notes); use ``1`` for the raw
        eq. (1) value.

    Returns
    -------
    eps_theta : ndarray
        ``4 arctan(2 tol / L)``: the turning angle at which the circle through a vertex between
        two segments of length ``L`` has sagitta ``tol`` (eq. 3 solved for ``theta``). Larger
        angles are corners.
    eps_rl : ndarray
        ``max(min_ratio, b*/L)``: the ratio longer/shorter above which eq. (1)'s error at this
        ``theta`` exceeds ``tol``; ``b*`` is in the module notes. ``inf`` where ``theta == 0``;
        ``max(min_ratio, 1)`` where ``theta >= eps_theta`` (any ratio, the vertex is a corner
        anyway).

    Examples
    --------
    >>> import numpy as np
    >>> eps_theta, eps_rl = corner_thresholds(0.005, 1.0, 0.01, min_ratio=1.0)
    >>> round(float(np.degrees(eps_theta)), 4), round(float(eps_rl), 4)
    (2.2918, 2.732)
    >>> # eq. (3) at the threshold gives back the tolerance
    >>> round(float(1.0 / (2 * np.tan(np.pi / 2 - eps_theta / 4))), 6)
    0.005
    """
    tol = _positive(tol, "tol")
    min_ratio = float(min_ratio)
    if not (np.isfinite(min_ratio) and min_ratio >= 1.0):
        raise ValueError(f"min_ratio must be a finite number >= 1, got {min_ratio!r}")
    a = np.asarray(seg_length, dtype=float)
    th = np.asarray(theta, dtype=float)
    if np.any(~(a > 0)) or not np.all(np.isfinite(a)):
        i = int(np.argmax(~((a > 0) & np.isfinite(a)).ravel()))
        raise ValueError(f"seg_length must be positive and finite, got {a.ravel()[i]!r} at index {i}")
    if np.any(~((th >= 0) & (th <= np.pi))):
        i = int(np.argmax(~((th >= 0) & (th <= np.pi)).ravel()))
        raise ValueError(f"theta must lie in [0, pi] radians, got {th.ravel()[i]!r} at index {i}")
    a, th = np.broadcast_arrays(a, th)
    eps_theta = 4.0 * np.arctan(2.0 * tol / a)
    s, c = np.sin(th), np.cos(th)
    with np.errstate(divide="ignore", invalid="ignore"):
        bstar = 2.0 * (tol * c + np.sqrt(tol * tol + a * tol * s)) / s
        ratio = np.where(s > 0, bstar / a, np.inf)
    ratio = np.where(th >= eps_theta, 1.0, np.maximum(ratio, 1.0))
    return eps_theta, np.maximum(ratio, min_ratio)


@dataclass(frozen=True, eq=False)
class Regions:
    """Segment regions of a chain.

    Attributes
    ----------
    bounds : ndarray of int, shape (k, 2)
        Inclusive ``(start, end)`` point indices of each region; ``bounds[j, 1] ==
        bounds[j + 1, 0]`` (neighbouring regions share their boundary point).
    kinds : tuple of str, length k - 1
        Why each interior boundary ``bounds[j, 1]`` was cut: ``"corner"`` or ``"ratio"``.
    """

    bounds: np.ndarray
    kinds: tuple

    def __post_init__(self):
        b = np.array(self.bounds, dtype=np.int64).reshape(-1, 2)
        b.setflags(write=False)
        object.__setattr__(self, "bounds", b)
        object.__setattr__(self, "kinds", tuple(self.kinds))
        if len(self.kinds) != max(len(b) - 1, 0):
            raise ValueError(f"{len(b)} regions need {max(len(b) - 1, 0)} kinds, got {len(self.kinds)}")

    @property
    def boundaries(self) -> np.ndarray:
        """Indices of the interior boundary points, shape ``(k - 1,)``."""
        return self.bounds[1:, 0]

    def __len__(self) -> int:
        return len(self.bounds)

    def __iter__(self):
        return iter(tuple(map(int, r)) for r in self.bounds)

    def __repr__(self):
        return f"Regions(bounds={self.bounds.tolist()}, kinds={self.kinds})"


def split_regions(points, tol, angle_threshold=None, ratio_threshold=None, *,
                  min_ratio=DEFAULT_MIN_RATIO, chord_tol=None) -> Regions:
    """Cut a chain into segment regions at corners and at large length ratios.

    Parameters
    ----------
    points : array_like, shape (m, ndim)
        Chain of ``m >= 2`` points, ndim 2 or 3, without consecutive duplicates.
    tol : float
        Chord-height tolerance (mm) within which the chain samples a smooth curve, normally the
        fitting tolerance; see ``chord_tol`` when the input was discretised more coarsely.
    angle_threshold : float, optional
        Turning angle (radians) above which a vertex is a ``"corner"``, for every vertex, judged
        on its whole turning angle (the paper's rule). Default: a vertex whose excess turning
        (:func:`excess_turning`) exceeds ``4 arctan(2 tol / L_short)`` (eq. 3,
        :func:`corner_thresholds`). Either way a reversal (turning angle above
        :data:`REVERSAL_ANGLE`) is a corner.
    ratio_threshold : float, optional
        Length ratio ``L_long / L_short`` above which a non-corner vertex is a ``"ratio"``
        boundary, for every vertex (used as given, no ``min_ratio`` floor). Default: per vertex
        ``max(min_ratio, eps_rl(phi, L_short))`` from eq. (1) at ``phi = min(theta, excess)``.
    min_ratio : float, default 6.0
        Floor of the derived ratio threshold.
    chord_tol : float or "auto", optional
        Chord tolerance the input was discretised with, if larger than ``tol``; the thresholds are
        derived from ``max(tol, chord_tol)``. ``"auto"``: :func:`estimate_chord_tolerance`.
        Default: ``tol`` alone (the chain is assumed to sample its curve within ``tol``).

    Returns
    -------
    Regions
        ``bounds`` (k, 2) inclusive index pairs and ``kinds`` for the k - 1 interior boundaries.

    Notes
    -----
    Cost O(m), fully vectorised.

    Examples
    --------
    An L-shaped chain with 1 mm steps is cut at its 90 degree corner:

    >>> pts = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]]
    >>> r = split_regions(pts, tol=0.01)
    >>> r.bounds.tolist(), r.kinds
    ([[0, 2], [2, 4]], ('corner',))

    A short segment after a long collinear-ish one is cut by the length ratio:

    >>> pts = [[0, 0], [10, 0], [10.5, 0.01], [11, 0.03]]
    >>> split_regions(pts, tol=0.005).kinds
    ('ratio',)

    A chain that doubles back is cut at its turning point, even with steps far below the
    tolerance (eq. 3 alone would call it smooth):

    >>> pts = [[0, 0], [0.05, 0], [0.1, 0], [0.15, 0], [0.1, 0], [0.05, 0]]
    >>> r = split_regions(pts, tol=0.03)
    >>> r.bounds.tolist(), r.kinds
    ([[0, 3], [3, 5]], ('corner',))

    A coarsely sampled semicircle (chord sagitta 17.7 um) judged at a 5 um fitting tolerance is
    cut at every vertex (its chords are not within the tolerance of any smooth curve through
    the points) unless the input's chord tolerance is taken into account:

    >>> import numpy as np
    >>> s = np.linspace(0, np.pi, 60)
    >>> arc = np.c_[50 * np.cos(s), 50 * np.sin(s)]
    >>> len(split_regions(arc, 0.005)), len(split_regions(arc, 0.005, chord_tol="auto"))
    (59, 1)
    """
    p = _as_points(points)
    tol = fit_tol = _positive(tol, "tol")
    m = p.shape[0]
    lengths = np.linalg.norm(np.diff(p, axis=0), axis=1)
    _check_distinct(p, lengths)
    if chord_tol is not None:
        if isinstance(chord_tol, str):
            if chord_tol != "auto":
                raise ValueError(f"chord_tol must be a number >= 0 or 'auto', got {chord_tol!r}")
            chord_tol = estimate_chord_tolerance(p) if m > 2 else 0.0
        chord_tol = float(chord_tol)
        if not (np.isfinite(chord_tol) and chord_tol >= 0):
            raise ValueError(f"chord_tol must be a number >= 0 or 'auto', got {chord_tol!r}")
        tol = max(tol, chord_tol)
    judged_tol = tol
    if angle_threshold is not None:
        angle_threshold = float(angle_threshold)
        if not (0 <= angle_threshold <= np.pi):
            raise ValueError(f"angle_threshold must lie in [0, pi] radians, got {angle_threshold!r}")
    if ratio_threshold is not None:
        ratio_threshold = float(ratio_threshold)
        if not (ratio_threshold >= 1):
            raise ValueError(f"ratio_threshold must be >= 1, got {ratio_threshold!r}")
    if m < 3:
        return Regions(np.array([[0, m - 1]]), ())
    theta = turning_angles(p)[1:-1]
    short = np.minimum(lengths[:-1], lengths[1:])
    ratio = np.maximum(lengths[:-1], lengths[1:]) / short
    if angle_threshold is not None:  # the paper's rule: the whole turning angle is judged
        excess, unexplained = theta, np.ones(m - 2, dtype=bool)
    else:
        excess, unexplained = excess_turning(p, tol)
    eps_theta, _ = corner_thresholds(tol, short, excess, min_ratio=min_ratio)
    # eq. (1) at the turning that is both there and unexplained: a collinear vertex, or a
    # smooth curve's vertex at any length ratio, never splits
    _, eps_rl = corner_thresholds(tol, short, np.minimum(theta, excess), min_ratio=min_ratio)
    if angle_threshold is not None:
        eps_theta = np.full_like(theta, angle_threshold)
    if ratio_threshold is not None:
        eps_rl = np.full_like(theta, ratio_threshold)
    corner = (unexplained & (excess > eps_theta)) | (theta > REVERSAL_ANGLE)
    if angle_threshold is None and judged_tol > fit_tol:
        # the chord tolerance relaxes eq. 3 for curves, never for a sharp turn that the
        # fitting tolerance alone calls a corner
        eps_fit, _ = corner_thresholds(fit_tol, short, excess, min_ratio=min_ratio)
        corner |= unexplained & (excess > SHARP_ANGLE) & (excess > eps_fit)
    by_ratio = ~corner & (ratio > eps_rl)
    cut = np.flatnonzero(corner | by_ratio) + 1
    edges = np.concatenate([[0], cut, [m - 1]])
    kinds = tuple(np.where(corner[cut - 1], "corner", "ratio").tolist())
    return Regions(np.column_stack([edges[:-1], edges[1:]]), kinds)
