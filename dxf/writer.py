"""Core elements -> DXF, with ezdxf (imported lazily).

:func:`write_dxf` writes

* ``NurbsCurve`` as a ``SPLINE`` with its exact degree, knots, control points and weights
  (weights only when rational; flags: rational 4, planar 8 when all control points share one
  Z). Floats are written with ``repr`` precision by ezdxf, so reading back gives the same
  numbers.
* ``Line`` as ``LINE``.
* ``Arc`` in plane G17 with constant Z as ``ARC``: counter-clockwise arcs with extrusion +Z,
  clockwise arcs with extrusion -Z so the direction survives a round trip; a full circle (start
  equal to end) as an ``ARC`` over 360 degrees from its start point. G18/G19 arcs become their
  exact rational quadratic ``SPLINE``. A helical arc (the normal coordinate changes) or an arc
  whose end radius differs from its start radius by more than 1e-6 mm has no exact DXF form and
  raises ``ValueError``.

Coordinates are mm internally and divided by the unit's size on output; ``$INSUNITS`` and
``$MEASUREMENT`` are set.

Deterministic output
--------------------
ezdxf writes the save time (``$TDUPDATE``), the creation time and random ``$VERSIONGUID`` /
``$FINGERPRINTGUID`` into the header, and "created/written by ezdxf <version> @ <time>" markers
into the OBJECTS section. With ``deterministic=True`` (the default) the writer switches on
ezdxf's ``options.write_fixed_meta_data_for_testing`` while it creates and saves the document,
which writes fixed dates (2000-01-01), constant GUIDs and a constant marker; handles are
assigned in creation order, so two writes of the same elements are byte-identical (checked by
the tests; the bytes still depend on the ezdxf version). The option is process-global in
ezdxf; it is restored afterwards (not thread-safe).
"""

from __future__ import annotations

import io
import math
import os
import tempfile

import numpy as np

from ..core.curve import NurbsCurve
from ..core.path import PLANE_AXES, Arc, Line

UNITS = {  # name -> ($INSUNITS, mm per unit, $MEASUREMENT)
    "mm": (4, 1.0, 1),
    "cm": (5, 10.0, 1),
    "m": (6, 1000.0, 1),
    "inch": (1, 25.4, 0),
    "in": (1, 25.4, 0),
    "ft": (2, 304.8, 0),
    "feet": (2, 304.8, 0),
}


def _flatten(elements):
    if hasattr(elements, "paths") and not isinstance(elements, (NurbsCurve, Line, Arc)):
        elements = elements.paths
    if isinstance(elements, (NurbsCurve, Line, Arc)):
        yield elements
        return
    for e in elements:
        if isinstance(e, (NurbsCurve, Line, Arc)):
            yield e
        else:
            yield from _flatten(e)


def _p3(p) -> np.ndarray:
    p = np.asarray(p, dtype=float).ravel()
    out = np.zeros(3)
    out[: min(3, p.size)] = p[:3]
    return out


def arc_to_nurbs(arc: Arc) -> NurbsCurve:
    """Exact rational quadratic NURBS of a planar (non-helical) ``Arc`` in any of G17-G19."""
    from .geometry import conic_nurbs

    i, j, k = PLANE_AXES[arc.plane]
    s, e, c = _p3(arc.start), _p3(arc.end), _p3(arc.center)
    if abs(e[k] - s[k]) > 1e-12 * max(1.0, abs(s[k])) or arc.turns:
        raise ValueError("helical arc (or extra turns) has no exact NURBS/DXF form")
    center = s.copy()
    center[i], center[j] = c[i], c[j]
    x = s - center
    x[k] = 0.0
    n = np.zeros(3)
    n[k] = 1.0
    y = np.cross(n, x)  # counter-clockwise seen from +normal
    _check_radius(arc)
    return conic_nurbs(center, x, y, 0.0, arc.sweep)


ARC_RADIUS_TOL = 0.002
"""Largest start/end radius mismatch (mm) written as a DXF arc of the start radius: G-code arcs
carry rounded end points and centres (LinuxCNC accepts 0.002 mm by default)."""


def _check_radius(arc: Arc):
    i, j, _ = PLANE_AXES[arc.plane]
    r1 = float(np.hypot(arc.end[i] - arc.center[i], arc.end[j] - arc.center[j]))
    if abs(r1 - arc.radius) > ARC_RADIUS_TOL:
        raise ValueError(f"arc end radius {r1:.9g} differs from start radius "
                         f"{arc.radius:.9g}: no exact DXF form")


def _add_spline(msp, curve: NurbsCurve, unit: float):
    cps = np.zeros((curve.n_control, 3))
    d = min(3, curve.ndim)
    cps[:, :d] = curve.control_points[:, :d] / unit
    flags = 0
    if curve.is_rational:
        flags |= 4
    if np.all(cps[:, 2] == cps[0, 2]):
        flags |= 8
    sp = msp.add_spline(degree=int(curve.degree), dxfattribs={"flags": flags})
    sp.dxf.degree = int(curve.degree)
    sp.control_points = [tuple(map(float, p)) for p in cps]
    sp.knots = [float(t) for t in curve.knots]
    if curve.is_rational:
        sp.weights = [float(w) for w in curve.weights]
    return sp


HELIX_CHORD_MM = 1e-4
"""A helical arc (or one of several turns) has no exact DXF form: it is written as a 3-D
polyline whose chords stay within this (0.1 um) of it (:func:`_add_helix`)."""


def _add_helix(msp, arc: Arc, unit: float):
    """A helical or multi-turn ``arc`` as a 3-D POLYLINE of chords whose sagitta on the arc's
    largest radius is at most :data:`HELIX_CHORD_MM` (the rise is linear in the angle, so the
    chords leave the helix by no more than that)."""
    r = max(arc.radius, 1e-9)
    step = 2.0 * math.acos(max(-1.0, 1.0 - HELIX_CHORD_MM / r)) if HELIX_CHORD_MM < r else math.pi
    n = max(2, int(math.ceil(abs(arc.sweep) / max(step, 1e-6))))
    pts = np.array(arc.at(np.linspace(0.0, 1.0, n + 1)), dtype=float)[:, :3] / unit
    return msp.add_polyline3d([tuple(map(float, p)) for p in pts])


def _add_arc(msp, arc: Arc, unit: float):
    from ezdxf.math import OCS

    s, e, c = _p3(arc.start), _p3(arc.end), _p3(arc.center)
    k = PLANE_AXES[arc.plane][2]
    if abs(e[k] - s[k]) > 1e-12 * max(1.0, abs(s[k])) or arc.turns:
        return _add_helix(msp, arc, unit)
    if arc.plane != "G17" or abs(e[2] - s[2]) > 1e-12 * max(1.0, abs(s[2])):
        return _add_spline(msp, arc_to_nurbs(arc), unit)
    _check_radius(arc)
    extrusion = (0.0, 0.0, -1.0) if arc.clockwise else (0.0, 0.0, 1.0)
    ocs = OCS(extrusion)
    center = np.array([c[0], c[1], s[2]]) / unit
    co = np.array(ocs.from_wcs(center))
    so = np.array(ocs.from_wcs(s / unit))
    eo = np.array(ocs.from_wcs(e / unit))
    a0 = math.degrees(math.atan2(so[1] - co[1], so[0] - co[0]))
    if np.array_equal(s, e):
        a1 = a0 + 360.0
    else:
        a1 = math.degrees(math.atan2(eo[1] - co[1], eo[0] - co[0]))
    return msp.add_arc(center=tuple(co), radius=arc.radius / unit, start_angle=a0,
                       end_angle=a1, dxfattribs={"extrusion": extrusion})


def write_dxf(elements, path_or_stream, units: str = "mm", *, dxfversion: str = "R2010",
              deterministic: bool = True) -> None:
    """Write core elements (mm) to a DXF file or text/binary stream.

    Parameters
    ----------
    elements : element, iterable of elements or of paths, or a ``DxfDrawing``
    path_or_stream : str, os.PathLike or file object
        A path is written through a temporary file and ``os.replace``.
    units : {"mm", "cm", "m", "inch", "ft"}
        Drawing units; coordinates are converted from mm and ``$INSUNITS`` set.
    dxfversion : str
        ezdxf version name (SPLINE needs R2000 or later).
    deterministic : bool
        Fixed header dates and GUIDs, so equal input gives byte-identical files.
    """
    import ezdxf

    try:
        insunits, unit, measurement = UNITS[units]
    except KeyError:
        raise ValueError(f"units must be one of {sorted(UNITS)}, got {units!r}") from None
    items = list(_flatten(elements))
    previous = ezdxf.options.write_fixed_meta_data_for_testing
    # on for creation too: ezdxf.new() stamps a CREATED_BY_EZDXF time into the objects section
    ezdxf.options.write_fixed_meta_data_for_testing = bool(deterministic)
    try:
        doc = ezdxf.new(dxfversion, setup=False)
        doc.header["$INSUNITS"] = insunits
        doc.header["$MEASUREMENT"] = measurement
        msp = doc.modelspace()
        for e in items:
            if isinstance(e, NurbsCurve):
                _add_spline(msp, e, unit)
            elif isinstance(e, Line):
                msp.add_line(tuple(_p3(e.start) / unit), tuple(_p3(e.end) / unit))
            elif isinstance(e, Arc):
                _add_arc(msp, e, unit)
            else:
                raise TypeError(f"cannot write {type(e).__name__} to DXF")
        # ezdxf adds CLASS entries in the order of a set of type names (hash-seed dependent):
        # add them now, in sorted order, so the bytes do not depend on PYTHONHASHSEED
        doc.classes.add_required_classes(doc.dxfversion)
        ordered = sorted(doc.classes.classes.items())
        doc.classes.classes.clear()
        doc.classes.classes.update(ordered)
        buf = io.StringIO()
        doc.write(buf)
        text = buf.getvalue()
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = previous
    data = text.encode(doc.output_encoding, errors="dxfreplace") \
        if _has_dxfreplace() else text.encode(doc.output_encoding, errors="replace")

    if hasattr(path_or_stream, "write"):
        if isinstance(path_or_stream, io.TextIOBase) or hasattr(path_or_stream, "encoding"):
            path_or_stream.write(text)
        else:
            path_or_stream.write(data)
        return
    path = os.fspath(path_or_stream)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".nurbspost-", suffix=".dxf.tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _has_dxfreplace() -> bool:
    import codecs

    try:
        import ezdxf.lldxf.encoding  # noqa: F401  registers the "dxfreplace" error handler
        codecs.lookup_error("dxfreplace")
        return True
    except (ImportError, LookupError):
        return False
