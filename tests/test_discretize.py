"""Chord discretisation (core.discretize) and the ``discretize`` command.

Chord errors are verified independently of the implementation: the curve is sampled densely
(hundreds of thousands of parameters), each sample is assigned to the chord whose parameter
interval holds it, and its distance to that chord segment is computed here.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.discretize import discretize_command
from nurbspost.pipeline.discretize import program_text
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.discretize import (chord_errors, discretize, discretize_element,
                                       round_discretization, rounding_error)
from nurbspost.core.path import Arc, Line

DATA = Path(__file__).parent / "data" / "dxf"


def _eval(e, u):
    if isinstance(e, NurbsCurve):
        p = e(u)
    elif isinstance(e, Arc):
        p = e.at(u)
    else:
        p = e.start + (e.end - e.start) * u[:, None]
    if p.shape[1] < 3:
        p = np.hstack([p, np.zeros((p.shape[0], 3 - p.shape[1]))])
    return p


def _domain(e):
    return e.domain if isinstance(e, NurbsCurve) else (0.0, 1.0)


def independent_chord_error(e, u, pts, n=400_001):
    """Max distance of dense curve samples to the chord of their parameter interval."""
    a, b = _domain(e)
    uu = np.linspace(a, b, n)
    uu = np.unique(np.concatenate([uu, u]))
    c = _eval(e, uu)
    i = np.clip(np.searchsorted(u, uu, side="right") - 1, 0, len(u) - 2)
    p0, p1 = pts[i], pts[i + 1]
    v = p1 - p0
    vv = np.einsum("ij,ij->i", v, v)
    t = np.where(vv > 0, np.einsum("ij,ij->i", c - p0, v) / np.where(vv > 0, vv, 1), 0)
    t = np.clip(t, 0, 1)
    d = np.linalg.norm(c - p0 - t[:, None] * v, axis=1)
    return float(d.max())


def circle_count(radius, tol, angle=2 * math.pi):
    return math.ceil(angle / (2 * math.acos(1 - tol / radius)))


def nurbs_circle(r, centre=(0.0, 0.0, 0.0)):
    from nurbspost.dxf.geometry import conic_nurbs

    return conic_nurbs(centre, [r, 0, 0], [0, r, 0], 0.0, 2 * math.pi)


def cubic():
    rng = np.random.default_rng(11)
    cps = np.cumsum(rng.normal(size=(12, 3)) * [10, 10, 2], axis=0)
    knots = np.concatenate([[0] * 4, np.sort(rng.uniform(0, 1, 8)), [1] * 4])
    return NurbsCurve(3, knots, cps)


def optimal_count(curve, tol):
    """Asymptotic optimum of chord sampling: integral of sqrt(kappa / (8 tol)) ds."""
    u = np.linspace(*curve.domain, 200_001)
    k = curve.curvature(u)
    speed = np.linalg.norm(curve(u, 1), axis=1)
    return float(np.trapezoid(np.sqrt(k / (8 * tol)) * speed, u))


# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("tol", [0.1, 0.01, 1e-3, 1e-4])
def test_arc_circle_theoretical_count(tol):
    r = 10.0
    arc = Arc([r, 0, 0], [r, 0, 0], [0, 0, 0])
    d = discretize_element(arc, tol)
    assert len(d.points) - 1 == circle_count(r, tol)
    assert independent_chord_error(arc, d.u, d.points) <= tol * (1 + 1e-9)
    assert np.array_equal(d.points[0], arc.start) and np.array_equal(d.points[-1], arc.end)


@pytest.mark.parametrize("tol", [0.1, 0.01, 1e-3, 1e-4])
def test_nurbs_circle_within_tol_and_count(tol):
    r = 10.0
    c = nurbs_circle(r)
    d = discretize_element(c, tol)
    err = independent_chord_error(c, d.u, d.points)
    assert err <= tol * (1 + 1e-9)
    # the built-in check finds the same worst chord (a little higher: its golden-section search
    # lands on the peak between the dense samples)
    assert err <= d.max_error * (1 + 1e-9) and d.max_error == pytest.approx(err, rel=1e-4)
    n = len(d.points) - 1
    theo = circle_count(r, tol)
    assert theo <= n <= 1.5 * theo, (n, theo)  # far from 10x


@pytest.mark.parametrize("tol", [1e-2, 1e-3, 1e-4])
def test_cubic_spline_within_tol(tol):
    c = cubic()
    d = discretize_element(c, tol)
    assert independent_chord_error(c, d.u, d.points) <= tol * (1 + 1e-9)
    opt = optimal_count(c, tol)
    assert len(d.points) - 1 <= 2.0 * opt + c.n_control, (len(d.points), opt)


def test_corpus_splines_within_tol():
    from nurbspost.dxf.reader import read_dxf

    for name in ("dxfparser__splines.dxf", "dxfparser__arcs-as-splines.dxf",
                 "ezdxf__no_layouts.dxf", "dxfparser__ellipse.dxf"):
        for e in read_dxf(DATA / name).elements:
            d = discretize_element(e, 1e-3)
            assert independent_chord_error(e, d.u, d.points) <= 1e-3 * (1 + 1e-9), name


def test_line_gives_end_points():
    ln = Line([0, 0, 0], [3, 4, 5])
    d = discretize_element(ln, 1e-3)
    assert np.array_equal(d.points, [[0, 0, 0], [3, 4, 5]])
    assert np.array_equal(discretize(ln, 1e-3), [[0, 0, 0], [3, 4, 5]])


def test_helical_arc_is_checked():
    arc = Arc([10, 0, 0], [10, 0, 30], [0, 0, 0], "G17", False, turns=1)
    d = discretize_element(arc, 1e-3)
    assert independent_chord_error(arc, d.u, d.points) <= 1e-3 * (1 + 1e-9)
    assert np.allclose(d.points[-1], [10, 0, 30])


@pytest.mark.parametrize("plane", ["G18", "G19"])
def test_arcs_other_planes(plane):
    arc = Arc([0, 0, 0], [0, 0, 0], [5, 5, 5], plane, True)
    d = discretize_element(arc, 1e-3)
    r = arc.radius
    assert len(d.points) - 1 == circle_count(r, 1e-3)
    assert independent_chord_error(arc, d.u, d.points) <= 1e-3 * (1 + 1e-9)


def test_2d_curve_padded():
    c = NurbsCurve(2, [0, 0, 0, 1, 1, 1], [[0, 0], [1, 2], [2, 0]])
    pts = discretize(c, 1e-3)
    assert pts.shape[1] == 3 and np.all(pts[:, 2] == 0)


def test_path_joints_not_repeated():
    path = [Line([0, 0, 0], [10, 0, 0]), Arc([10, 0, 0], [10, 10, 0], [10, 5, 0], "G17", False),
            Line([10, 10, 0], [0, 10, 0])]
    pts = discretize(path, 1e-3)
    assert not np.any(np.all(pts[1:] == pts[:-1], axis=1))
    assert np.array_equal(pts[0], [0, 0, 0]) and np.array_equal(pts[-1], [0, 10, 0])
    assert len(pts) == 2 + circle_count(5, 1e-3, math.pi) + 1


def test_chord_errors_matches_independent():
    c = cubic()
    u = np.linspace(*c.domain, 50)
    pts = c(u)
    e = chord_errors(c, u, pts)
    assert e.shape == (49,)
    ind = independent_chord_error(c, u, pts)
    assert ind <= e.max() * (1 + 1e-9) and e.max() == pytest.approx(ind, rel=1e-5)


def test_bad_tolerance():
    with pytest.raises(ValueError):
        discretize_element(cubic(), 0.0)
    with pytest.raises(ValueError, match="rounding error"):
        discretize_element(cubic(), 5e-4, decimals=3)  # rounding moves points up to 8.7e-4


# ------------------------------------------------------------------------------------------
# rounding
# ------------------------------------------------------------------------------------------
def test_rounding_error_value():
    assert rounding_error(3) == pytest.approx(0.5e-3 * math.sqrt(3))
    assert rounding_error(4, 25.4) == pytest.approx(0.5e-4 * 25.4 * math.sqrt(3))


@pytest.mark.parametrize("tol,decimals", [(1e-3, 3), (2e-3, 3), (1e-4, 4), (1e-2, 2)])
def test_rounded_points_keep_chord_tol(tol, decimals):
    for e in (nurbs_circle(10.0, (0.1234567, 0.7654321, 0.5)), cubic(),
              Arc([10.00049, 0, 0], [0, 10.00049, 0], [0, 0, 0])):
        d = discretize_element(e, tol, decimals)
        assert np.array_equal(d.points, np.round(d.points, decimals))  # really rounded
        assert independent_chord_error(e, d.u, d.points) <= tol * (1 + 1e-9)
        assert not np.any(np.all(d.points[1:] == d.points[:-1], axis=1))


def test_naive_rounding_would_break_tolerance():
    """Why the re-check exists: rounding the unrounded sampling exceeds the tolerance, and
    round_discretization repairs it by subdividing."""
    c = nurbs_circle(10.0, (0.1234567, 0.7654321, 0.0))
    tol = 1e-3
    d = discretize_element(c, tol)
    naive = np.round(d.points, 3)
    assert independent_chord_error(c, d.u, naive) > tol
    fixed = round_discretization(c, d, tol, 3)
    assert independent_chord_error(c, fixed.u, fixed.points) <= tol * (1 + 1e-9)
    assert len(fixed.points) > len(d.points)


def test_rounding_in_inch_units():
    c = cubic()
    tol = 0.005  # mm; 4 decimals inch round by up to 0.0022 mm
    d = discretize_element(c, tol, 4, unit=25.4)
    inch = d.points / 25.4
    assert np.allclose(inch, np.round(inch, 4), atol=1e-12, rtol=0)
    assert independent_chord_error(c, d.u, d.points) <= tol * (1 + 1e-9)


# ------------------------------------------------------------------------------------------
# the command
# ------------------------------------------------------------------------------------------
WORD = re.compile(r"([A-Z])(-?\d+(?:\.\d*)?)")


def parse_program(text):
    """Paths of (m, 3) points from the G00/G01 lines of a program."""
    paths, cur = [], None
    for line in text.splitlines():
        if line.startswith("(") or line in ("%", "O0001", "M30"):
            continue
        words = dict(WORD.findall(line))
        if "X" not in words:
            continue
        p = [float(words[a]) for a in "XYZ"]
        if words.get("G") == "00":
            cur = [p]
            paths.append(cur)
        else:
            cur.append(p)
    return [np.array(p) for p in paths]


def _segment_distances(points, poly):
    """Distance of each point to the nearest segment of polyline ``poly``."""
    a, b = poly[:-1], poly[1:]
    out = np.empty(len(points))
    for k in range(0, len(points), 2000):
        p = points[k:k + 2000, None, :]
        v = b - a
        vv = np.maximum(np.einsum("ij,ij->i", v, v), 1e-300)
        t = np.clip(np.einsum("kij,ij->ki", p - a, v) / vv, 0, 1)
        d = np.linalg.norm(p - a - t[..., None] * v, axis=2)
        out[k:k + 2000] = d.min(axis=1)
    return out


def test_command_program_format():
    r = CliRunner().invoke(discretize_command, [str(DATA / "dxfparser__arcs-as-splines.dxf"),
                                                "--chord", "0.01", "--feed", "1500"])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[:2] == ["%", "O0001"]
    assert lines[2] == "(SOURCE DXFPARSER__ARCS-AS-SPLINES.DXF)"
    assert "G21" in lines and "G90 G17 G94" in lines
    assert lines[-2:] == ["M30", "%"]
    g00 = [ln for ln in lines if ln.startswith("G00 ")]
    assert len(g00) == 3  # one rapid per path
    assert lines.index(g00[0]) == lines.index("G90 G17 G94") + 1
    feeds = [ln for ln in lines if " F" in ln]
    assert feeds == [lines[lines.index(g00[0]) + 1]] and feeds[0].endswith(" F1500.")
    assert feeds[0].startswith("G01 X")
    for ln in lines:
        assert not re.search(r"\d[eE][-+]?\d", ln)
        if ln.startswith(("X", "G00", "G01")):
            coords = re.findall(r"[XYZ](-?\d+\.\d+)", ln)
            assert len(coords) == 3 and all(len(c.split(".")[1]) == 3 for c in coords)
            assert "-0.000" not in ln


def test_command_points_within_chord():
    from nurbspost.dxf.reader import read_dxf

    src = DATA / "dxfparser__arcs-as-splines.dxf"
    tol = 0.005
    r = CliRunner().invoke(discretize_command, [str(src), "--chord", str(tol)])
    assert r.exit_code == 0, r.output
    paths = parse_program(r.stdout)
    drawing = read_dxf(src)
    assert len(paths) == len(drawing.paths)
    for poly, path in zip(paths, drawing.paths):
        for e in path:
            dense = e(np.linspace(*e.domain, 20_001))
            assert _segment_distances(dense, poly).max() <= tol * (1 + 1e-9)
        assert np.allclose(poly[0], path[0].start, atol=5e-4)


def test_command_inch_and_output_file(tmp_path):
    src = DATA / "ezdxf__no_layouts.dxf"
    out = tmp_path / "out.nc"
    r = CliRunner().invoke(discretize_command, [str(src), "-o", str(out), "--chord", "0.01",
                                                "--inch"])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "G20" in text.splitlines() and "G21" not in text.splitlines()
    coords = re.findall(r"X(-?\d+\.\d+)", text)
    assert coords and all(len(c.split(".")[1]) == 4 for c in coords)
    assert not list(tmp_path.glob(".nurbspost-*"))
    # same program on stdout
    r2 = CliRunner().invoke(discretize_command, [str(src), "-o", "-", "--chord", "0.01",
                                                 "--inch"])
    assert r2.stdout == text
    # inch values are the mm drawing (cm in the file) divided by 25.4
    from nurbspost.dxf.reader import read_dxf

    first = read_dxf(src).paths[0][0].start / 25.4
    assert np.allclose(parse_program(text)[0][0], first, atol=1e-4)


def test_command_decimals_option():
    r = CliRunner().invoke(discretize_command, [str(DATA / "dxfparser__ellipse.dxf"),
                                                "--chord", "0.01", "--decimals", "5"])
    assert r.exit_code == 0, r.output
    coords = re.findall(r"Y(-?\d+\.\d+)", r.stdout)
    assert all(len(c.split(".")[1]) == 5 for c in coords)


def test_command_errors(tmp_path):
    bad = tmp_path / "bad.dxf"
    bad.write_bytes(b"")
    r = CliRunner().invoke(discretize_command, [str(bad), "--chord", "0.01"])
    assert r.exit_code == 1 and f"{bad}: empty file" in r.output
    r = CliRunner().invoke(discretize_command, [str(tmp_path / "none.dxf"), "--chord", "0.01"])
    assert r.exit_code == 1 and "cannot read" in r.output
    r = CliRunner().invoke(discretize_command, [str(DATA / "ezdxf__no_layouts.dxf"),
                                                "--chord", "0.0005"])
    assert r.exit_code == 2 and "rounding error" in r.output
    r = CliRunner().invoke(discretize_command, [str(DATA / "ezdxf__no_layouts.dxf")])
    assert r.exit_code == 2 and "--chord" in r.output


def test_program_text_no_exponent_no_negative_zero():
    text = program_text([np.array([[1e-12, -1e-9, 123456789.0], [-0.0004, 2.5e-5, 0]])], "a.dxf")
    assert not re.search(r"\d[eE][-+]?\d", text)
    assert "X0.000 Y0.000 Z123456789.000" in text and "-0.000" not in text
