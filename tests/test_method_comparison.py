"""What the steps of the paper's method buy, as measured by bench/compare_methods.py (issue 3).

The figures come from ``bench/compare_methods.py``; these tests keep the robust part of them, each
with a margin (the measured value is in the comment next to every bound). The measurements are
the bench's: control points of the written curves (coordinates rounded to 1 um as ``nurbspost
fit`` writes them), true point-to-curve distance (Newton projection, two seeds), curvature
``|C' x C''| / |C'|^3`` at 20 equal parameter steps per knot span, extrema counted with a
hysteresis of 1e-3 of the piece's max curvature.

The last tests are defects the measurement found (details in the issue-3 report): regression
tests for those fixed, ``xfail(strict=True)`` for those still open (they fail today; once the fix
lands they pass and the marker must go).
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

from bench_scripts import load_script
from nurbspost.pipeline.options import FitOptions
from nurbspost.core.curve import NurbsCurve
from nurbspost.core.discretize import discretize_element
from nurbspost.core.distance import points_to_polylines
from nurbspost.core.fit import Quantizer, fit_chain
from nurbspost.core.lsq import clamped_knots
from nurbspost.core.path import Arc

TOL = 0.005
CHORD = 0.010
FEED = 3000.0
MM = Quantizer(3, 1.0, 4)
GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "paper101"


# -- the bench's measurements (bench/compare_methods.py's own definitions) ---------------------

_BENCH = load_script("bench/compare_methods.py")
count_extrema = _BENCH.count_extrema
wave_curve = _BENCH.wave_curve  # the synthetic design: 9 control points, 3 inflections

def curvature_samples(curve: NurbsCurve, per_span: int = 20):
    a, b = curve.domain
    t = np.unique(curve.knots[(curve.knots >= a) & (curve.knots <= b)])
    f = np.linspace(0.0, 1.0, per_span + 1)[:-1]
    u = np.r_[(t[:-1, None] + np.diff(t)[:, None] * f).ravel(), b]
    return curve(u), curve.curvature(u)


def curvature_figures(p, k):
    kmax = float(k.max())
    dk = np.abs(np.diff(k))
    return {"extrema": count_extrema(k, 1e-3 * kmax) if kmax > 0 else 0, "tv": float(dk.sum()),
            "kmax": kmax}


def deviation(curve: NurbsCurve, pts) -> np.ndarray:
    """True distance (upper bound): the better of two Newton projections."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    a, b = curve.domain
    return np.minimum(curve.deviation(pts), curve.project(pts, u0=a + (b - a) * s / s[-1])[1])


def figures(pts, design: NurbsCurve | None = None, **kw) -> dict:
    """Fit ``pts`` like ``nurbspost fit`` (rounded output) and measure the result."""
    fit = fit_chain(pts, TOL, quantizer=kw.pop("quantizer", MM), feed=FEED, **kw)
    ctrl = g01 = extrema = 0
    dev = tv = kmax = 0.0
    for piece in fit.pieces:
        seg = pts[piece.start:piece.end + 1]
        if piece.curve is None:
            g01 += len(seg) - 1
            continue
        ctrl += piece.curve.n_control
        dev = max(dev, float(deviation(piece.curve, seg).max()))
        st = curvature_figures(*curvature_samples(piece.curve))
        extrema += st["extrema"]
        tv += st["tv"]
        kmax = max(kmax, st["kmax"])
    out = {"ctrl": ctrl, "g01": g01, "out_per_pt": (ctrl + g01) / len(pts), "dev": dev,
           "extrema": extrema, "tv": tv, "rmin": 1 / kmax if kmax else np.inf}
    if design is not None:
        dp = design(np.linspace(*design.domain, 20000))
        d = np.full(len(dp), np.inf)
        for piece in fit.pieces:
            d = np.minimum(d, piece.curve.deviation(dp) if piece.curve is not None else
                           points_to_polylines(dp, [pts[piece.start:piece.end + 1]]))
        out["design_dev"] = float(d.max())
    return out


def design_extrema(curve: NurbsCurve) -> int:
    k = curve.curvature(np.linspace(*curve.domain, 20000))
    return count_extrema(k, 1e-3 * k.max())


def chord_error(design: NurbsCurve, pts) -> float:
    return float(points_to_polylines(design(np.linspace(*design.domain, 20000)), [pts]).max())


# -- test paths --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def wave():
    return wave_curve()


@pytest.fixture(scope="module")
def wave_1um(wave):
    """The design discretised by chord error 10 um, points rounded to 1 um (154 points)."""
    return discretize_element(wave, CHORD, 3).points


@pytest.fixture(scope="module")
def wave_exact(wave):
    return discretize_element(wave, CHORD).points


@pytest.fixture(scope="module")
def golden():
    nc, dxf = GOLDEN / "discretized.nc", GOLDEN / "design.dxf"
    if not (nc.exists() and dxf.exists()):
        pytest.skip("golden/paper101 not there")
    from nurbspost.dxf.reader import read_dxf
    from nurbspost.gcode.reader import find_chains, read_program

    chains = find_chains(read_program(nc.read_text(), str(nc)))
    design = [e for e in read_dxf(str(dxf)).elements if isinstance(e, NurbsCurve)][0]
    return chains[0].points, design


# -- the measurement itself --------------------------------------------------------------------

def test_extrema_count_of_the_designs(wave):
    # 4 curvature maxima + 3 inflections (|k| = 0 minima)
    assert design_extrema(wave) == 7
    circle = NurbsCurve(2, [0, 0, 0, 1, 1, 1], [[1, 0, 0], [1, 1, 0], [0, 1, 0]], [1, 2 ** -0.5, 1])
    assert design_extrema(circle) == 0


def test_golden_design_has_the_papers_seven_extrema(golden):
    assert design_extrema(golden[1]) == 7


# -- what the method keeps and buys ------------------------------------------------------------

@pytest.mark.parametrize("kw", [{}, {"parameters": "centripetal"}, {"method": "lsq"},
                                {"max_shift": 0.0}, {"min_radius": 100.0}],
                         ids=["chord", "centripetal", "lsq", "no-presets", "presets-R100"])
def test_every_method_keeps_the_tolerance(wave_1um, kw):
    r = figures(wave_1um, **kw)
    assert r["dev"] <= TOL  # measured: 3.86, 0.53, 4.72, 3.86, 0.53 um


def test_default_fit_of_the_wave_is_compact_close_and_smooth(wave, wave_1um):
    r = figures(wave_1um, wave)
    assert r["g01"] == 0
    assert r["ctrl"] <= 0.40 * len(wave_1um)                  # 43 of 154 (0.279)
    assert r["extrema"] <= 2 * design_extrema(wave)           # 7, the design's 7
    # closer to the design than the G01 chords are (the paper's "accuracy doubled")
    assert r["design_dev"] <= 0.6 * chord_error(wave, wave_1um)  # 4.05 um against 9.85 um


def test_golden_example(golden):
    pts, design = golden
    r = figures(pts, design)
    assert r["g01"] == 0
    assert r["ctrl"] <= len(pts) / 3                          # 23; the paper's bound 33.7
    assert r["extrema"] <= 2 * 7                              # 10
    assert r["design_dev"] <= 0.5 * chord_error(design, pts)  # 2.49 um against 9.79 um


def test_chord_is_the_default_and_no_worse_than_centripetal(wave_1um):
    assert FitOptions().parameters == "chord"
    assert inspect.signature(fit_chain).parameters["parameters"].default == "chord"
    chord = figures(wave_1um)
    centripetal = figures(wave_1um, parameters="centripetal")
    # measured before the feature-free attempt existed: 43 against 154 control points
    # (centripetal fell back to interpolation), 7 against 45 extrema. Since centripetal's
    # feature knots fail, it is fitted from the end points alone: 43 control points and 9
    # extrema against chord's 45 and 7 (the design's own 7) -- chord keeps the curvature
    # shape, at 2 control points more
    assert chord["extrema"] <= centripetal["extrema"]
    assert chord["extrema"] <= 7
    assert chord["out_per_pt"] <= 1.1 * centripetal["out_per_pt"]


def test_median_refinement_beats_worst_point_insertion(wave_1um):
    paper = figures(wave_1um)
    lsq = figures(wave_1um, method="lsq")
    # measured: 43 against 56 control points, 7 against 17 curvature extrema
    assert paper["ctrl"] <= lsq["ctrl"]
    assert paper["extrema"] <= 0.6 * lsq["extrema"]


def test_exact_points_are_fitted_as_compactly_as_rounded_ones(wave_exact):
    r = figures(wave_exact)
    # before b07917c the median refinement gave up when the only violating point was itself a
    # feature (interval to its right too short to split): interpolation, 154 of 154
    assert r["g01"] == 0
    assert r["ctrl"] <= 0.40 * len(wave_exact)                # 43 of 154 (0.279)
    assert r["extrema"] <= 2 * 7                              # 7


# -- defects found by the measurement (see the issue-3 report) ---------------------------------

def test_median_refinement_keeps_the_ellipse_curvature_shape():
    from nurbspost.dxf.geometry import conic_nurbs

    ellipse = conic_nurbs(np.zeros(3), np.array([60.0, 0, 0]), np.array([0, 30.0, 0]),
                          np.radians(-40), np.radians(260))
    assert design_extrema(ellipse) == 3
    pts = discretize_element(ellipse, CHORD, 3).points
    r = figures(pts)
    assert r["extrema"] <= 5                                  # 3 (35 ctrl); 7 (40) before


def test_lsq_fits_the_helix_compactly_without_end_hooks():
    step = 2 * np.arccos(1 - CHORD / 25.06)  # chord error 10 um on the 25.06 mm radius
    t = np.linspace(0.0, 4 * np.pi, int(np.ceil(4 * np.pi / step)) + 1)
    pts = np.round(np.c_[25 * np.cos(t), 25 * np.sin(t), 8 / (2 * np.pi) * t], 3)
    r = figures(pts, method="lsq")
    assert r["out_per_pt"] <= 0.5                             # 1.0 today; 0.32 with the fix
    assert r["rmin"] >= 0.8 * 25.06                           # 22.7 mm with the fix


def test_a_noisy_straight_line_is_one_straight_curve():
    x = np.linspace(0.0, 100.0, 201)
    line = np.c_[x, 0.3 * x, np.zeros_like(x)]
    noisy = np.round(line + np.random.default_rng(3).uniform(-0.001, 0.001, line.shape), 3)
    r = figures(noisy)
    assert r["out_per_pt"] <= 0.2                             # 0.995 today; 0.02 (4 ctrl) with
    assert r["rmin"] >= 1000.0                                # noise_factor=3: R 6e5 mm


# -- defects the measurement found that are fixed: regression tests -----------------------------

def test_preset_points_do_not_roughen_the_curvature():
    """Before 8d53ada every moved point was interpolated: with R_c above every three-point radius
    of a rounded arc the fit went from 7 to 56 control points, TV(k) from 0.0006 to 0.0158 /mm
    and its smallest radius from 148.4 down to 142.4 mm (the step lowered the radius it is meant
    to raise)."""
    step = 2 * np.arccos(1 - 0.009 / 150)  # chords of 9 um sagitta on R 150 mm
    t = np.linspace(0.0, 1.2, int(np.ceil(1.2 / step)) + 1)
    pts = np.round(np.c_[150 * np.cos(t), 150 * np.sin(t), np.zeros_like(t)], 3)
    plain = figures(pts, max_shift=0.0)
    preset = figures(pts, min_radius=160.0)
    assert plain["g01"] == preset["g01"] == 0
    assert preset["tv"] <= 1.5 * plain["tv"]                  # 0.00052 against 0.00061 /mm
    assert preset["rmin"] >= 0.99 * plain["rmin"]             # 149.4 against 148.4 mm
    assert preset["ctrl"] <= 3 * plain["ctrl"]                # 11 against 7


def test_an_arc_from_our_own_discretiser_is_one_curve():
    """With the chord tolerance estimated as 1.5 x the median vertex sagitta (3.8 um here: the
    rounding re-check of ``discretize`` bisected most 10 um chords), vertices at the real 10 um
    were corners and the bow cap rejected the arc itself: 8 pieces, 40 of 89 segments G01."""
    arc = Arc([150.0, 0, 0], [150 * np.cos(1.2), 150 * np.sin(1.2), 0], [0, 0, 0])
    pts = discretize_element(arc, CHORD, 3).points
    r = figures(pts)
    assert r["g01"] == 0
    assert r["ctrl"] <= 0.2 * len(pts)                        # 7 of 90
