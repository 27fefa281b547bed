"""LinuxCNC G5 / G5.2 and Sinumerik BSPLINE: core math, writers, read-back, pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from nurbspost.core.bezier import BezierQuantizer, bezier_segments, insert_knot, piecewise_bezier
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.dialect_fit import bspline_writable, plan_chain
from nurbspost.core.errors import InputError
from nurbspost.core.fit import ChainFit, FitPiece, Quantizer
from nurbspost.core.lcnc import executed_path, lcnc_knots, lcnc_points
from nurbspost.core.uniform import executed_deviation, uniform_refit
from nurbspost.gcode.dialects import line_count
from nurbspost.gcode.linuxcnc import g5_2_blocks, g5_blocks, path_blending_line
from nurbspost.gcode.reader import read_program
from nurbspost.gcode.siemens import bspline_blocks
from nurbspost.gcode.verify import feed_elements, verify_programs
from nurbspost.pipeline.fit import fit_path, fit_program
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.hooks import fit_text
from nurbspost.pipeline.verify import verify_texts


def smooth_spline(n=9, z=2.0):
    i = np.arange(n, dtype=float)
    cp = np.c_[10 * i, 8 * np.sin(0.9 * i), np.full(n, z)]
    t = np.concatenate([[0] * 4, np.cumsum(np.linspace(1, 2, n - 4)), [0] * 4])
    t[-4:] = t[-5] + 1.5
    return NurbsCurve(3, t, cp)


def random_spline(seed=0, n=9, ndim=3, repeated=True):
    rng = np.random.default_rng(seed)
    inner = np.sort(rng.uniform(0, 10, n - 4))
    if repeated:
        inner[2] = inner[1]                       # a double knot
    t = np.concatenate([[0] * 4, inner, [10] * 4])
    return NurbsCurve(3, t, rng.uniform(-50, 50, (n, ndim)))


def to_path(path_elements, pts):
    """Distance of each point to the path of the elements (dense polylines, 10 nm)."""
    from nurbspost.core.distance import path_polylines, points_to_polylines

    return points_to_polylines(np.asarray(pts, float), path_polylines(path_elements, 1e-5))


# --- core: Bezier decomposition --------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bezier_decomposition_is_exact(seed):
    c = random_spline(seed)
    seg = bezier_segments(c)
    u = np.linspace(*c.domain, 2001)
    back = piecewise_bezier(seg, np.unique(c.knots))
    assert np.abs(back(u) - c(u)).max() < 1e-9
    assert seg.shape == (len(np.unique(c.knots)) - 1, 4, 3)
    # each segment evaluated as a Bezier matches the spline on its span
    for (a, b), s in zip(zip(np.unique(c.knots)[:-1], np.unique(c.knots)[1:]), seg):
        v = np.linspace(0, 1, 11)
        bern = np.stack([(1 - v) ** 3, 3 * v * (1 - v) ** 2, 3 * v ** 2 * (1 - v), v ** 3], 1)
        assert np.abs(bern @ s - c(a + v * (b - a))).max() < 1e-9


def test_insert_knot_keeps_rational_curve():
    c = NurbsCurve(2, [0, 0, 0, 1, 1, 1], [[1, 0], [1, 1], [0, 1]], [1, 2 ** -0.5, 1])
    d = insert_knot(c, 0.3, 2)
    u = np.linspace(0, 1, 101)
    assert np.abs(d(u) - c(u)).max() < 1e-12
    with pytest.raises(ValueError, match="rational"):
        bezier_segments(c)


def test_bezier_quantizer_rounds_every_bezier_point():
    c = random_spline(3, repeated=False)
    q = BezierQuantizer(decimals=3)
    r = q.curve(c)
    seg = bezier_segments(r)
    assert np.array_equal(seg, np.round(seg, 3))
    u = np.linspace(*c.domain, 501)
    assert np.abs(r(u) - c(u)).max() <= q.bound(3) + 1e-12


# --- core: the LinuxCNC model ----------------------------------------------------------------
def test_lcnc_knot_vector_is_uniform_clamped():
    assert lcnc_knots(9, 3).tolist() == [0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 7, 7]
    assert lcnc_knots(4, 4).tolist() == [0, 0, 0, 0, 1, 1, 1, 1]


def test_lcnc_points_equal_the_nurbs_on_its_knots():
    rng = np.random.default_rng(5)
    cp, w = rng.uniform(-10, 10, (7, 2)), rng.uniform(0.5, 2, 7)
    c = NurbsCurve(3, lcnc_knots(7, 4), cp, w)
    u = np.linspace(0, 4, 97)                 # includes the interior knots exactly
    assert np.abs(lcnc_points(cp, w, 4, u) - c(u)).max() < 1e-12


def test_g5_executes_within_a_tenth_of_a_micron_of_the_bezier():
    r, k = 20.0, 4 / 3 * (2 ** 0.5 - 1) * 20.0
    cp = np.array([[r, 0], [r, k], [k, r], [0, r]])
    path = executed_path(cp, np.ones(4), 4, 1.5)
    assert path.failed == 0 and len(path.points) == 33        # 16 biarcs
    assert np.allclose(path.start, [r, 0, 1.5]) and np.allclose(path.end, [0, r, 1.5])
    bez = NurbsCurve(3, lcnc_knots(4, 4), np.c_[cp, np.full(4, 1.5)])
    _, pts = path.sample_by_chord(1e-6)
    assert bez.deviation(pts).max() < 1e-4
    assert np.all(pts[:, 2] == 1.5)


def test_weighted_g5_2_circle_has_failed_biarc_steps():
    """The R20 G5.2 of make_circle_tests.py: LinuxCNC emits nothing for some steps (the
    1.68 mm it executed away from the curve); the model counts them."""
    w = 2 ** 0.5 / 2
    cp = np.array([(20, 0), (20, 20), (0, 20), (-20, 20), (-20, 0), (-20, -20), (0, -20),
                   (20, -20), (20, 0)], float)
    path = executed_path(cp, [1, w, 1, w, 1, w, 1, w, 1], 3, 0.0)
    assert path.failed > 0


def test_uniform_refit_holds_tolerance_on_the_executed_path():
    s = np.linspace(0, 1.5 * np.pi, 120)
    pts = np.round(np.c_[40 * np.cos(s), 25 * np.sin(s), np.zeros_like(s)], 3)
    q = Quantizer(decimals=3)
    uf = uniform_refit(pts, 0.004, quantizer=q)
    assert uf is not None and uf.path.failed == 0
    assert np.array_equal(uf.curve.knots, lcnc_knots(uf.curve.n_control, 4))
    assert np.array_equal(uf.curve.control_points, np.round(uf.curve.control_points, 3))
    assert to_path([uf.path], pts).max() <= 0.004
    assert abs(executed_deviation(pts, uf.path).max() - uf.max_error) < 1e-12
    assert uniform_refit(pts + [0, 0, 0], 1e-7, quantizer=q, max_spans=6) is None
    moving_z = pts.copy()
    moving_z[:, 2] = np.linspace(0, 1, len(pts))
    assert uniform_refit(moving_z, 0.004, quantizer=q) is None


# --- writers and read-back, per dialect ------------------------------------------------------
def _program(lines, start="G21 G90 G17 G94\nG0 X{:.10f} Y{:.10f} Z{:.10f}\nG1 F1000\n"):
    return start, lines


def _read_curve_program(start_xyz, blocks, units="G21"):
    head = f"{units} G90 G17 G94\nG0 X{start_xyz[0]:.10f} Y{start_xyz[1]:.10f} Z{start_xyz[2]:.10f}\n"
    text = head + "G1 F1000\n" + "\n".join(blocks) + "\nG1\nM30\n"
    return read_program(text, "<test>")


def _planar(c, z=2.0):
    cp = np.array(c.control_points)
    cp[:, 2] = z
    return NurbsCurve(c.degree, c.knots, cp, c.weights)


@pytest.mark.parametrize("decimals", [10, 3])
def test_g5_round_trip(decimals):
    c = smooth_spline()
    written = BezierQuantizer(decimals=decimals).curve(c) if decimals < 10 else c
    start = np.round(written.start, decimals)
    lines, _ = g5_blocks(written, decimals=decimals, feed_mm_min=1000)
    assert lines[0].startswith("G5 ") and " I" in lines[0] and " J" in lines[0]
    assert all(" P" in ln and " Q" in ln and " Z" not in ln for ln in lines)
    prog = _read_curve_program(start, lines)
    els = [e for e in feed_elements(prog) if hasattr(e, "curve")]
    assert len(els) == line_count("g5", c) == len(lines)
    back = np.array([e.curve.control_points for e in els])
    exact = bezier_segments(written)
    budget = 1e-9 if decimals == 10 else 0.5e-3 * np.sqrt(2) + 1e-9
    assert np.abs(back - exact).max() <= budget
    if decimals == 10:
        assert np.abs(back - bezier_segments(c)).max() < 1e-9
    # the original curve is within the rounding budget of what LinuxCNC runs
    u = np.linspace(*c.domain, 400)
    d = to_path(els, c(u))
    assert d.max() <= (0.5e-3 * np.sqrt(2) if decimals == 3 else 0) + 1e-4


def test_g5_states_ij_after_a_foreign_move_and_omits_an_exact_reflection():
    seg_curve = piecewise_bezier(np.array([[[0, 0, 0], [1, 1, 0], [2, 1, 0], [3, 0, 0]],
                                           [[3, 0, 0], [4, -1, 0], [5, 0, 0], [6, 0, 0]]],
                                          float), [0, 1, 2])
    lines, pq = g5_blocks(seg_curve)
    assert lines == ["G5 X3. Y0. I1. J1. P-1. Q1.", "G5 X6. Y0. P-1. Q0."]
    more, _ = g5_blocks(seg_curve, previous_pq=pq)
    assert " I" in more[0]              # (1, 1) is not the reflection of (-1, 0)
    prog = _read_curve_program([0, 0, 0], lines)
    e = [b.element for b in prog.blocks if b.motion == "G5"]
    assert np.allclose(e[1].curve.control_points[1, :2], [4, -1])


def test_g5_2_round_trip():
    s = np.linspace(0, np.pi, 80)
    pts = np.round(np.c_[30 * np.cos(s), 30 * np.sin(s), np.full_like(s, -1.0)], 3)
    uf = uniform_refit(pts, 0.005, quantizer=Quantizer(decimals=3))
    lines = g5_2_blocks(uf.curve, feed_mm_min=1200)
    assert lines[0].startswith("G5.2 X") and " P1. L4 F1200." in lines[0]
    assert lines[-1] == "G5.3" and all(" P1." in ln for ln in lines[:-1])
    assert len(lines) == uf.curve.n_control
    prog = _read_curve_program(pts[0], lines)
    (el,) = [b.element for b in prog.blocks if b.motion == "G5.2" and b.element is not None]
    assert np.abs(el.curve.control_points - uf.curve.control_points).max() < 1e-9
    assert np.array_equal(el.curve.knots, uf.curve.knots)
    assert np.abs(el.points - uf.path.points).max() < 1e-9
    assert prog.blocks[-3].state.motion is None            # G5.3 leaves no motion mode


@pytest.mark.parametrize("decimals", [10, 3])
def test_bspline_round_trip(decimals):
    c = random_spline(11, repeated=False)
    c = NurbsCurve(3, np.round(c.knots, 4), c.control_points, [1, 1.5, 0.7, 1, 1, 2.5, 1, 1, 1])
    written = Quantizer(decimals=decimals).curve(c) if decimals < 10 else c
    lines = bspline_blocks(written, decimals=decimals, feed_mm_min=800)
    assert lines[0].startswith("BSPLINE SD=3 PL=")
    assert sum("PL=" in ln for ln in lines) == c.n_control - 3
    assert "PW=1.5" in lines[0] and "PW=" not in lines[2]
    assert len(lines) == line_count("bspline", c)
    prog = _read_curve_program(np.round(written.control_points[0], decimals), lines)
    (el,) = [b.element for b in prog.blocks if b.motion == "BSPLINE" and b.element is not None]
    assert np.abs(el.knots - (written.knots - written.knots[0])).max() < 1e-9
    budget = 1e-9 if decimals == 10 else 0.5e-3 + 1e-12
    assert np.abs(el.control_points - c.control_points).max() <= budget
    assert np.abs(el.weights - c.weights).max() < 1e-9
    u = np.linspace(0, 1, 300)
    a = c(c.domain[0] + u * (c.domain[1] - c.domain[0]))
    b = el(el.domain[0] + u * (el.domain[1] - el.domain[0]))
    assert np.abs(a - b).max() <= (1e-9 if decimals == 10 else 0.5e-3 * np.sqrt(3))
    blk = [b for b in prog.blocks if b.element is el][0]
    assert np.allclose(blk.start[:3], written.control_points[0], atol=budget)


def test_bspline_writable_limits():
    c = random_spline(1, repeated=False)
    assert bspline_writable(c) is None
    assert "PW" in bspline_writable(NurbsCurve(3, c.knots, c.control_points,
                                               [1, 4, 1, 1, 1, 1, 1, 1, 1]))
    assert "PL" in bspline_writable(random_spline(1, repeated=True))


def test_path_blending_line():
    assert path_blending_line(0.005) == "G64 P0.0012 Q0.0012"
    assert path_blending_line(0.005, "G20") == "G64 P0.00004 Q0.00004"


@pytest.mark.parametrize("text, msg", [
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5 X1 Y1 Z1 I0 J1 P0 Q-1\n", "Z, A, B or C"),
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5 X1 Y1 P0 Q-1\n", "no previous G5"),
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5 X1 Y1 I1 P0 Q-1\n", "both I and J"),
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5 X1 Y1 I1 J0\n", "P and Q"),
    ("G21 G18\nG0 X0 Y0\nG1 F100\nG5 X1 Y1 I1 J0 P0 Q1\n", "XY plane"),
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5.2 X1 Y1 P1 L4\nX2 Y0 P1\n", "no G5.3"),
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5.2 X1 Y1 P1 L4\nX2 Y0\nG5.3\n", "positive weight"),
    ("G21 G17\nG0 X0 Y0\nG1 F100\nG5.2 X1 Y1 P1 L4\nX2 Y0 P1\nG5.3\n", "at least 4"),
    ("G21\nG0 X0 Y0 Z0\nG1 F100\nBSPLINE SD=3 PL=1 X1 Y1\nX2 Y0\nX3 Y1\nX4 Y0\nG1\n",
     "first 2"),
    ("G21\nG0 X0 Y0 Z0\nG1 F100\nBSPLINE SD=3 PL=1 X1 Y1\nX2 Y0\nX3 Y1\nG2 X4 Y0\n",
     "moving G0 or G1"),
    ("G21\nG0 X0 Y0 Z0\nG1 F100\nBSPLINE SD=3 PL=1 X1 Y1 PW=4\nX2 Y0\nX3 Y1\nG1\n", "PW"),
    ("G21\nG0 X0 Y0 Z0\nG1 F100\nBSPLINE SD=3 PL=1 X1 Y1\nX2 Y0 I3\nX3 Y1\nG1\n", "I in a"),
])
def test_dialect_read_errors(text, msg):
    with pytest.raises(InputError, match=msg):
        read_program(text, "t.ngc")


# --- pipeline: every dialect checks its own output -------------------------------------------
def _two_chain_program():
    s = np.linspace(0, np.pi, 90)
    flat = np.round(np.c_[40 * np.cos(s), 20 * np.sin(s)], 3)
    t = np.linspace(0, 2 * np.pi, 90)
    helix = np.round(np.c_[10 * np.cos(t) - 50, 10 * np.sin(t), -t], 3)
    out = ["G21 G90 G17 G94", f"G0 X{flat[0, 0]:.3f} Y{flat[0, 1]:.3f} Z0.", "G1 F1200"]
    out += [f"X{x:.3f} Y{y:.3f}" for x, y in flat[1:]]
    out += [f"G0 X{helix[0, 0]:.3f} Y{helix[0, 1]:.3f} Z{helix[0, 2]:.3f}", "G1 F1000"]
    out += [f"X{x:.3f} Y{y:.3f} Z{z:.3f}" for x, y, z in helix[1:]]
    out += ["M30"]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("fmt", ["g5", "g5.2", "bspline"])
def test_pipeline_writes_and_checks_each_dialect(fmt):
    text = _two_chain_program()
    program = read_program(text, "two.nc")
    res = fit_program(program, FitOptions(tol=0.005, format=fmt))
    counts = res.report["dialect"]
    back = read_program(res.text, "back.nc")
    check = verify_programs(program, back, 0.005)
    assert check.ok and check.max_point_deviation_mm <= 0.005
    motion = {"g5": "G5", "g5.2": "G5.2", "bspline": "BSPLINE"}[fmt]
    assert any(b.motion == motion and b.element is not None for b in back.blocks)
    if fmt == "bspline":
        assert counts["fallback_g01"] == 0 and counts["written"]["bspline"] >= 2
        lines = res.text.splitlines()
        first = next(i for i, ln in enumerate(lines) if ln.startswith("BSPLINE SD=3"))
        assert "G64" in lines[:first]
    else:
        # the helix moves in Z: LinuxCNC cannot take it as G5 or G5.2, it stays G01
        assert counts["fallback_g01"] >= 1
        # the blending bound is stated before the move INTO the chain (the corner there)
        lines = res.text.splitlines()
        k = lines.index("G64 P0.0012 Q0.0012")
        assert lines[k + 1].startswith("G0 X") and lines[k + 2].startswith("G1 F1200")
        assert " Z" not in "".join(
            ln for ln in res.text.splitlines() if ln.startswith(("G5", "X")) and "P1." in ln)
        assert all(" Z" not in ln for ln in res.text.splitlines() if ln.startswith("G5 "))
        kept = [r for r in res.report["regions"] if str(r.get("kept_g01", "")).startswith(fmt)]
        assert kept and "Z motion" in kept[0]["kept_g01"]
    # the pieces as planned are what the reader finds
    curves = [p.curve for _, f in res.fits for p in f.pieces if p.curve is not None]
    if fmt == "g5.2":
        found = [b.element.curve for b in back.blocks if b.motion == "G5.2" and b.element is not None]
        assert len(found) == len(curves)
        for a, b in zip(curves, found):
            assert np.abs(a.control_points - b.control_points).max() < 1e-9


def test_plan_chain_g5_2_falls_back_to_g5_when_no_uniform_fit_holds(monkeypatch):
    import nurbspost.core.dialect_fit as dialect_fit

    monkeypatch.setattr(dialect_fit, "uniform_refit", lambda *a, **k: None)
    s = np.linspace(0, np.pi, 60)
    pts = np.round(np.c_[30 * np.cos(s), 30 * np.sin(s), np.zeros_like(s)], 3)
    q = BezierQuantizer(decimals=3)
    from nurbspost.core.fit import fit_chain

    fit = fit_chain(pts, 0.005, quantizer=q)
    piece = fit.pieces[0]
    tight = ChainFit((FitPiece(piece.start, piece.end, piece.curve, piece.max_error,
                               piece.join, dict(piece.stats)),))
    planned = plan_chain(pts, tight, "g5.2", piece.max_error + 1e-4, q)
    st = planned.pieces[0].stats
    assert st["write_as"] == "g5" and st["dialect_fallback"] == "g5"


def test_plan_chain_keeps_a_rational_piece_as_g01():
    s = np.linspace(0, np.pi / 2, 20)
    pts = np.c_[10 * np.cos(s), 10 * np.sin(s), np.zeros_like(s)]
    arc = NurbsCurve(2, [0, 0, 0, 1, 1, 1], [[10, 0, 0], [10, 10, 0], [0, 10, 0]],
                     [1, 2 ** -0.5, 1])
    fit = ChainFit((FitPiece(0, 19, arc, 0.0, "start", {}),))
    for fmt in ("g5", "g5.2"):
        st = plan_chain(pts, fit, fmt, 0.005, Quantizer()).pieces[0]
        assert st.curve is None and "non-rational cubic" in st.stats["kept_g01"]


def test_bspline_of_an_incremental_chain_is_ended_by_the_restated_g91_g01():
    # the G91 chain's curves are written in G90 and 'G91 G01' returns to G91: that line ends
    # the BSPLINE for the reader and sets G91 again (the self-check refused it before)
    from nurbspost.pipeline.hooks import fit_text
    from nurbspost.pipeline.verify import verify_texts
    s = np.linspace(0, np.pi, 120)
    p = np.c_[30 * np.cos(s), 30 * np.sin(s)].round(3)
    steps = np.diff(p, axis=0)
    lines = ["G21 G90 G17 G94", f"G00 X{p[0, 0]:.3f} Y{p[0, 1]:.3f} Z0.", "G91 G01 F800."]
    lines += [f"X{dx:.3f} Y{dy:.3f}" for dx, dy in steps]
    lines += ["G00 Z5.", "X-10.", "G90", "M30", ""]
    text = "\n".join(lines)
    out, report = fit_text(text, tol=0.005, format="bspline")
    assert report["nurbs_curves"] >= 1 and "BSPLINE" in out
    assert "G91 G01\nG00 Z5.\nX-10.\n" in out
    v = verify_texts(text, out, 0.005)
    assert v.ok and v.max_point_deviation_mm <= 0.005


def test_g5_2_is_written_only_where_it_does_not_grow_the_chain():
    from nurbspost.core.dialect_fit import plan_chain
    from nurbspost.core.fit import Quantizer, fit_chain

    s = np.linspace(0, np.pi, 90)
    pts = np.round(np.c_[40 * np.cos(s), 20 * np.sin(s), np.zeros_like(s)], 3)
    q = Quantizer(decimals=3, unit_mm=1.0, knot_decimals=4)
    fit = fit_chain(pts, 0.005, quantizer=q)
    assert len(fit.curves) == 1

    def cost(g52):
        return lambda kind, c: g52 if kind == "g5.2" else int(c.n_control) - 3

    def kinds(**kw):
        plan = plan_chain(pts, fit, "g5.2", 0.005, q, **kw)
        return [p.stats.get("write_as") for p in plan.pieces if p.curve is not None]

    assert kinds() == ["g5.2"]                      # --allow-growth: no line cost
    assert kinds(line_cost=cost(10), run_lines=3) == ["g5.2"]       # 13 < 89 G01 lines
    assert kinds(line_cost=cost(87), run_lines=3) == ["g5"]         # 90 >= 89: grows
    assert kinds(line_cost=cost(85), run_lines=3) == ["g5.2"]       # 88 < 89


def test_g5_2_never_bigger_on_the_corpus_meander():
    import pathlib

    path = pathlib.Path(__file__).parents[1] / "../shared/corpus/linuxcnc__51MeanderAve.ngc"
    if not path.exists():
        pytest.skip("corpus not present")
    text = path.read_text()
    res = fit_program(read_program(text, str(path)), FitOptions(tol=0.005, format="g5.2"))
    assert res.report["nurbs_curves"] > 0
    assert len(res.text.splitlines()) <= len(text.splitlines())


@pytest.mark.parametrize("fmt", ["g5", "g5.2"])
def test_linuxcnc_chain_restores_the_programs_own_blending(fmt):
    # the program sets its own G64 P/Q; the moves after a fitted chain run with it again
    s = np.linspace(0, np.pi, 200)
    arc = np.round(np.c_[40 * np.cos(s), 20 * np.sin(s)], 3)
    out = ["G21 G90 G17 G94", "G64 P0.02 q0.01", f"G0 X{arc[0, 0]:.3f} Y{arc[0, 1]:.3f} Z0.",
           "G1 F1200"]
    out += [f"X{x:.3f} Y{y:.3f}" for x, y in arc[1:]]
    out += ["G0 Z5.", "G1 X-30. Y-10. Z0.", "M30"]
    text = "\n".join(out) + "\n"
    res = fit_program(read_program(text, "p.ngc"), FitOptions(tol=0.005, format=fmt))
    lines = res.text.splitlines()
    assert lines.count("G64 P0.0012 Q0.0012") == 1
    k = lines.index("G64 P0.0012 Q0.0012")
    restore = lines.index("G64 P0.02 Q0.01", k)
    # after the last curve block and before the next move of the program
    assert lines[restore - 1] == "G01" and lines[restore + 1] == "G0 Z5."
    assert len(lines) < len(out)
    # a program that never states its mode keeps the bounded blending (nothing restated)
    plain = text.replace("G64 P0.02 q0.01\n", "")
    res = fit_program(read_program(plain, "p.ngc"), FitOptions(tol=0.005, format=fmt))
    lines = res.text.splitlines()
    k = lines.index("G64 P0.0012 Q0.0012")
    assert not any(ln.startswith("G64") for ln in lines[k + 1:])


# --- Sinumerik BSPLINE as CAM systems and the manual write it ---------------------------------
def _spline_elements(text):
    return [b for b in read_program(text, "t.mpf").blocks if b.element is not None
            and b.motion == "BSPLINE"]


def test_bspline_without_pl_reads_uniform_knots_and_extra_pl_is_ignored():
    base = "G21 G90\nG0 X0 Y0 Z0\nG1 F100\nBSPLINE SD=3 X1 Y1\nX2 Y0\nX3 Y1\nX4 Y0\nG1\n"
    (b,) = _spline_elements(base)
    assert b.element.knots.tolist() == [0, 0, 0, 0, 1, 2, 2, 2, 2]
    every = base.replace("X1 Y1", "PL=1 X1 Y1").replace("X2 Y0", "PL=1 X2 Y0").replace(
        "X3 Y1", "PL=1 X3 Y1").replace("X4 Y0", "PL=1 X4 Y0")
    (c,) = _spline_elements(every)
    assert c.element.knots.tolist() == b.element.knots.tolist()


def test_bspline_ended_by_a_moving_g1_is_the_spline_then_the_line():
    # the Sinumerik manual's example: the G1 block ends the spline and moves on itself
    alone = ("G21 G90\nG1 X0 Y0 F300 G64\nBSPLINE\nX10 Y20\nX20 Y40\nX50 Y0\nX60 Y-20\n"
             "X80 Y-10\nG1\nX90 Y0\nM30\n")
    moving = alone.replace("G1\nX90 Y0\n", "G1 X90 Y0\n")
    (a,) = _spline_elements(alone)
    (m,) = _spline_elements(moving)
    assert list(m.end[:3]) == [90.0, 0.0, 0.0]
    lo, hi = a.element.domain
    u = np.linspace(lo, hi, 41)
    assert np.allclose(m.element(u), a.element(u), atol=1e-12)     # the same spline first
    s = np.linspace(hi, m.element.domain[1], 11)
    line = m.element(s)
    # then the straight line from the spline's end (80, -10) to (90, 0)
    assert np.allclose(line[:, 1], line[:, 0] - 90.0, atol=1e-12)
    assert np.all(np.diff(line[:, 0]) > 0) and np.allclose(line[[0, -1], 0], [80.0, 90.0])
    nxt = read_program(moving.replace("M30", "G1 X95"), "t.mpf").blocks[-1]
    assert list(nxt.start[:3]) == [90.0, 0.0, 0.0]


@pytest.mark.parametrize("fmt", ["g06.2", "bspline", "g5"])
def test_program_with_a_cam_bspline_fits_around_it(tmp_path, fmt):
    s = np.linspace(0, np.pi, 120)
    arc = np.round(np.c_[100 + 20 * np.cos(s), 20 * np.sin(s)], 3)
    lines = ["G21 G90 G17", "G0 X0 Y0 Z5", "G1 Z-0.5 F400", "G64",
             "BSPLINE SD=3 X10 Y5 F2000", "X20 Y-5", "X30 Y5", "X40 Y0",
             f"G1 X{arc[0, 0]:.3f} Y{arc[0, 1]:.3f}"]
    lines += [f"X{x:.3f} Y{y:.3f}" for x, y in arc[1:]] + ["G0 Z5", "M30"]
    text = "\n".join(lines) + "\n"
    out, _ = fit_text(text, tol=0.005, format=fmt)
    got = out.splitlines()
    k = got.index("BSPLINE SD=3 X10 Y5 F2000")
    assert got[k:k + 5] == lines[4:9]               # the spline's lines together, as written
    assert len(got) < len(lines)
    assert verify_texts(text, out, 0.005).ok
    src, dst = tmp_path / "in.mpf", tmp_path / "out.mpf"     # streamed: the same bytes
    src.write_text(text)
    fit_path(str(src), str(dst), FitOptions(tol=0.005, format=fmt))
    assert dst.read_text() == out
