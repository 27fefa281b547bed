"""DXF drawings -> core path elements (``NurbsCurve``, ``Line``, ``Arc``), in mm.

:func:`read_dxf` loads a drawing with ezdxf (imported lazily), converts every curve entity of
the modelspace into core objects and chains connected ones into paths.

Entities
--------
``SPLINE``
    Control-point splines keep their exact degree, knots, control points and weights (rational
    ones too; knots are *not* rounded to ``knot_tolerance`` as ezdxf's construction tool does).
    Fit-point-only splines go through ezdxf's construction tool (``fit_points_to_cad_cv``: cubic,
    chord parametrisation, end tangents when the entity has both), which is how CAD systems
    compute their control points. Splines with an unclamped knot vector (periodic/closed
    splines) are converted to the *clamped* representation of the same curve on its domain
    ``[t_p, t_n]`` by knot insertion at both domain ends (Boehm), so every ``NurbsCurve`` starts
    and ends at its first and last control point. A periodic spline stored the AutoCAD way, with
    ``n + 1`` knots for ``n`` control points, is first unrolled: the first ``p`` control points
    are repeated and the knot vector is extended periodically.
``LINE``
    ``Line``.
``ARC``, ``CIRCLE``
    ``Arc`` in plane G17 when the extrusion is +Z or -Z (a -Z extrusion turns the
    counter-clockwise DXF arc into a clockwise one seen from +Z); any other extrusion gives the
    exact rational quadratic ``NurbsCurve`` (one segment per quarter turn at most).
``ELLIPSE``
    Exact rational quadratic ``NurbsCurve`` (same construction). A parameter span within
    1e-6 rad of a full turn is taken as a full ellipse (some writers store 2*pi as 6.283185).
``LWPOLYLINE``, 2-D ``POLYLINE``
    ``Line`` per straight segment, ``Arc`` (or NURBS, see ARC) per bulged segment; the closing
    segment of a closed polyline included; spline-frame vertices skipped.
3-D ``POLYLINE``
    ``Line`` per segment.
``INSERT``
    Exploded with ezdxf's ``virtual_entities()`` (block transformation applied), recursively.

Everything else (text, dimensions, points, meshes, polyface/polygon meshes, hatches, rays ...)
is skipped and counted in :attr:`DxfDrawing.skipped`.

Units
-----
Coordinates are multiplied by :attr:`DxfDrawing.units_scale`, the factor to mm of the drawing's
``$INSUNITS`` (1 inch 25.4, 2 feet 304.8, 4 mm 1, 5 cm 10, 6 m 1000, ...). ``$INSUNITS`` 0
(unitless) or missing is taken as mm and said so in :attr:`DxfDrawing.notes`. ``$INSUNITS`` is
read from the file itself: ezdxf fills a missing HEADER with its own defaults (meters).

Files without ``$ACADVER``
--------------------------
ezdxf loads a file without ``$ACADVER`` as DXF R12 and then ignores every group code after the
first subclass marker of an entity, so a SPLINE's degree and flags would silently fall back to
the defaults (degree 3, flags 0). When such a file contains subclass markers (``100`` group
codes, i.e. it is really R2000 or later) ``$ACADVER AC1015`` is added before loading.

Chaining
--------
Elements are chained into paths when an end point lies within ``join_tol`` (default 1e-6 mm)
of the current path's end (or start), reversing the entity when needed. Paths are listed in
drawing order of their first entity; a path is extended at its end first (lowest drawing index
first among candidates), then at its start; a closed path is not extended. Elements are not
moved, so consecutive elements of a path may be up to ``join_tol`` apart.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from ..core.curve import NurbsCurve
from ..core.path import Arc, Line
from ..core.errors import InputError
from .geometry import chain_paths
from .tags import _LINE_RE, _prescan, check_tags
from .entities import _Ctx, _entity_chains

Element = NurbsCurve | Line | Arc

INSUNITS_TO_MM: dict[int, float] = {
    0: 1.0,  # unitless: taken as mm
    1: 25.4,  # inch
    2: 304.8,  # feet
    3: 1_609_344.0,  # mile
    4: 1.0,  # mm
    5: 10.0,  # cm
    6: 1000.0,  # m
    7: 1e6,  # km
    8: 25.4e-6,  # microinch
    9: 0.0254,  # mil
    10: 914.4,  # yard
    11: 1e-7,  # angstrom
    12: 1e-6,  # nanometer
    13: 1e-3,  # micron
    14: 100.0,  # decimeter
    15: 1e4,  # decameter
    16: 1e5,  # hectometer
    17: 1e12,  # gigameter
    21: 1_200_000.0 / 3937.0,  # US survey foot
    22: 100_000.0 / 3937.0,  # US survey inch
    23: 3_600_000.0 / 3937.0,  # US survey yard
    24: 6_336_000_000.0 / 3937.0,  # US survey mile
}
UNIT_NAMES = {0: "unitless", 1: "inch", 2: "feet", 3: "mile", 4: "mm", 5: "cm", 6: "m", 7: "km",
              8: "microinch", 9: "mil", 10: "yard", 11: "angstrom", 12: "nm", 13: "micron",
              14: "dm", 15: "dam", 16: "hm", 17: "Gm", 21: "US survey foot",
              22: "US survey inch", 23: "US survey yard", 24: "US survey mile"}



@dataclass(frozen=True)
class DxfDrawing:
    """Result of :func:`read_dxf`.

    Attributes
    ----------
    filename : str
    paths : list of list of element
        Chains of connected ``NurbsCurve`` / ``Line`` / ``Arc`` elements in mm, drawing order.
    units_scale : float
        Factor from drawing units to mm that was applied.
    insunits : int or None
        The file's ``$INSUNITS`` (None when absent).
    dxfversion : str
        DXF version as loaded (``AC1015`` etc.).
    notes : list of str
        Conversions worth knowing (units assumed, header added, full-turn ellipses, ...).
    skipped : dict
        Entity type -> count of modelspace entities that are not curves.
    """

    filename: str
    paths: list
    units_scale: float
    insunits: int | None = None
    dxfversion: str = ""
    notes: list = field(default_factory=list)
    skipped: dict = field(default_factory=dict)

    @property
    def elements(self) -> list:
        return [e for p in self.paths for e in p]

    @property
    def units(self) -> str:
        """Name of the drawing's units (``"mm"`` when ``$INSUNITS`` is absent)."""
        return "mm" if self.insunits is None else UNIT_NAMES.get(self.insunits, "?")




def _entity_line_of(e, k, handles, order):
    """Line of modelspace entity ``e``, the ``k``-th: by its handle, else by its position in
    the ENTITIES section (files without handles) when the type there agrees."""
    line = handles.get(getattr(e.dxf, "handle", None))
    if line is None and k < len(order) and order[k][0] == e.dxftype():
        line = order[k][1]
    return line


_HANDLE_IN_MESSAGE = re.compile(r"\(#([0-9A-Fa-f]+)\)")


def _load(filename):
    """(doc, $INSUNITS or None, notes, {handle: line}, [(type, line)] of the entities)."""
    import ezdxf
    from ezdxf.lldxf.const import DXFError

    try:
        with open(filename, "rb") as fh:
            data = fh.read()
    except OSError as err:
        raise InputError(filename, None, f"cannot read: {err.strerror or err}") from None
    if not data.strip():
        raise InputError(filename, None, "empty file")
    notes: list[str] = []
    offset = (0, 0)  # (first injected line, number of injected lines)
    handles: dict = {}
    order: list = []
    n_lines = None
    try:
        if data.startswith(b"AutoCAD Binary DXF"):
            doc = ezdxf.readfile(filename)
            insunits = doc.header.get("$INSUNITS") if "$INSUNITS" in doc.header else None
        else:
            try:
                text = data.decode("utf-8")
            except UnicodeDecodeError:
                text = data.decode("latin-1")
            handles, order = check_tags(filename, text)
            acadver, insunits, header_at, has_subclass, n_lines = _prescan(text)
            if acadver is None and has_subclass:
                import io

                nl = "\r\n" if "\r\n" in text[:200] else "\n"
                var = f"  9{nl}$ACADVER{nl}  1{nl}AC1015{nl}"
                lines = text.splitlines(keepends=True)
                if header_at is not None:
                    lines.insert(header_at + 1, var)
                    offset = (header_at + 2, 4)
                else:
                    lines.insert(0, f"  0{nl}SECTION{nl}  2{nl}HEADER{nl}{var}  0{nl}ENDSEC{nl}")
                    offset = (1, 10)
                notes.append("no $ACADVER but subclass markers: read as AC1015 (R2000)")
                doc = ezdxf.read(io.StringIO("".join(lines)))
            else:
                doc = ezdxf.readfile(filename)
    except DXFError as err:
        msg = str(err).strip()
        m = _LINE_RE.search(msg)
        line = None
        if m:
            line = int(m.group(1))
            if offset[1] and line >= offset[0]:
                line = max(offset[0], line - offset[1])
        else:   # ezdxf names the entity by its handle, "SPLINE(#73)": the pre-scan's line of it
            h = _HANDLE_IN_MESSAGE.search(msg)
            if h and h.group(1).upper() in {k.upper() for k in handles}:
                line = next(v for k, v in handles.items() if k.upper() == h.group(1).upper())
        msg = msg.splitlines()[0] if msg else type(err).__name__
        msg = re.sub(r"\s*near line:?\s*\d+\.?", "", msg).strip() or type(err).__name__
        raise InputError(filename, line, f"invalid DXF: {msg}") from None
    except InputError:
        raise
    except StopIteration:
        # ezdxf's tag loader ran out of tags where the structure needs more
        raise InputError(filename, n_lines, "invalid DXF: unexpected end of file") from None
    except Exception as err:  # noqa: BLE001 - ezdxf raises many kinds on broken structure
        msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        if "not a DXF file" in msg:
            msg = "not a DXF file"
        line = None
        m = _LINE_RE.search(msg)
        if m:
            line = int(m.group(1))
            msg = re.sub(r"\s*near line:?\s*\d+\.?", "", msg).strip() or type(err).__name__
        raise InputError(filename, line, f"invalid DXF: {msg}") from None
    return doc, insunits, notes, handles, order


def read_dxf(path, join_tol: float = 1e-6) -> DxfDrawing:
    """Read the curves of a DXF drawing's modelspace as core elements in mm.

    Parameters
    ----------
    path : str or os.PathLike
    join_tol : float
        End points closer than this (mm) are joined into one path.

    Raises
    ------
    InputError
        Unreadable, empty or invalid file, an inconsistent entity, or no curves in the drawing.
    """
    filename = os.fspath(path)
    doc, insunits, notes, handles, order = _load(filename)
    if insunits is None:
        scale = 1.0
        notes.append("$INSUNITS not set: coordinates taken as mm")
    elif insunits not in INSUNITS_TO_MM:
        raise InputError(filename, None, f"unsupported $INSUNITS {insunits!r}")
    else:
        scale = INSUNITS_TO_MM[insunits]
        if insunits == 0:
            notes.append("$INSUNITS 0 (unitless): coordinates taken as mm")
    ctx = _Ctx(filename, scale, handles)
    chains = []
    for k, e in enumerate(doc.modelspace()):
        ctx.where = _entity_line_of(e, k, handles, order)
        chains.extend(_entity_chains(ctx, e))
    if not chains:
        skipped = ", ".join(f"{n} {t}" for t, n in sorted(ctx.skipped.items()))
        raise InputError(filename, None,
                         "no curves in drawing" + (f" (skipped: {skipped})" if skipped else ""))
    return DxfDrawing(filename=filename, paths=chain_paths(chains, join_tol), units_scale=scale,
                      insunits=insunits if isinstance(insunits, int) else None,
                      dxfversion=doc.dxfversion, notes=notes + ctx.notes,
                      skipped=dict(ctx.skipped))
