"""DXF reader and writer: real drawings (tests/data/dxf, MIT, see ATTRIBUTION.md), synthetic
drawings made with ezdxf, round trips and error reporting."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest

import ezdxf  # a hard dependency of nurbspost: its absence is a failure, not a skip

from nurbspost.core.curve import NurbsCurve  # noqa: E402
from nurbspost.core.path import Arc, Line  # noqa: E402
from nurbspost.dxf.geometry import clamped, conic_nurbs, reversed_element  # noqa: E402
from nurbspost.dxf.reader import DxfDrawing, read_dxf  # noqa: E402
from nurbspost.dxf.writer import arc_to_nurbs, write_dxf  # noqa: E402
from nurbspost.gcode.errors import InputError  # noqa: E402

DATA = Path(__file__).parent / "data" / "dxf"
CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus" / "dxf"
DRAWINGS = sorted(DATA.glob("*.dxf"))


def _raw_splines(path):
    """(degree, knots, control points, weights) straight from ezdxf, for comparison."""
    doc = ezdxf.readfile(path)
    out = []
    for e in doc.modelspace().query("SPLINE"):
        out.append((e.dxf.degree, np.array(list(e.knots)), np.array(e.control_points),
                    np.array(list(e.weights))))
    return out


def _new_doc(insunits=4):
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = insunits
    return doc


def _save(doc, tmp_path, name="t.dxf"):
    p = tmp_path / name
    doc.saveas(p)
    return p


def _dense_distance(curve_pts, other_pts):
    """Max over ``curve_pts`` of the distance to the nearest of ``other_pts``."""
    from scipy.spatial import cKDTree

    return float(cKDTree(other_pts).query(curve_pts)[0].max())


def _sample(e, n=2001):
    if isinstance(e, NurbsCurve):
        return e(np.linspace(*e.domain, n))
    if isinstance(e, Arc):
        return e.at(np.linspace(0, 1, n))
    return e.start + (e.end - e.start) * np.linspace(0, 1, n)[:, None]


# ------------------------------------------------------------------------------------------
# the real drawings
# ------------------------------------------------------------------------------------------
def test_data_files_present_with_attribution():
    names = {p.name for p in DRAWINGS}
    assert names == {"dxfparser__arcs-as-splines.dxf", "dxfparser__ellipse.dxf",
                     "dxfparser__polylines.dxf", "dxfparser__splines.dxf",
                     "ezdxf__no_layouts.dxf", "ezdxf__uncommon.dxf"}
    text = (DATA / "ATTRIBUTION.md").read_text()
    for n in names:
        assert n in text
    assert "MIT" in text and "0df7a37a" in text and "5ffc6907" in text


@pytest.mark.parametrize("path", DRAWINGS, ids=lambda p: p.name)
def test_every_drawing_reads(path):
    d = read_dxf(path)
    assert isinstance(d, DxfDrawing)
    assert d.paths and all(d.paths)
    for p in d.paths:
        for e in p:
            assert isinstance(e, (NurbsCurve, Line, Arc))
            if isinstance(e, NurbsCurve):
                assert e.ndim == 3
                # clamped: the curve starts and ends on its end control points
                assert np.allclose(e.start, e.control_points[0], atol=1e-9)
                assert np.allclose(e.end, e.control_points[-1], atol=1e-9)
        # consecutive elements of a path are joined within join_tol
        for a, b in zip(p[:-1], p[1:]):
            ea = a.end if not isinstance(a, NurbsCurve) else a.control_points[-1]
            sb = b.start if not isinstance(b, NurbsCurve) else b.control_points[0]
            assert np.linalg.norm(ea - sb) <= 1e-6


@pytest.mark.skipif(not CORPUS.is_dir(), reason="shared corpus not available")
def test_every_corpus_drawing_reads():
    files = sorted(CORPUS.glob("*.dxf"))
    assert files
    for f in files:
        assert read_dxf(f).paths


def test_arcs_as_splines_rational_quadratic():
    path = DATA / "dxfparser__arcs-as-splines.dxf"
    d = read_dxf(path)
    assert [len(p) for p in d.paths] == [1, 1, 1]
    curves = d.elements
    assert all(isinstance(c, NurbsCurve) and c.degree == 2 and c.is_rational for c in curves)
    # the file's degree is 2; ezdxf alone would read this HEADER-less file as R12 and miss it
    assert any("AC1015" in n for n in d.notes)
    assert [c.n_control for c in curves] == [9, 9, 3]
    assert np.isclose(curves[0].weights[1], 0.7071067811865476, rtol=0, atol=0)
    assert np.allclose(curves[0].knots, [0, 0, 0, 17.27875959474386, 17.27875959474386,
                                         34.55751918948772, 34.55751918948772,
                                         51.83627878423158, 51.83627878423158,
                                         69.11503837897544, 69.11503837897544,
                                         69.11503837897544], rtol=0, atol=0)
    assert d.insunits is None and d.units_scale == 1.0
    assert any("$INSUNITS not set" in n for n in d.notes)
    # the two full ones are circles: constant distance to the centre
    for c, centre in ((curves[0], (201.3461153580332, 180.0700474977344)),
                      (curves[1], (201.3461153580332, 243.2413398582423))):
        pts = c(np.linspace(*c.domain, 5001))
        r = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
        assert r.max() - r.min() < 1e-9 * r.mean()
        assert np.allclose(c.start, c.end, atol=1e-9)


def test_splines_fit_and_control_points():
    path = DATA / "dxfparser__splines.dxf"
    d = read_dxf(path)
    a, b = d.elements
    assert a.degree == 3 and a.n_control == 5 and not a.is_rational
    assert np.allclose(a.knots, [0, 0, 0, 0, 1547.322808138777, 5019.938770381674,
                                 5019.938770381674, 5019.938770381674, 5019.938770381674])
    assert np.allclose(a.control_points[-1], [4994.861260930288, 329.5329955163307, 0.0])
    assert b.degree == 3 and b.n_control == 22 and b.knots.size == 26


def test_no_layouts_cm_units_and_closed_splines():
    path = DATA / "ezdxf__no_layouts.dxf"
    d = read_dxf(path)
    assert d.insunits == 5 and d.units_scale == 10.0 and d.units == "cm"
    raw = _raw_splines(path)
    assert len(d.elements) == len(raw) == 2
    for c, (p, t, cp, w) in zip(d.elements, raw):
        assert c.degree == p
        assert np.array_equal(c.knots, t)
        assert np.allclose(c.control_points, 10.0 * cp, rtol=1e-15, atol=0)
        assert np.allclose(c.start, c.end)  # closed outlines


def test_ellipses_exact():
    path = DATA / "dxfparser__ellipse.dxf"
    d = read_dxf(path)
    assert len(d.elements) == 2
    doc = ezdxf.readfile(path)
    for c, e in zip(d.elements, doc.modelspace().query("ELLIPSE")):
        assert isinstance(c, NurbsCurve) and c.degree == 2
        centre = np.array(e.dxf.center)
        x = np.array(e.dxf.major_axis)
        y = np.array(e.minor_axis)
        pts = c(np.linspace(*c.domain, 4001)) - centre
        # coordinates in the (major, minor) frame lie on the unit circle
        coef = np.linalg.lstsq(np.stack([x, y], axis=1), pts.T, rcond=None)[0]
        assert np.abs(np.hypot(coef[0], coef[1]) - 1.0).max() < 1e-12
        assert np.allclose(c.start, c.end, atol=1e-12)  # 6.283185 taken as a full turn
    assert sum("full turn" in n for n in d.notes) == 2


def test_polylines_3d():
    d = read_dxf(DATA / "dxfparser__polylines.dxf")
    assert [len(p) for p in d.paths] == [6, 49, 16, 63, 39, 9, 18, 13, 39, 9, 27, 16]
    assert all(isinstance(e, Line) for e in d.elements)


def test_uncommon_inch_drawing():
    path = DATA / "ezdxf__uncommon.dxf"
    d = read_dxf(path)
    assert d.insunits == 1 and d.units_scale == 25.4
    kinds = {type(e).__name__ for e in d.elements}
    assert kinds == {"Line", "Arc", "NurbsCurve"}
    assert d.skipped.get("MTEXT") == 19 and d.skipped.get("DIMENSION") == 13
    # the CIRCLE: a full G17 arc of radius 3.0894 inch
    circles = [e for e in d.elements if isinstance(e, Arc) and np.array_equal(e.start, e.end)]
    assert len(circles) == 1
    assert math.isclose(circles[0].radius, 3.089400503595103 * 25.4, rel_tol=1e-12)
    assert math.isclose(abs(circles[0].sweep), 2 * math.pi)
    # the ARC entity (356.52 -> 83.35 deg ccw)
    doc = ezdxf.readfile(path)
    arc_e = doc.modelspace().query("ARC")[0]
    arcs = [e for e in d.elements if isinstance(e, Arc)
            and math.isclose(e.radius, arc_e.dxf.radius * 25.4, rel_tol=1e-12)]
    assert len(arcs) == 1
    a = arcs[0]
    ends = {tuple(np.round(a.start, 9)), tuple(np.round(a.end, 9))}
    want = {tuple(np.round(np.array(arc_e.start_point) * 25.4, 9)),
            tuple(np.round(np.array(arc_e.end_point) * 25.4, 9))}
    assert ends == want
    assert math.isclose(abs(a.sweep), math.radians((83.3492284229289 - 356.5228100428614) % 360))
    # the fit+control point spline keeps its control points
    (sp,) = [e for e in d.elements if isinstance(e, NurbsCurve)]
    assert sp.n_control == 14 and sp.degree == 3


# ------------------------------------------------------------------------------------------
# synthetic drawings
# ------------------------------------------------------------------------------------------
def test_lines_arcs_extrusions(tmp_path):
    doc = _new_doc()
    msp = doc.modelspace()
    msp.add_line((0, 0, 0), (10, 0, 0))
    msp.add_arc((0, 20), 5, 0, 90)  # ccw seen from +Z
    msp.add_arc((0, 40), 5, 0, 90, dxfattribs={"extrusion": (0, 0, -1)})  # cw seen from +Z
    msp.add_arc((0, 0, 0), 5, 30, 120, dxfattribs={"extrusion": (1, 0, 0)})  # YZ plane
    msp.add_circle((50, 50), 2.5)
    msp.add_circle((0, 0), 3, dxfattribs={"extrusion": (0, 1, 1)})
    p = _save(doc, tmp_path)
    d = read_dxf(p)
    els = d.elements
    assert [type(e).__name__ for e in els] == ["Line", "Arc", "Arc", "NurbsCurve", "Arc",
                                               "NurbsCurve"]
    ents = list(ezdxf.readfile(p).modelspace())
    a_ccw, a_cw = els[1], els[2]
    assert not a_ccw.clockwise and a_cw.clockwise
    for el, ent in ((a_ccw, ents[1]), (a_cw, ents[2]), (els[3], ents[3])):
        assert np.allclose(_start(el), np.array(ent.start_point), atol=1e-12)
        assert np.allclose(_end(el), np.array(ent.end_point), atol=1e-12)
        mid = np.array(list(ent.vertices([(ent.dxf.start_angle + ent.dxf.end_angle) / 2]))[0])
        pts = _sample(el, 20001)
        assert np.linalg.norm(pts - mid, axis=1).min() < 1e-3
        # every point on the circle of the entity
        c = np.array(ezdxf.math.OCS(ent.dxf.extrusion).to_wcs(ent.dxf.center))
        assert np.abs(np.linalg.norm(pts - c, axis=1) - 5).max() < 1e-12
    circ = els[4]
    assert np.array_equal(circ.start, circ.end) and math.isclose(circ.radius, 2.5)
    tilted = els[5]
    pts = _sample(tilted, 4001)
    n = np.array([0, 1, 1]) / math.sqrt(2)
    assert np.abs(pts @ n).max() < 1e-12
    assert np.abs(np.linalg.norm(pts, axis=1) - 3).max() < 1e-12


def _start(e):
    return e.start if not isinstance(e, NurbsCurve) else e.start


def _end(e):
    return e.end if not isinstance(e, NurbsCurve) else e.end


def test_lwpolyline_bulges(tmp_path):
    doc = _new_doc()
    msp = doc.modelspace()
    # square with a ccw half circle, a cw quarter-ish bulge, closed
    pts = [(0, 0, 0.0), (10, 0, 1.0), (10, 10, -0.5), (0, 10, 0.0)]
    msp.add_lwpolyline(pts, format="xyb", close=True, dxfattribs={"elevation": 2.0})
    msp.add_lwpolyline([(0, 0, 0.5), (5, 0, 0)], format="xyb",
                       dxfattribs={"extrusion": (0, 0, -1)})
    d = read_dxf(_save(doc, tmp_path))
    assert len(d.paths) == 2
    p = d.paths[0]
    assert [type(e).__name__ for e in p] == ["Line", "Arc", "Arc", "Line"]
    assert np.allclose(p[-1].end, [0, 0, 2.0])  # closing segment, at the elevation
    for (x0, y0, b), (x1, y1, _), el in zip(pts, pts[1:] + pts[:1], p):
        if b == 0:
            continue
        p0, p1 = np.array([x0, y0]), np.array([x1, y1])
        v = p1 - p0
        left = np.array([-v[1], v[0]]) / np.linalg.norm(v)
        sag_mid = (p0 + p1) / 2 - left * b * np.linalg.norm(v) / 2  # bulge = 2 sagitta / chord
        assert np.allclose(el.at(0.5)[:2], sag_mid, atol=1e-12)
        assert el.clockwise == (b < 0)
        assert math.isclose(abs(el.sweep), 4 * math.atan(abs(b)))
        assert np.allclose(el.at(np.linspace(0, 1, 5))[:, 2], 2.0)
    (q,) = d.paths[1]
    # extrusion -Z mirrors x: OCS (0,0)->(5,0) is WCS (0,0)->(-5,0); ccw in OCS = cw from +Z
    assert np.allclose(q.start, [0, 0, 0]) and np.allclose(q.end, [-5, 0, 0])
    assert q.clockwise
    assert np.allclose(q.at(0.5)[:2], [-2.5, -0.5 * 2.5], atol=1e-12)


def test_polyline_2d_and_3d(tmp_path):
    doc = _new_doc()
    msp = doc.modelspace()
    pl = msp.add_polyline2d([(0, 0), (10, 0), (10, 10)], format="xy")
    pl.vertices[0].dxf.bulge = 1.0
    msp.add_polyline3d([(50, 0, 0), (51, 1, 1), (52, 0, 3)], close=True)
    d = read_dxf(_save(doc, tmp_path))
    a, b = d.paths
    assert [type(e).__name__ for e in a] == ["Arc", "Line"]
    assert math.isclose(a[0].radius, 5.0) and not a[0].clockwise
    assert np.allclose(a[0].at(0.5), [5, -5, 0])
    assert [type(e).__name__ for e in b] == ["Line"] * 3
    assert np.allclose(b[-1].end, [50, 0, 0]) and np.allclose(b[1].end, [52, 0, 3])


def test_fit_point_spline_uses_construction_tool(tmp_path):
    doc = _new_doc()
    fit = [(0, 0, 0), (10, 5, 0), (20, -3, 1), (30, 0, 0)]
    sp = doc.modelspace().add_spline(fit)
    tool = sp.construction_tool()
    d = read_dxf(_save(doc, tmp_path))
    (c,) = d.elements
    assert c.degree == 3
    assert np.allclose(c.control_points, np.array(tool.control_points), atol=1e-12)
    # passes through the fit points
    assert _dense_distance(np.array(fit, float), c(np.linspace(*c.domain, 200001))) < 1e-3


def test_periodic_spline_clamped(tmp_path):
    doc = _new_doc()
    cps = [(0, 0, 0), (10, 0, 0), (12, 8, 0), (4, 12, 0), (-3, 6, 0)]
    sp = doc.modelspace().add_spline()
    sp.set_closed(cps, degree=3)  # uniform unclamped knots, first 3 points repeated
    p = _save(doc, tmp_path)
    tool = sp.construction_tool()
    (c,) = read_dxf(p).elements
    k = c.knots
    assert k[0] == k[3] and k[-1] == k[-4]  # clamped
    assert np.allclose(c.start, c.end, atol=1e-12)  # closed
    t0, t1 = tool.knots()[3], tool.knots()[-4]
    u = np.linspace(t0, t1, 1001)
    ref = np.array([tool.point(x) for x in u])
    assert np.allclose(c(u), ref, atol=1e-12)  # same parametrisation, same curve


def test_clamped_rational_unclamped_curve():
    rng = np.random.default_rng(3)
    p = 3
    cps = rng.normal(size=(9, 3))
    w = rng.uniform(0.5, 2.0, 9)
    t = np.cumsum(rng.uniform(0.2, 1.0, 9 + p + 1))
    c = NurbsCurve(p, t, cps, w)
    cc = clamped(c)
    assert cc.domain == pytest.approx(c.domain, abs=0)
    u = np.linspace(*c.domain, 777)
    assert np.allclose(cc(u), c(u), atol=1e-12)
    assert np.allclose(cc.control_points[0], c.start) and np.allclose(cc.control_points[-1], c.end)
    r = reversed_element(cc)
    assert np.allclose(r(r.domain[0] + r.domain[1] - u), cc(u), atol=1e-12)


def test_autocad_periodic_layout(tmp_path):
    """A periodic SPLINE with n + 1 knots for n control points (AutoCAD's periodic layout)."""
    cps = [(0, 0, 0), (10, 0, 0), (12, 8, 0), (4, 12, 0), (-3, 6, 0)]
    doc = _new_doc()
    sp = doc.modelspace().add_spline()
    sp.dxf.degree = 3
    sp.control_points = cps
    sp.knots = [0, 1, 2, 3, 4, 5]
    sp.dxf.flags = 1 | 2 | 8
    d = read_dxf(_save(doc, tmp_path))
    (c,) = d.elements
    assert np.allclose(c.start, c.end, atol=1e-12)
    ref = ezdxf.math.closed_uniform_bspline(cps, order=4)
    u = np.linspace(ref.knots()[3], ref.knots()[-4], 4001)
    ref_pts = np.array([ref.point(x) for x in u])
    assert _dense_distance(c(np.linspace(*c.domain, 4001)), ref_pts) < 1e-2
    assert any("unrolled" in n for n in d.notes)


@pytest.mark.parametrize("code,scale", [(1, 25.4), (2, 304.8), (4, 1.0), (5, 10.0), (6, 1000.0),
                                        (0, 1.0)])
def test_insunits(tmp_path, code, scale):
    doc = _new_doc(code)
    doc.modelspace().add_line((0, 0), (1, 2))
    d = read_dxf(_save(doc, tmp_path))
    assert d.units_scale == scale and d.insunits == code
    assert np.allclose(d.elements[0].end, [scale, 2 * scale, 0])
    assert any("unitless" in n for n in d.notes) == (code == 0)


def test_chaining(tmp_path):
    doc = _new_doc()
    msp = doc.modelspace()
    msp.add_line((0, 0), (1, 0))
    msp.add_line((2, 0), (1, 0))  # reversed
    msp.add_line((-1, 0), (0, 0))  # before the first: prepended
    msp.add_arc((2, 1), 1, 270, 0)  # (2,0) -> (3,1)
    msp.add_line((3, 1 + 5e-7), (3, 3))  # gap 5e-7 < join_tol
    msp.add_line((3, 3 + 1e-4), (3, 5))  # gap 1e-4: a new path
    msp.add_circle((10, 10), 1)
    p = _save(doc, tmp_path)
    d = read_dxf(p)
    assert [len(x) for x in d.paths] == [5, 1, 1]
    first = d.paths[0]
    assert np.allclose(first[0].start, [-1, 0, 0]) and np.allclose(first[-1].end, [3, 3, 0])
    assert np.allclose(first[2].start, [1, 0, 0]) and np.allclose(first[2].end, [2, 0, 0])
    for a, b in zip(first[:-1], first[1:]):
        assert np.linalg.norm(_end(a) - _start(b)) <= 1e-6
    # a looser join_tol joins the 1e-4 gap too
    assert [len(x) for x in read_dxf(p, join_tol=1e-3).paths] == [6, 1]
    # exact joins only: the arc's end points (cos/sin of 270 deg) miss (2, 0) by ~1e-16
    assert [len(x) for x in read_dxf(p, join_tol=0).paths] == [3, 1, 1, 1, 1]


def test_reversed_arc_in_chain(tmp_path):
    doc = _new_doc()
    msp = doc.modelspace()
    msp.add_line((0, 0), (5, 0))
    msp.add_arc((5, 5), 5, 0, 270)  # ends at (5, 0): must be reversed
    (path,) = read_dxf(_save(doc, tmp_path)).paths
    arc = path[1]
    assert isinstance(arc, Arc) and arc.clockwise
    assert np.allclose(arc.start, [5, 0, 0]) and np.allclose(arc.end, [10, 5, 0])
    assert math.isclose(arc.sweep, -math.radians(270))


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("content,needle", [
    (b"", "empty file"),
    (b"   \n\n", "empty file"),
    (b"hello world\nthis is not dxf\n", "not a DXF file"),
    (b"  0\nSECTION\n  2\nENTITIES\n  0\nLINE\n 10\nabc\n  0\nENDSEC\n  0\nEOF\n", "invalid DXF"),
    (b"  0\nSECTION\n  2\nENTITIES\n  0\nLINE\n 10\n1\n 20\n2\n", "invalid DXF"),
    (b"  0\nSECTION\n  2\nENTITIES\n  0\nENDSEC\n  0\nEOF\n", "no curves in drawing"),
])
def test_bad_files(tmp_path, content, needle):
    p = tmp_path / "bad.dxf"
    p.write_bytes(content)
    with pytest.raises(InputError) as ei:
        read_dxf(p)
    msg = str(ei.value)
    assert msg.startswith(str(p)) and needle in msg and "\n" not in msg
    assert ei.value.filename == str(p)


def test_bad_number_has_line(tmp_path):
    p = tmp_path / "bad.dxf"
    p.write_bytes(b"  0\nSECTION\n  2\nENTITIES\n  0\nLINE\n 10\nabc\n  0\nENDSEC\n  0\nEOF\n")
    with pytest.raises(InputError) as ei:
        read_dxf(p)
    # the value 'abc' of group code 10 is line 8 of the file
    assert ei.value.line == 8 and str(ei.value).startswith(f"{p}:8: ")


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        read_dxf(tmp_path / "nope.dxf")


def test_only_text_is_no_curves(tmp_path):
    doc = _new_doc()
    doc.modelspace().add_text("hi")
    doc.modelspace().add_point((1, 1))
    with pytest.raises(InputError, match=r"no curves in drawing \(skipped: 1 POINT, 1 TEXT\)"):
        read_dxf(_save(doc, tmp_path))


def test_inconsistent_spline(tmp_path):
    doc = _new_doc()
    sp = doc.modelspace().add_spline()
    sp.dxf.degree = 3
    sp.control_points = [(0, 0, 0), (1, 1, 0), (2, 0, 0), (3, 1, 0)]
    sp.knots = [0, 0, 0, 0, 1, 1, 1]  # one short
    with pytest.raises(InputError, match=r"SPLINE #\w+: 7 knots for 4 control points"):
        read_dxf(_save(doc, tmp_path))


def test_absurd_coordinates_are_input_errors(tmp_path):
    """fuzz dxf #57 (seed 707): a control point at 1e308 mm (finite) overflowed the curve's
    length and reached the writer as a traceback; a line end there too."""
    doc = _new_doc()
    sp = doc.modelspace().add_spline()
    sp.dxf.degree = 2
    sp.control_points = [(280, 303, 0), (258, 318, 1e308), (232, 323, 0)]
    sp.knots = [0, 0, 0, 1, 1, 1]
    with pytest.raises(InputError, match=r"SPLINE #\w+: control point out of range"):
        read_dxf(_save(doc, tmp_path))
    doc = _new_doc()
    doc.modelspace().add_line((0, 0, 0), (2e9, 0, 0))
    with pytest.raises(InputError, match=r"LINE #\w+: end point out of range"):
        read_dxf(_save(doc, tmp_path))


# ------------------------------------------------------------------------------------------
# writer
# ------------------------------------------------------------------------------------------
SPLINE_FILES = ["dxfparser__arcs-as-splines.dxf", "dxfparser__splines.dxf",
                "ezdxf__no_layouts.dxf", "dxfparser__ellipse.dxf"]


@pytest.mark.parametrize("units", ["mm", "cm", "inch"])
@pytest.mark.parametrize("name", SPLINE_FILES)
def test_round_trip_splines(tmp_path, name, units):
    d = read_dxf(DATA / name)
    out = tmp_path / "rt.dxf"
    write_dxf(d, out, units=units)
    d2 = read_dxf(out)
    assert d2.insunits == {"mm": 4, "cm": 5, "inch": 1}[units]
    a, b = d.elements, d2.elements
    assert len(a) == len(b)
    for c1, c2 in zip(a, b):
        assert c1.degree == c2.degree
        assert np.allclose(c1.knots, c2.knots, rtol=0, atol=1e-9)
        assert np.allclose(c1.control_points, c2.control_points, rtol=0, atol=1e-9)
        assert np.allclose(c1.weights, c2.weights, rtol=0, atol=1e-9)
        assert c1.is_rational == c2.is_rational
    if units == "mm":  # repr floats: exact
        for c1, c2 in zip(a, b):
            assert np.array_equal(c1.control_points, c2.control_points)
            assert np.array_equal(c1.knots, c2.knots)


def test_round_trip_lines_and_arcs(tmp_path):
    els = [
        Line([0, 0, 1], [10, 0, 1]),
        Arc([20, 0, 0], [20, 10, 0], [20, 5, 0], "G17", False),
        Arc([40, 0, 2], [40, 10, 2], [40, 5, 2], "G17", True),
        Arc([60, 0, 0], [60, 0, 0], [65, 0, 0], "G17", True),  # full circle, cw
        Arc([80, 0, 0], [80, 0, 10], [80, 0, 5], "G18", False),  # ZX plane -> SPLINE
    ]
    out = tmp_path / "rt.dxf"
    write_dxf(els, out, units="mm")
    d = read_dxf(out)
    got = d.elements
    assert [type(e).__name__ for e in got] == ["Line", "Arc", "Arc", "Arc", "NurbsCurve"]
    for e1, e2 in zip(els[:4], got[:4]):
        assert np.allclose(e1.start, e2.start, atol=1e-9)
        assert np.allclose(e1.end, e2.end, atol=1e-9)
    for e1, e2 in zip(els[1:4], got[1:4]):
        assert e1.clockwise == e2.clockwise
        assert np.allclose(e1.center[:2], e2.center[:2], atol=1e-9)
        assert math.isclose(e1.sweep, e2.sweep, abs_tol=1e-9)
        u = np.linspace(0, 1, 101)
        assert np.allclose(e1.at(u), e2.at(u), atol=1e-9)
    g18 = got[4]
    assert np.allclose(_sample(g18), arc_to_nurbs(els[4])(np.linspace(*g18.domain, 2001)),
                       atol=1e-9)
    assert _dense_distance(_sample(g18, 2001), els[4].at(np.linspace(0, 1, 20001))) < 1e-3
    helix = Arc([0, 0, 0], [0, 10, 1], [0, 5, 0])
    with pytest.raises(ValueError, match="helical"):
        arc_to_nurbs(helix)                 # no exact NURBS form: the writer draws chords
    write_dxf([helix], tmp_path / "helix.dxf")
    chords = read_dxf(tmp_path / "helix.dxf").elements
    assert all(isinstance(e, Line) for e in chords) and len(chords) > 100
    from nurbspost.core.distance import path_polylines, points_to_polylines
    drawn = path_polylines(chords, 1e-6)
    assert points_to_polylines(helix.at(np.linspace(0, 1, 20001)), drawn).max() <= 1e-4 + 1e-9


def test_write_is_byte_deterministic(tmp_path):
    d = read_dxf(DATA / "ezdxf__uncommon.dxf")
    a, b = tmp_path / "a.dxf", tmp_path / "b.dxf"
    write_dxf(d, a)
    write_dxf(d, b)
    assert a.read_bytes() == b.read_bytes()
    s1, s2 = io.StringIO(), io.StringIO()
    write_dxf(d.elements, s1, units="inch")
    write_dxf(d.elements, s2, units="inch")
    assert s1.getvalue() == s2.getvalue()
    bio = io.BytesIO()
    write_dxf(d.elements, bio, units="inch")
    assert bio.getvalue().decode("ascii") == s1.getvalue()
    assert not ezdxf.options.write_fixed_meta_data_for_testing  # restored
    assert not list(tmp_path.glob("*.tmp"))


def test_writer_rejects_bad_units():
    with pytest.raises(ValueError, match="units"):
        write_dxf([Line([0, 0, 0], [1, 0, 0])], io.StringIO(), units="furlong")


def test_conic_nurbs_exact():
    c = conic_nurbs([1, 2, 3], [4, 0, 0], [0, 2, 0], 0.3, -4.0)
    t = np.linspace(0, 4.0, 1001)
    pts = c(np.linspace(*c.domain, 1001))
    coef = (pts - [1, 2, 3])[:, :2] / [4, 2]
    assert np.abs(np.hypot(*coef.T) - 1).max() < 1e-14
    assert np.allclose(c.start, [1 + 4 * math.cos(0.3), 2 + 2 * math.sin(0.3), 3])
    assert np.allclose(c.end, [1 + 4 * math.cos(0.3 - 4), 2 + 2 * math.sin(0.3 - 4), 3])
    assert t.size == 1001


@pytest.mark.parametrize("corrupt, line_of", [("331", "second 331"), ("330", "stray 330")])
def test_broken_sortentstable_names_its_line(tmp_path, corrupt, line_of):
    """fuzz seed 808 dxf #35: a SORTENTSTABLE entry whose sort handle (5) was replaced gave
    ezdxf's 'Invalid sort handle code 331, expected 5' without a line; the pre-scan now names
    the line of the tag that breaks the 331/5 pairs."""
    doc = ezdxf.new("R2010")
    msp = doc.modelspace()
    a = msp.add_line((0, 0), (10, 0))
    b = msp.add_line((10, 0), (10, 10))
    msp.set_redraw_order({a.dxf.handle: "FF", b.dxf.handle: "FE"})
    good = tmp_path / "good.dxf"
    doc.saveas(good)
    read_dxf(good)                                   # the valid table reads
    lines = good.read_text().splitlines()
    start = next(i for i in range(0, len(lines), 2)
                 if lines[i].strip() == "0" and lines[i + 1].strip() == "SORTENTSTABLE")
    first_331 = next(i for i in range(start, len(lines), 2) if lines[i].strip() == "331")
    lines[first_331 + 2] = corrupt.rjust(3)          # the entry's 5 becomes another code
    bad = tmp_path / "bad.dxf"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_dxf(bad)
    assert err.value.line == first_331 + 3 and "SORTENTSTABLE" in str(err.value)


def test_helical_arc_written_as_a_polyline_within_a_tenth_of_a_micron(tmp_path):
    """qa s8-10: `fit --format dxf` of a program with a helical arc (a Fusion ramp) died with an
    internal error (no exact NURBS form). It is a 3-D polyline within 0.1 um of the helix."""
    from click.testing import CliRunner

    from nurbspost.cli.main import cli
    from nurbspost.core.distance import path_polylines, points_to_polylines
    from nurbspost.gcode.reader import read_program

    text = "G21 G90 G17\nG0 X0 Y0 Z1\nG1 Z0 F100\nG2 X0 Y0 Z-1 I5 J0\nG1 X1\nM30\n"
    src = tmp_path / "h.nc"
    src.write_text(text)
    out = tmp_path / "h.dxf"
    r = CliRunner().invoke(cli, ["fit", str(src), "--format", "dxf", "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    helix = next(b.element for b in read_program(text, "h.nc").blocks if b.motion == "G2")
    pts = helix.at(np.linspace(0.0, 1.0, 20001))
    drawn = path_polylines(read_dxf(out).elements, 1e-6)
    assert points_to_polylines(pts, drawn).max() <= 1e-4 + 1e-9
    assert abs(pts[-1][2] + 1.0) < 1e-12


def test_entity_error_by_handle_names_the_entitys_line(tmp_path):
    """fuzz seed 811 dxf #35: ezdxf's "missing 'AcDbSpline' subclass in SPLINE(#73)" came
    without a line; the entity's handle leads to the line the pre-scan saw it at."""
    doc = ezdxf.new("R2010")
    sp = doc.modelspace().add_spline([(0, 0), (1, 1), (2, 0), (3, 1)])
    good = tmp_path / "good.dxf"
    doc.saveas(good)
    lines = good.read_text().splitlines()
    at = next(i for i in range(0, len(lines) - 1, 2)
              if lines[i].strip() == "100" and lines[i + 1].strip() == "AcDbSpline")
    del lines[at:at + 2]
    bad = tmp_path / "bad.dxf"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_dxf(bad)
    start = next(i for i in range(0, len(lines) - 1, 2)
                 if lines[i].strip() == "0" and lines[i + 1].strip() == "SPLINE")
    assert err.value.line is not None and start + 1 <= err.value.line <= start + 4, \
        (err.value.line, start, str(err.value))
    assert sp.dxf.handle.upper() in str(err.value).upper()
