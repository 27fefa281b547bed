"""DXF entities -> core elements (one converter per entity type; INSERTs exploded recursively).

Part of :mod:`.reader`."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ..core.curve import NurbsCurve
from ..core.path import Arc, Line
from ..core.errors import InputError

from .geometry import clamped, conic_nurbs


_PLANE_TOL = 1e-10  # |extrusion x|, |extrusion y| below this: the XY plane
_FULL_TURN_TOL = 1e-6  # rad: ellipse parameter spans this close to 2 pi are full
_MAX_INSERT_DEPTH = 16


# ------------------------------------------------------------------------------------------
# entity conversion
# ------------------------------------------------------------------------------------------
class _Ctx:
    def __init__(self, filename, scale, entity_lines=None):
        self.filename = filename
        self.scale = scale
        self.notes: list[str] = []
        self.skipped: Counter = Counter()
        self.entity_lines = entity_lines or {}
        self.where = None          # line of the modelspace entity being converted

    def error(self, entity, message):
        h = getattr(entity.dxf, "handle", None)
        line = self.entity_lines.get(h, self.where)
        return InputError(self.filename, line, f"{entity.dxftype()} #{h}: {message}")


def _vec(v, ctx=None, entity=None, what="point") -> np.ndarray:
    """A DXF point or vector as a float array of 3; a missing or non-finite one is an
    :class:`InputError` of ``entity`` (when given)."""
    try:
        out = np.array([float(v[0]), float(v[1]), float(v[2]) if len(v) > 2 else 0.0])
    except (TypeError, IndexError, ValueError):
        if ctx is None:
            raise
        raise ctx.error(entity, f"missing or invalid {what}") from None
    if ctx is not None and not np.all(np.isfinite(out)):
        raise ctx.error(entity, f"{what} is not finite: {out.tolist()}")
    if ctx is not None and what not in _DIRECTIONS:
        _in_range(ctx, entity, out, what)
    return out


MAX_COORDINATE_MM = 1e9
"""Largest coordinate (mm, after the drawing's unit) a drawing may hold: 1000 km, far beyond
any machine; a larger one (a corrupt file, 1e308) would overflow the curve's length and the
writer's grid, so it is an input error."""

_DIRECTIONS = ("extrusion",)


def _in_range(ctx, entity, values, what) -> None:
    big = float(np.max(np.abs(values), initial=0.0)) * ctx.scale
    if not big <= MAX_COORDINATE_MM:
        raise ctx.error(entity, f"{what} out of range: |coordinate| {big:g} mm > "
                                f"{MAX_COORDINATE_MM:g} mm")


def _circular(ctx, ocs, center_ocs, r, a0, sweep):
    """Arc about ``center_ocs`` (OCS) from angle ``a0`` over signed ``sweep`` (rad, positive
    counter-clockwise about the extrusion). G17 ``Arc`` when the extrusion is +-Z, else NURBS."""
    s = ctx.scale
    c = _vec(ocs.to_wcs(center_ocs)) * s
    ux = _vec(ocs.ux)
    uy = _vec(ocs.uy)
    uz = _vec(ocs.uz)
    r = r * s
    full = abs(abs(sweep) - 2 * math.pi) < 1e-12
    if abs(uz[0]) < _PLANE_TOL and abs(uz[1]) < _PLANE_TOL:
        start = c + r * (math.cos(a0) * ux + math.sin(a0) * uy)
        a1 = a0 + sweep
        end = start if full else c + r * (math.cos(a1) * ux + math.sin(a1) * uy)
        ccw_about_extrusion = sweep > 0
        clockwise = ccw_about_extrusion if uz[2] < 0 else not ccw_about_extrusion
        center = np.array([c[0], c[1], start[2]])
        return Arc(start, end, center, "G17", clockwise)
    return conic_nurbs(c, r * ux, r * uy, a0, sweep)


def _spline(ctx, e):
    ncp = e.control_point_count()
    nfit = e.fit_point_count()
    try:
        if ncp:
            p = int(e.dxf.degree)
            knots = np.array(list(e.knots), dtype=float)
            cps = np.array(e.control_points, dtype=float).reshape(-1, 3)
            weights = np.array(list(e.weights), dtype=float)
            if weights.size == 0 or np.all(weights == 1.0):
                weights = None
            elif weights.size != ncp:
                raise ctx.error(e, f"{weights.size} weights for {ncp} control points")
            if knots.size == 0:
                from ezdxf.math import open_uniform_knot_vector

                knots = np.array(open_uniform_knot_vector(ncp, p + 1), dtype=float)
                ctx.notes.append(f"SPLINE #{e.dxf.handle}: no knots, open uniform knots used")
            elif knots.size == ncp + 1 and knots.size != ncp + p + 1 and e.dxf.flags & 2:
                knots, cps, weights = _unroll_periodic(p, knots, cps, weights)
                ctx.notes.append(f"SPLINE #{e.dxf.handle}: periodic with n + 1 knots, unrolled")
            if knots.size != ncp + p + 1 and knots.size != cps.shape[0] + p + 1:
                raise ctx.error(e, f"{knots.size} knots for {ncp} control points of degree {p} "
                                   f"(need {ncp + p + 1})")
        elif nfit:
            if nfit < 2:
                raise ctx.error(e, "a single fit point")
            bs = e.construction_tool()
            p = int(bs.degree)
            knots = np.array(list(bs.knots()), dtype=float)
            cps = np.array(bs.control_points, dtype=float).reshape(-1, 3)
            weights = np.array(list(bs.weights()), dtype=float) if bs.is_rational else None
        else:
            ctx.skipped["SPLINE (no points)"] += 1
            return []
        _in_range(ctx, e, cps, "control point")
        curve = NurbsCurve(p, knots, cps * ctx.scale, weights)
    except InputError:
        raise
    except (ValueError, ZeroDivisionError, ArithmeticError) as err:
        raise ctx.error(e, str(err)) from None
    return [clamped(curve)]


def _unroll_periodic(p, knots, cps, weights):
    n = cps.shape[0]
    period = knots[n] - knots[0]
    j = np.arange(n + 2 * p + 1) - p
    ext = knots[np.mod(j, n)] + period * np.floor_divide(j, n)
    idx = np.arange(n + p) % n
    return ext, cps[idx], None if weights is None else weights[idx]


def _line(ctx, e):
    a = _vec(e.dxf.start, ctx, e, "start point") * ctx.scale
    b = _vec(e.dxf.end, ctx, e, "end point") * ctx.scale
    if np.array_equal(a, b):
        ctx.skipped["LINE (zero length)"] += 1
        return []
    return [Line(a, b)]


def _ocs(ctx, e):
    """The entity's object coordinate system; a zero or non-finite extrusion is an error."""
    from ezdxf.math import OCS

    z = _vec(e.dxf.extrusion, ctx, e, "extrusion")
    if not np.linalg.norm(z) > 0:
        raise ctx.error(e, "zero extrusion vector")
    return OCS(z)


def _arc(ctx, e, full=False):
    r = float(e.dxf.radius)
    if not r > 0:
        ctx.skipped[f"{e.dxftype()} (zero radius)"] += 1
        return []
    ocs = _ocs(ctx, e)
    center = _vec(e.dxf.center, ctx, e, "center")
    if full:
        a0, sweep = 0.0, 2 * math.pi
    else:
        a0 = math.radians(float(e.dxf.start_angle))
        sweep_deg = (float(e.dxf.end_angle) - float(e.dxf.start_angle)) % 360.0
        if sweep_deg < 1e-12:
            sweep_deg = 360.0
        sweep = 2 * math.pi if sweep_deg == 360.0 else math.radians(sweep_deg)
    return [_circular(ctx, ocs, center, r, a0, sweep)]


def _ellipse(ctx, e):
    c = _vec(e.dxf.center, ctx, e, "center") * ctx.scale
    x = _vec(e.dxf.major_axis, ctx, e, "major axis") * ctx.scale
    ratio = float(e.dxf.ratio)
    extrusion = _vec(e.dxf.extrusion, ctx, e, "extrusion")
    if not (np.linalg.norm(x) > 0 and ratio != 0 and np.linalg.norm(extrusion) > 0):
        # ezdxf's minor axis would divide by zero (a point, or no plane)
        ctx.skipped["ELLIPSE (degenerate)"] += 1
        return []
    y = _vec(e.minor_axis, ctx, e, "minor axis") * ctx.scale
    if not (np.linalg.norm(x) > 0 and np.linalg.norm(y) > 0):
        ctx.skipped["ELLIPSE (degenerate)"] += 1
        return []
    t0 = float(e.dxf.start_param)
    span = float(e.dxf.end_param) - t0
    span = span % (2 * math.pi) if not 0 < span <= 2 * math.pi else span
    if span < 1e-12 or abs(span - 2 * math.pi) < _FULL_TURN_TOL:
        if 1e-12 <= abs(span - 2 * math.pi) < _FULL_TURN_TOL:
            ctx.notes.append(f"ELLIPSE #{e.dxf.handle}: parameter span {span:.9g} taken as a "
                             "full turn")
        span = 2 * math.pi
    return [conic_nurbs(c, x, y, t0, span)]


def _bulge_segments(ctx, ocs, pts, bulges, closed):
    """Elements of a polyline given by OCS vertices (x, y, z) and bulges."""
    out = []
    n = len(pts)
    last = n if closed else n - 1
    for i in range(last):
        p0 = np.asarray(pts[i], dtype=float)
        p1 = np.asarray(pts[(i + 1) % n], dtype=float)
        b = float(bulges[i])
        if np.array_equal(p0[:2], p1[:2]) and p0[2] == p1[2]:
            continue
        if b == 0.0 or np.array_equal(p0[:2], p1[:2]):
            a = _vec(ocs.to_wcs(p0)) * ctx.scale
            z = _vec(ocs.to_wcs(p1)) * ctx.scale
            out.append(Line(a, z))
            continue
        sweep = 4.0 * math.atan(b)
        v = p1[:2] - p0[:2]
        chord = float(np.hypot(v[0], v[1]))
        normal = np.array([-v[1], v[0]]) / chord
        h = (chord / 2.0) / math.tan(sweep / 2.0)
        c2 = (p0[:2] + p1[:2]) / 2.0 + h * normal
        r = float(np.hypot(*(p0[:2] - c2)))
        a0 = math.atan2(p0[1] - c2[1], p0[0] - c2[0])
        el = _circular(ctx, ocs, (c2[0], c2[1], p0[2]), r, a0, sweep)
        # land exactly on the vertices
        a = _vec(ocs.to_wcs(p0)) * ctx.scale
        z = _vec(ocs.to_wcs(p1)) * ctx.scale
        if isinstance(el, Arc):
            el = Arc(a, z, el.center, el.plane, el.clockwise)
        out.append(el)
    return out


def _lwpolyline(ctx, e):
    elev = float(e.dxf.elevation)
    pts, bulges = [], []
    for x, y, b in e.get_points("xyb"):
        pts.append((float(x), float(y), elev))
        bulges.append(float(b))
    if len(pts) < 2:
        ctx.skipped["LWPOLYLINE (< 2 vertices)"] += 1
        return []
    return _bulge_segments(ctx, _ocs(ctx, e), pts, bulges, bool(e.closed))


def _polyline(ctx, e):
    mode = e.get_mode()
    if mode not in ("AcDb2dPolyline", "AcDb3dPolyline"):
        ctx.skipped[f"POLYLINE ({mode})"] += 1
        return []
    verts = [v for v in e.vertices if not (int(v.dxf.flags) & 16)]  # 16: spline frame point
    if len(verts) < 2:
        ctx.skipped["POLYLINE (< 2 vertices)"] += 1
        return []
    closed = bool(e.is_closed)
    if mode == "AcDb3dPolyline":
        pts = [_vec(v.dxf.location, ctx, v, "location") * ctx.scale for v in verts]
        if closed:
            pts.append(pts[0])
        return [Line(a, b) for a, b in zip(pts[:-1], pts[1:]) if not np.array_equal(a, b)]
    elev = float(_vec(e.dxf.elevation, ctx, e, "elevation")[2])
    pts = [tuple(_vec(v.dxf.location, ctx, v, "location")[:2]) + (elev,) for v in verts]
    bulges = [float(v.dxf.bulge) for v in verts]
    return _bulge_segments(ctx, _ocs(ctx, e), pts, bulges, closed)


_CONVERTERS = {
    "LINE": _line,
    "ARC": _arc,
    "CIRCLE": lambda ctx, e: _arc(ctx, e, full=True),
    "ELLIPSE": _ellipse,
    "SPLINE": _spline,
    "LWPOLYLINE": _lwpolyline,
    "POLYLINE": _polyline,
}


def _entity_chains(ctx, e, depth=0):
    """Chains (lists of connected elements) of one entity."""
    t = e.dxftype()
    if t == "INSERT":
        if depth >= _MAX_INSERT_DEPTH:
            raise ctx.error(e, f"block references nested deeper than {_MAX_INSERT_DEPTH}")
        try:
            virtual = list(e.virtual_entities())
        except Exception as err:  # ezdxf raises various errors for broken blocks
            raise ctx.error(e, f"cannot explode block {e.dxf.get('name')!r}: {err}") from None
        chains = []
        for v in virtual:
            chains.extend(_entity_chains(ctx, v, depth + 1))
        return chains
    conv = _CONVERTERS.get(t)
    if conv is None:
        ctx.skipped[t] += 1
        return []
    try:
        elements = conv(ctx, e)
    except InputError:
        raise
    except (ValueError, ArithmeticError, TypeError, IndexError, KeyError) as err:
        # values ezdxf accepted but its accessors or the geometry cannot use (a degenerate
        # vector, an integer out of range, a missing attribute): the entity is invalid
        msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ctx.error(e, f"invalid entity: {msg}") from None
    if not elements:
        return []
    if t in ("LWPOLYLINE", "POLYLINE"):
        return [elements]
    return [[el] for el in elements]
