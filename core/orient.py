"""Tool orientation stated as vectors: the dual-curve form (issue 10, item 5).

A program may state the tool orientation as a direction vector instead of machine rotary
angles (Sinumerik ``A3= B3= C3=`` under a five-axis transformation ``TRAORI``; the vector points
from the tool tip towards the tool holder, "the length of the vector is of no significance",
components not programmed in a block are zero: Sinumerik programming manual, job planning,
"Three, four and five axis transformation (TRAORI)", programming of direction vectors). Such a
chain is ``m`` tool-tip points ``(m, 3)`` (mm) and ``m`` direction vectors ``(m, 3)``.

The dual-curve form (the paper's reference [9]; Sinumerik ``ORICURVE``): besides the tip curve
``P(u)``, a second curve ``H(u)`` through points at a fixed distance ``d`` along the tool
axis, ``H_i = P_i + d v_i / |v_i|``, on the *same* knots and parameter. The fitted tool axis at
``u`` is ``(H(u) - P(u)) / |H(u) - P(u)|``; it needs no machine kinematics.

Rules chosen here
-----------------
*Vectors are normalised* (the controller ignores their length, so does the fit); a zero
vector is refused by the reader.

*The tip leads*, as for rotary axes (:mod:`nurbspost.core.rotary`): the tip is fitted by
:func:`nurbspost.core.fit.fit_chain`; ``H`` is then least squares on the tip's basis at the
tip's foot parameters ``u_i``, through both ends, to the targets ``P(u_i) + d v_i`` (the fitted
tip, so a tip error does not tilt the axis), rounded to the coordinate grid. Where a promise
fails, the median method adds a knot in the offending span to both curves (Boehm insertion
into the tip: its shape is kept, its rounding measured again).

*Corners*: steps where the vector turns by more than :data:`FLIP_DEG` or where the tip
stands while the tool turns stay G01 blocks; orientation corners are found as for rotary axes
(:func:`nurbspost.core.rotary.orientation_corners` on the vector components in degrees of arc).

*The promises* (on the rounded curves):

1. at every input point, the angle between the fitted axis at ``u_i`` and ``v_i`` is at most
   ``angle_tol`` (and the tip within ``tol``, as always);
2. between two consecutive points (parameters between their feet, sampled at 1/8 .. 7/8),
   the fitted axis is within ``angle_tol`` of the great-circle arc from ``v_i`` to
   ``v_{i+1}`` -- the path a controller's large-circle orientation interpolation (Sinumerik
   ``ORIVECT``) takes between two G1 blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .curve import NurbsCurve
from .fit import ChainFit, Quantizer, fit_chain
from .rotary import fit_work, median_knots

AXIS_DISTANCE_MM = 100.0
"""``d``: the second curve's points lie this far from the tip along the tool axis (mm). Long,
so that the coordinate grid (0.001 mm) tilts the axis by at most ~1e-5 rad (0.0005 degree)."""
FLIP_DEG = 90.0
"""A step whose vector turns by more than this stays a G01 block."""
STANDING_TIP_MM = 1e-9
BAND_SAMPLES = (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)


def unit_vectors(v) -> np.ndarray:
    """``v`` ``(m, 3)`` normalised; ValueError for a zero or non-finite vector."""
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    n = np.linalg.norm(v, axis=1)
    if not np.all(np.isfinite(n)) or np.any(n == 0):
        raise ValueError("orientation vectors must be finite and not zero")
    return v / n[:, None]


def angle_between(a, b) -> np.ndarray:
    """Angles (radians) between the rows of ``a`` and ``b`` (any lengths; atan2, accurate
    for small angles)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("...i,...i", a, b))


def arc_angle(w, a, b) -> np.ndarray:
    """Angle (radians) from the unit vectors ``w`` to the great-circle arcs from ``a`` to ``b``
    (unit vectors, row by row; ``a = b``: the angle to ``a``). The arc is the shorter one.

    >>> import numpy as np
    >>> a, b = np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])
    >>> w = np.array([[1.0, 1.0, 0.1]]) / np.linalg.norm([1, 1, 0.1])
    >>> bool(np.isclose(arc_angle(w, a, b)[0], np.arcsin(0.1 / np.sqrt(2.01))))  # to the plane
    True
    """
    w = np.asarray(w, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    to_ends = np.minimum(angle_between(w, a), angle_between(w, b))
    n = np.cross(a, b)
    nn = np.linalg.norm(n, axis=-1)
    ok = nn > 1e-12
    nh = n / np.where(ok, nn, 1.0)[..., None]
    # w's projection lies between a and b when it is on the inner side of both ends
    inside = ok & (np.einsum("...i,...i", np.cross(a, w), nh) >= 0) & \
        (np.einsum("...i,...i", np.cross(w, b), nh) >= 0)
    to_plane = np.arcsin(np.clip(np.abs(np.einsum("...i,...i", w, nh)), 0.0, 1.0))
    return np.where(inside, np.minimum(to_plane, to_ends), to_ends)


@dataclass(frozen=True, eq=False)
class DualCurve(NurbsCurve):
    """The tool-tip curve (this :class:`NurbsCurve`, XYZ in mm: three-axis consumers see the
    tip) and the second curve's control points ``axis_points`` ``(n, 3)`` (mm) on the same
    knots and weights: the tool axis at ``u`` points from ``P(u)`` to ``H(u)``."""

    axis_points: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        h = np.array(self.axis_points, dtype=float).reshape(self.n_control, 3)
        h.setflags(write=False)
        object.__setattr__(self, "axis_points", h)

    def axis_curve(self) -> NurbsCurve:
        """``H(u)``, the second curve."""
        return NurbsCurve(self.degree, self.knots, self.axis_points, self.weights)

    def full(self) -> NurbsCurve:
        """Tip and second curve as one ``(n, 6)`` NURBS."""
        return NurbsCurve(self.degree, self.knots, np.hstack([self.control_points,
                                                              self.axis_points]), self.weights)

    def orientation(self, u) -> np.ndarray:
        """Unit tool axes at the parameters ``u``."""
        f = self.full()(np.atleast_1d(np.asarray(u, dtype=float)))
        return unit_vectors(f[:, 3:] - f[:, :3])


@dataclass(frozen=True)
class DualCheck:
    tip_mm: float       # largest tip distance at the matching parameters
    angle_deg: float    # largest axis angle at the input points
    band_deg: float     # largest axis angle to the great-circle arcs between points

    def ok(self, tol: float, angle_tol: float) -> bool:
        return self.tip_mm <= tol and self.angle_deg <= angle_tol and self.band_deg <= angle_tol


def _foot_parameters(tip_curve: NurbsCurve, tip) -> np.ndarray:
    from .rotary import _foot_parameters as feet

    return feet(tip_curve, tip)


def _axis_errors(full: NurbsCurve, vec, u):
    """(per-point axis angle, per-step band angle), degrees, of the ``(n, 6)`` curve ``full``
    at the tip parameters ``u`` against the unit vectors ``vec``."""
    f = full(u)
    err = np.degrees(angle_between(f[:, 3:] - f[:, :3], vec))
    band = np.zeros(len(u) - 1)
    for s in BAND_SAMPLES:
        g = full(u[:-1] + s * (u[1:] - u[:-1]))
        w = unit_vectors(g[:, 3:] - g[:, :3])
        band = np.maximum(band, np.degrees(arc_angle(w, vec[:-1], vec[1:])))
    return err, band


def check_dual(curve: DualCurve, points, vectors, tol: float = 0.0) -> DualCheck:
    """Measure the promises of ``curve`` on ``points`` ``(m, 3)`` and ``vectors`` ``(m, 3)``
    (see the module docstring); the matching parameter of a point is the foot point of its
    tip on the tip curve."""
    pts = np.asarray(points, dtype=float)
    vec = unit_vectors(vectors)
    tipc = NurbsCurve(curve.degree, curve.knots, curve.control_points, curve.weights)
    u = _foot_parameters(tipc, pts)
    tip = float(np.linalg.norm(tipc(u) - pts, axis=1).max(initial=0.0))
    err, band = _axis_errors(curve.full(), vec, u)
    return DualCheck(tip, float(err.max(initial=0.0)), float(band.max(initial=0.0)))


def carry_axis(tip_curve: NurbsCurve, points, vectors, tol: float, angle_tol: float,
               quantizer: Quantizer, distance: float = AXIS_DISTANCE_MM, max_rounds: int = 16):
    """The second curve on the basis of the fitted (and written) ``tip_curve``: least squares
    at the tip's foot parameters, through both ends, to ``P(u_i) + distance * v_i``; then the
    median method on the spans that break a promise (a knot at the parameter of the span's
    median point, inserted into both curves). Returns ``(DualCurve or None, stats)``."""
    from scipy.interpolate import BSpline

    from .lsq import SchoenbergWhitneyError, lsq_spline

    pts = np.asarray(points, dtype=float)
    vec = unit_vectors(vectors)
    n = len(pts)
    if tip_curve.is_rational:
        return None, {"kept_g01": "rational tip curve"}
    k = tip_curve.degree
    u = _foot_parameters(tip_curve, pts)
    # repeated points (zero-length moves, same vector: a turn at a standing tip is a kept
    # step) share their parameter: the least squares takes each once
    once = np.r_[True, np.diff(u) > 0]
    if not once[-1]:                # the end point is the one written
        last = np.flatnonzero(once)[-1]
        once[last], once[-1] = False, True
    curve = tip_curve
    tip_dist = None
    stats = {}
    for rnd in range(max_rounds + 1):
        t = curve.knots
        target = curve(u) + distance * vec
        target[0] = curve.control_points[0] + distance * vec[0]
        target[-1] = curve.control_points[-1] + distance * vec[-1]
        try:
            h = lsq_spline(u[once], target[once], t, k,
                           interpolate=np.array([0, int(once.sum()) - 1]))
        except (SchoenbergWhitneyError, ValueError, np.linalg.LinAlgError):
            return None, {"kept_g01": "axis curve least squares singular"}
        hc = np.asarray(quantizer.coords(np.asarray(h.control_points, dtype=float)))
        full = NurbsCurve(k, t, np.hstack([curve.control_points, hc]))
        err, band = _axis_errors(full, vec, u)
        stats = {"max_axis_angle_deg": round(float(err.max(initial=0.0)), 5),
                 "max_axis_band_deg": round(float(band.max(initial=0.0)), 5),
                 "axis_knots_added": rnd}
        bad_pts = np.flatnonzero(err > angle_tol)
        bad_seg = np.flatnonzero(band > angle_tol)
        if bad_pts.size == 0 and bad_seg.size == 0:
            if tip_dist is None:
                tip_dist = float(curve.project(pts, u0=u)[1].max())
            stats["max_tip_error_um"] = round(1e3 * tip_dist, 3)
            return DualCurve(k, t, curve.control_points, axis_points=hc), stats
        new = median_knots(u, t, np.concatenate([u[bad_pts], u[bad_seg], u[bad_seg + 1]]),
                           quantizer)
        if not new:
            return None, {"kept_g01": "axis promise needs knots the data cannot carry", **stats}
        spl = BSpline(t, np.asarray(curve.control_points, dtype=float), k)
        for knot in new:
            spl = spl.insert_knot(knot)
        curve = NurbsCurve(k, spl.t, quantizer.coords(spl.c))
        tip_dist = float(curve.project(pts, u0=u)[1].max())
        if tip_dist > tol:
            return None, {"kept_g01": "tip out of tolerance after axis knots", **stats}
    return None, {"kept_g01": "axis curve needs too many knots", **stats}


def kept_vector_steps(points, vectors) -> np.ndarray:
    """Steps ``k -> k + 1`` that stay G01 blocks: the vector turns by more than
    :data:`FLIP_DEG`, or the tip stands while the tool turns."""
    p = np.asarray(points, dtype=float)
    v = unit_vectors(vectors)
    turn = np.degrees(angle_between(v[:-1], v[1:]))
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.flatnonzero((turn > FLIP_DEG) | ((step <= STANDING_TIP_MM) & (turn > 0)))


def fit_dual_chain(points, vectors, tol: float, angle_tol: float, *,
                   quantizer: Quantizer | None = None, distance: float = AXIS_DISTANCE_MM,
                   min_points: int = 5, on_piece=None, **fit_kw) -> ChainFit:
    """Fit a chain of tip points ``(m, 3)`` (mm) and tool vectors ``(m, 3)`` (any lengths) in
    the dual-curve form: pieces whose curves are :class:`DualCurve` (tip and second curve on
    one knot vector and parameter; see the module docstring). ``fit_kw`` goes to
    :func:`~nurbspost.core.fit.fit_chain` (method, parameters, feed, contour_tol, ...).

    Examples
    --------
    >>> import numpy as np
    >>> s = np.linspace(0, 1, 80)
    >>> tip = np.round(np.c_[40 * s, 10 * np.sin(3 * s), np.zeros_like(s)], 3)
    >>> vec = np.c_[0.3 * np.sin(2 * s), 0.2 * s, np.ones_like(s)]
    >>> fit = fit_dual_chain(tip, vec, 0.005, 0.01)
    >>> [type(c).__name__ for c in fit.curves]
    ['DualCurve']
    """
    from .rotary import orientation_corners

    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise ValueError(f"points must have shape (m, 3), got {pts.shape}")
    vec = unit_vectors(vectors)
    if len(vec) != len(pts):
        raise ValueError("one vector per point")
    if not (tol > 0 and angle_tol > 0):
        raise ValueError("tol and angle_tol must be positive")
    q = quantizer or Quantizer()
    m = len(pts)
    work: list[tuple[int, int, str]] = []
    a = 0
    for kk in list(kept_vector_steps(pts, vec)) + [m - 1]:
        kk = int(kk)
        if kk > a:
            graph = np.c_[pts[a:kk + 1], np.degrees(vec[a:kk + 1])]
            step = np.linalg.norm(np.diff(pts[a:kk + 1], axis=0), axis=1)
            cuts = (a + orientation_corners(graph, tol, angle_tol)) if np.all(step > 0) \
                else np.zeros(0, dtype=np.int64)
            edges = [a] + cuts.tolist() + [kk]
            work.extend((e0, e1, "fit") for e0, e1 in zip(edges[:-1], edges[1:]))
        if kk < m - 1:
            work.append((kk, kk + 1, "tool turns sharply or at a standing tip"))
        a = kk + 1
    def fit_range(a, b):
        return fit_chain(pts[a:b + 1], tol, quantizer=q, min_points=min_points, **fit_kw)

    def carry(p, a):
        curve, more = carry_axis(p.curve, pts[a + p.start:a + p.end + 1],
                                 vec[a + p.start:a + p.end + 1], tol, angle_tol, q, distance)
        return curve, (1e-3 * more["max_tip_error_um"] if curve is not None else 0.0), more

    return fit_work(work, fit_range, carry, min_points, on_piece)
