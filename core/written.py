"""A given curve (a drawing's spline) as a controller can take it: numbers on the writer's grid,
and how far that moves the curve.

A DXF spline comes with knots such as ``1.5707963268`` and weights such as ``0.7071067812``;
a Fanuc word takes at most 8 digits (alarm PS0003) and the house writes coordinates at the
controller's precision (3 decimals mm, 4 inch). :func:`written_curve` puts a curve on that grid
and :func:`curve_deviation` measures, both ways, how far the written curve is from the given
one, so that the caller can keep the promise (within ``tol``) or take more decimals.

Rules (the choices, for a numerical analyst to check):

* The parameter is mapped linearly onto ``[0, L]``, ``L`` the curve's length in output units
  (a linear map of the parameter leaves the curve unchanged), so that the knots' rounding to
  ``knot_decimals`` is a fixed fraction of a span of about its length: at 4 decimals a knot
  moves by at most 5e-5 of a unit of length, not 5e-5 of a whole unit parameter.
* Weights are divided by their largest (a common factor leaves a NURBS unchanged) and rounded
  to ``weight_decimals``; a weight that would round to 0 keeps the smallest positive step.
* Control points are rounded to the coordinate grid (partition of unity: the curve moves by at
  most half a step per axis from them, plus what the knots and weights moved).
"""

from __future__ import annotations

import numpy as np

from .curve import NurbsCurve

__all__ = ["written_curve", "curve_deviation"]


def written_curve(curve: NurbsCurve, *, unit_mm: float = 1.0, decimals: int = 3,
                  knot_decimals: int = 4, weight_decimals: int = 4) -> NurbsCurve:
    """``curve`` (mm) with its knots, weights and control points on the writer's grid.

    Parameters
    ----------
    curve : NurbsCurve
        The curve as given, coordinates in mm.
    unit_mm : float
        Size of the output unit in mm (25.4 for inch programs).
    decimals, knot_decimals, weight_decimals : int
        Decimals of coordinates (in output units), knots and weights.

    Examples
    --------
    >>> import numpy as np
    >>> w = np.array([1.0, np.sqrt(0.5), 1.0])
    >>> quarter = NurbsCurve(2, [0, 0, 0, np.pi / 2, np.pi / 2, np.pi / 2],
    ...                      [[10, 0, 0], [10, 10, 0], [0, 10, 0]], w)
    >>> c = written_curve(quarter)
    >>> c.knots.tolist(), c.weights.tolist()
    ([0.0, 0.0, 0.0, 15.708, 15.708, 15.708], [1.0, 0.7071, 1.0])
    >>> bool(curve_deviation(quarter, c) < 0.001)
    True
    """
    if not unit_mm > 0 or min(decimals, knot_decimals, weight_decimals) < 0:
        raise ValueError(f"unit_mm must be > 0 and decimals >= 0, got {unit_mm!r}, "
                         f"{decimals!r}, {knot_decimals!r}, {weight_decimals!r}")
    a, b = curve.domain
    length = curve.length() / unit_mm
    scale = length / (b - a) if length > 0 else 1.0 / (b - a)
    knots = np.round((np.asarray(curve.knots, dtype=float) - a) * scale, knot_decimals)
    p = curve.degree
    if not np.all(np.diff(knots[p:len(knots) - p]) >= 0) or knots[-1 - p] <= knots[p]:
        raise ValueError("the curve's knots do not stay in order on the grid")
    coords = np.round(np.asarray(curve.control_points, dtype=float) / unit_mm, decimals) * unit_mm
    if not curve.is_rational:
        return NurbsCurve(p, knots, coords)
    w = np.asarray(curve.weights, dtype=float)
    w = np.round(w / w.max(), weight_decimals)
    w = np.maximum(w, 10.0 ** -weight_decimals)
    return NurbsCurve(p, knots, coords, w)


def curve_deviation(given: NurbsCurve, written: NurbsCurve, resolution: float = 1e-4) -> float:
    """The larger of the two one-sided distances between two curves of the same parameter
    range up to a linear map (``written`` from :func:`written_curve`): samples of each (chord
    error at most ``resolution``) projected onto the other by Newton from the mapped
    parameter, plus ``resolution`` for what lies between the samples. An upper bound of the
    Hausdorff distance up to the sampling (the foot points are local minima, so a distance is
    never understated)."""
    worst = 0.0
    for one, other in ((given, written), (written, given)):
        u, pts = one.sample_by_chord(resolution)
        a, b = one.domain
        c, d = other.domain
        u0 = c + (u - a) * ((d - c) / (b - a))
        _, dist = other.project(pts[:, :other.ndim], u0)
        worst = max(worst, float(dist.max(initial=0.0)))
    return worst + resolution
