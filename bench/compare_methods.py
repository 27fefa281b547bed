#!/usr/bin/env python3
"""What each step of the paper's fitting method buys (issue 3): a table of figures.

    .venv/bin/python bench/compare_methods.py              # everything (about 5 minutes)
    .venv/bin/python bench/compare_methods.py --quick      # golden + synthetic paths (10 s)
    .venv/bin/python bench/compare_methods.py --paths helix,ellipse --methods chord,centripetal
    .venv/bin/python bench/compare_methods.py --quick --proposals   # + the suggested fixes

For every test path and every fitter variant it prints control points per input point, the
max true distance of the cutter points to the *written* curve (control points and knots
rounded as the writer prints them), the max distance of the design curve to the fit (where the
path samples a known curve), curvature smoothness (number of curvature extrema, max |dk/ds|,
total variation of k, smallest radius) and the fit time. Figures, not assertions (the robust
part is kept by tests/test_method_comparison.py); timings are indicative only (shared machines).

Fitter variants (all at 5 um; the paper variants call ``fit_chain`` as ``nurbspost fit`` does:
written-number rounding, feed from the program, F3000 for the synthetic paths):

=============  ===================================================================================
chord          ``method="paper"``, chord-length parameters (the default)
centripetal    ``method="paper"``, ``parameters="centripetal"`` (the paper's eqs. 6-8)
lsq            ``method="lsq"``: the first fitter (uniform knots + knot beside the worst point)
no-presets     paper, chord, preset-point step disabled (``max_shift=0``)
presets-R100   paper, chord, preset step forced on: ``min_radius=100`` mm. With the programs'
               feeds ``R_c = F^2 / a_n`` is 2.5 mm at F3000 and no synthetic or golden point is
               below it, so there "chord" and "no-presets" coincide.
no-features    paper, chord, initial knots at the ends and preset points only (no inflections,
               no curvature maxima): what the feature step buys over plain median refinement
chord-exact    "chord" without the output rounding (``quantizer=None``)
chord-free     "chord" without the contour band and the never-bigger rule (``contour_tol=inf``,
               ``allow_growth=True``): what the splprep variants below are held to, for a
               like-for-like count on faceted programs
centr-exact    "centripetal" without the output rounding
scipy          ``scipy.interpolate.make_splprep`` per segment region (the same regions as
               ``fit_chain``), smoothing factor ``s`` searched by bisection on ``log s`` for the
               fewest control points whose *rounded* curve keeps every point within ``tol``
               (true distance, Newton from scipy's parameters), as the issue asks
scipy+bow      the same, also requiring what ``fit_chain`` requires between points: no chord
               bowed away from by more than ``tol`` plus its three-point sagitta
splprep        FITPACK's classic ``scipy.interpolate.splprep`` (its own knot placement for
               ``s``), tuned the same way (bisection on ``s`` for the fewest control points
               whose rounded curve keeps every point within ``tol``), same regions
splprep+bow    the same with the bow rule of "scipy+bow"
=============  ===================================================================================

``--proposals`` adds two other readings of "centripetal", with ``core.lsq.chord_parameters``
wrapped at run time (nothing is modified on disk): ``centr-pchip`` (the features' centripetal
values joined by a C1 monotone map of arc length instead of a piecewise-linear one) and
``centr-perpt`` (classic per-point centripetal parameters). The fixes this bench suggested for
``core/fit.py`` and ``core/segment.py`` (end-gap knots, short-interval splits, chord-tolerance
quantile, feature-free attempt, preset runs) are in the package now; :func:`replaced` is the
tool to try the next one.

Columns
-------
* ``ctrl/pt``: control points of all NURBS pieces / input points; ``out/pt``: (control points +
  segments left as G01) / input points, the output size; ``g01``: segments left as G01.
* ``dev``: max over cutter points of the true distance to their piece's written curve, um: the
  smaller of two Newton projections (seeded by the curve's dense sampling and by the points'
  arc length), each a local minimum and so an upper bound, independent of the fitter.
* ``design``: max over 20000 design points (equal parameter steps) of the distance to the
  nearest piece (curve or kept G01 polyline), um: the paper's Fig. 10 measure.
* ``extr``: number of curvature extrema (local maxima + minima of the unsigned curvature
  ``k = |C' x C''| / |C'|^3``) of each fitted piece sampled at 20 equal parameter steps per knot
  span, summed over pieces. Ripples are ignored with a hysteresis of ``1e-3`` times the piece's
  max ``k``: an extremum counts only when ``k`` moves away from it by more than that (zig-zag
  rule). ``ex1%``: the same with ``1e-2``. The design's own counts (same rule, 20000 samples)
  are in the path header. Unsigned ``k`` makes an inflection a minimum (``k = 0``). For constant
  curvature designs (helix, arc) every ripple of a polynomial fit counts; read TV(k) there.
* ``dk/ds``: max ``|dk/ds|`` by finite differences on the same samples (``ds`` the chord
  between samples), within pieces, 1/mm^2.
* ``TV(k)``: total variation of ``k`` along the pieces (sum of ``|dk|``), 1/mm; the design's is
  in the header. A faithful fit has about the design's TV; oscillation adds to it.
* ``Rmin``: smallest radius of curvature of the fit, mm (it limits the feed).
* ``ms``: fitting time (the whole ``s`` search for scipy).

The GPL corpus files are read from ``shared/corpus`` beside the project only (never copied); a missing
golden example or corpus file is skipped with a note.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nurbspost.core.curve import NurbsCurve
from nurbspost.core.discretize import discretize_element
from nurbspost.core.distance import points_to_polylines
from nurbspost.core.fit import Quantizer, fit_chain
from nurbspost.core.lsq import clamped_knots
from nurbspost.core.segment import estimate_chord_tolerance, split_regions

ROOT = Path(__file__).resolve().parent.parent
CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus"  # beside the project
CORPUS_FILES = ("linuxcnc__51MeanderAve.ngc", "camotics__flower_mold.nc")
GOLDEN = ROOT / "golden" / "paper101"

TOL = 0.005               # mm
CHORD = 0.010             # mm, CAM chord tolerance of the synthetic discretisations
FEED = 3000.0             # mm/min of the synthetic paths (the golden example's feed)
SAMPLES_PER_SPAN = 20     # curvature sampling of fitted pieces
RIPPLE = 1e-3             # extrema hysteresis, relative to the piece's max curvature
RIPPLE_COARSE = 1e-2      # the same, coarser: ripples a 5 um fit is allowed to make
DESIGN_SAMPLES = 20000
MIN_POINTS = 5            # fit_chain's default: shorter regions stay G01
MM = Quantizer(3, 1.0, 4)  # how nurbspost fit writes a mm program (pipeline/fit.py KNOT_DECIMALS)


# =============================================================================================
# curvature measurements

def count_extrema(k: np.ndarray, delta: float) -> int:
    """Interior local extrema of the sequence ``k`` with hysteresis ``delta`` (zig-zag rule):
    a maximum counts when ``k`` later falls more than ``delta`` below it, a minimum when it later
    rises more than ``delta`` above it, the previous turn having been confirmed the same way."""
    k = np.asarray(k, dtype=float)
    if k.size < 3:
        return 0
    n, direction = 0, 0
    lo = hi = k[0]
    cand = k[0]
    for v in k[1:].tolist():
        if direction == 0:
            lo, hi = min(lo, v), max(hi, v)
            if hi - k[0] > delta and v == hi:
                direction, cand = 1, v
            elif k[0] - lo > delta and v == lo:
                direction, cand = -1, v
        elif direction > 0:
            if v > cand:
                cand = v
            elif cand - v > delta:
                n, direction, cand = n + 1, -1, v
        else:
            if v < cand:
                cand = v
            elif v - cand > delta:
                n, direction, cand = n + 1, 1, v
    return n


def curvature_stats(k: np.ndarray, pts: np.ndarray) -> dict:
    """Extrema (hysteresis ``RIPPLE`` and ``RIPPLE_COARSE`` of the max), max |dk/ds|, total
    variation and max k of one densely sampled piece."""
    kmax = float(k.max(initial=0.0))
    ds = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    dk = np.abs(np.diff(k))
    ok = ds > 1e-12
    return {"extrema": count_extrema(k, RIPPLE * kmax) if kmax > 0 else 0,
            "extrema_coarse": count_extrema(k, RIPPLE_COARSE * kmax) if kmax > 0 else 0,
            "dkds": float((dk[ok] / ds[ok]).max(initial=0.0)),
            "tv": float(dk.sum()), "kmax": kmax}


def point_deviation(curve: NurbsCurve, pts: np.ndarray, u0=None) -> np.ndarray:
    """True distance of ``pts`` to ``curve``: the smaller of two Newton projections, one seeded
    by the curve's dense sampling (:meth:`NurbsCurve.deviation`), one by the points' polyline
    arc length mapped onto the domain (or ``u0``). Each is a local minimum, hence an upper
    bound of the true distance; a single seed can land on the wrong branch of a curve that
    loops between two points."""
    d = curve.deviation(pts)
    if u0 is None:
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        a, b = curve.domain
        u0 = a + (b - a) * s / s[-1] if s[-1] > 0 else np.full(len(pts), a)
    return np.minimum(d, curve.project(pts, u0=u0)[1])


def sample_piece(curve: NurbsCurve, per_span: int = SAMPLES_PER_SPAN):
    a, b = curve.domain
    t = np.unique(curve.knots[(curve.knots >= a) & (curve.knots <= b)])
    f = np.linspace(0.0, 1.0, per_span + 1)[:-1]
    u = np.concatenate([(t[:-1, None] + (t[1:] - t[:-1])[:, None] * f[None, :]).ravel(), [b]])
    return curve(u), curve.curvature(u)


# =============================================================================================
# test paths

@dataclass
class Design:
    """A known curve: ``points(n)`` and ``curvature(n)`` at ``n`` equal parameter steps."""

    points_fn: object
    curvature_fn: object

    def dense(self, n: int = DESIGN_SAMPLES):
        return self.points_fn(n), self.curvature_fn(n)


def nurbs_design(curve: NurbsCurve) -> Design:
    a, b = curve.domain
    return Design(lambda n: curve(np.linspace(a, b, n)),
                  lambda n: curve.curvature(np.linspace(a, b, n)))


@dataclass
class TestPath:
    name: str
    chains: list                      # [(points (m, 3) mm, feed mm/min or None)]
    quantizer: Quantizer = MM
    design: Design | None = None
    note: str = ""

    @property
    def n_points(self) -> int:
        return int(sum(len(p) for p, _ in self.chains))


def pad3(p):
    p = np.asarray(p, dtype=float)
    return np.c_[p, np.zeros(len(p))] if p.shape[1] == 2 else p


def chord_sampling(f, kappa, t0, t1, chord=CHORD, n_dense=200001):
    """Parameters of a polyline whose chords have sagitta about ``chord`` (equidistribution of
    ``ds / sqrt(8 chord / k)``), like a CAM chord-error discretisation of a smooth curve."""
    t = np.linspace(t0, t1, n_dense)
    p = f(t)
    ds = np.linalg.norm(np.diff(p, axis=0), axis=1)
    k = kappa(0.5 * (t[1:] + t[:-1]))
    step = np.sqrt(8.0 * chord / np.maximum(k, 1e-9))
    w = np.concatenate([[0.0], np.cumsum(ds / step)])
    n = max(1, int(np.ceil(w[-1])))
    return np.interp(np.linspace(0.0, w[-1], n + 1), w, t)


def rounded(p, decimals=3):
    r = np.round(np.asarray(p, dtype=float), decimals)
    keep = np.r_[True, np.any(r[1:] != r[:-1], axis=1)]
    return r[keep]


def wave_curve() -> NurbsCurve:
    """Synthetic planar cubic design: 9 control points, uniform clamped knots (5 interior),
    242 mm long, 3 inflections and 4 curvature maxima (radii 28.3, 25.2, 16.9, 18.6 mm), every
    extremum with a prominence of at least 47 % of the max curvature (no shallow shoulders that
    a 5 um fit could not resolve)."""
    cp = np.array([[0, 0], [5, 30], [30, 50], [65, 35], [85, 50], [110, 35], [115, -10],
                   [145, -40], [170, -15]], float)
    t = clamped_knots(np.linspace(0.0, 1.0, 7)[1:-1], 0.0, 1.0)
    return NurbsCurve(3, t, pad3(cp))


def ellipse(a=60.0, b=30.0, t0=np.radians(-40), t1=np.radians(220)):
    f = lambda t: np.c_[a * np.cos(t), b * np.sin(t), np.zeros_like(t)]  # noqa: E731
    k = lambda t: a * b / (a * a * np.sin(t) ** 2 + b * b * np.cos(t) ** 2) ** 1.5  # noqa: E731
    return f, k, t0, t1


def helix(r=25.0, pitch=8.0, turns=2.0):
    c = pitch / (2 * np.pi)
    f = lambda t: np.c_[r * np.cos(t), r * np.sin(t), c * t]  # noqa: E731
    k = lambda t: np.full_like(np.asarray(t, float), r / (r * r + c * c))  # noqa: E731
    return f, k, 0.0, 2 * np.pi * turns


def clothoid(a2=2500.0, s0=20.0, s1=220.0):
    """Euler spiral ``k(s) = s / a2``: radius 125 mm down to 11.4 mm over 200 mm."""
    from scipy.special import fresnel

    sc = np.sqrt(np.pi * a2)

    def f(s):
        ss, cc = fresnel(np.asarray(s, float) / sc)
        return np.c_[sc * cc, sc * ss, np.zeros_like(ss)]
    return f, (lambda s: np.asarray(s, float) / a2), s0, s1


def analytic_path(name, fn, decimals=3, note=""):
    f, k, t0, t1 = fn
    u = chord_sampling(f, k, t0, t1)
    pts = f(u)
    if decimals is not None:
        pts = rounded(pts, decimals)
    design = Design(lambda n: f(np.linspace(t0, t1, n)), lambda n: k(np.linspace(t0, t1, n)))
    return TestPath(name, [(pts, FEED)], design=design, note=note)


def synthetic_paths() -> list[TestPath]:
    cur = wave_curve()
    exact = discretize_element(cur, CHORD).points
    rnd = discretize_element(cur, CHORD, 3).points
    from nurbspost.core.path import Arc

    arc = Arc([150.0, 0.0, 0.0], [150.0 * np.cos(1.2), 150.0 * np.sin(1.2), 0.0], [0.0, 0.0, 0.0])
    arc_pts = discretize_element(arc, CHORD, 3).points
    arc_f = helix(150.0, 0.0)[0]  # the same circle, as a function of the angle
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 100.0, 201)
    line = np.c_[x, 0.3 * x, np.zeros_like(x)]
    noisy = np.round(line + rng.uniform(-0.001, 0.001, line.shape), 3)
    a, b = line[0], line[-1]
    return [
        TestPath("cubic exact", [(exact, FEED)], design=nurbs_design(cur),
                 note="9-point cubic, 3 inflections, chord 10 um, exact points"),
        TestPath("cubic 1um", [(rnd, FEED)], design=nurbs_design(cur),
                 note="same, points rounded to 1 um (chords re-checked)"),
        TestPath("arc R150 1um", [(arc_pts, FEED)],
                 design=Design(lambda n: arc_f(np.linspace(0.0, 1.2, n)),
                               lambda n: np.full(n, 1 / 150)),
                 note="R 150 mm over 1.2 rad by nurbspost's own discretize, 10 um, rounded 1 um"),
        analytic_path("ellipse 1um", ellipse(),
                      note="a=60 b=30, -40..220 deg, chord 10 um, rounded 1 um"),
        analytic_path("helix 1um", helix(),
                      note="r=25 pitch 8, 2 turns, chord 10 um, rounded 1 um"),
        analytic_path("clothoid 1um", clothoid(),
                      note="k = s/2500, s 20..220 mm, chord 10 um, rounded 1 um"),
        TestPath("noisy line", [(noisy, FEED)],
                 design=Design(lambda n: a + np.linspace(0, 1, n)[:, None] * (b - a),
                               lambda n: np.zeros(n)),
                 note="104.4 mm, 0.5 mm steps, uniform +-1 um noise per coordinate, rounded 1 um"),
    ]


def golden_path() -> TestPath | None:
    nc, dxf = GOLDEN / "discretized.nc", GOLDEN / "design.dxf"
    if not (nc.exists() and dxf.exists()):
        return None
    from nurbspost.dxf.reader import read_dxf
    from nurbspost.gcode.reader import find_chains, read_program

    prog = read_program(nc.read_text(), str(nc))
    design = [e for e in read_dxf(str(dxf)).elements if isinstance(e, NurbsCurve)][0]
    chains = [(c.points, c.feed) for c in find_chains(prog)]
    return TestPath("golden paper101", chains, design=nurbs_design(design),
                    note="golden/paper101/discretized.nc: the paper's 8-point design, chord 10 um")


def corpus_paths() -> list[TestPath]:
    from nurbspost.gcode.fanuc import units_scale
    from nurbspost.gcode.reader import find_chains, read_program

    out = []
    for name in CORPUS_FILES:
        path = CORPUS / name
        if not path.exists():
            print(f"note: {path} not found, skipped", file=sys.stderr)
            continue
        prog = read_program(path.read_bytes().decode("utf-8", errors="surrogateescape"), str(path))
        unit, decimals = units_scale(prog.units)
        chains = [(c.points, c.feed) for c in find_chains(prog)]
        out.append(TestPath(name, chains, quantizer=Quantizer(decimals, unit, 4),
                            note=f"{len(chains)} chains, {prog.units}, read from {CORPUS}"))
    return out


# =============================================================================================
# fitter variants: each returns a list of (start, end, curve or None)

@contextlib.contextmanager
def replaced(module: str, attr: str, make):
    """Replace ``module.attr`` by ``make(original)`` for the duration, also where
    ``nurbspost.core.fit`` imported the same object by name (``from .features import ...``)."""
    import importlib

    home = importlib.import_module(module)
    orig = getattr(home, attr)
    new = make(orig)
    mods = {id(m): m for m in (home, importlib.import_module("nurbspost.core.fit"))}.values()
    saved = [m for m in mods if getattr(m, attr, None) is orig]
    for m in saved:
        setattr(m, attr, new)
    try:
        yield
    finally:
        for m in saved:
            setattr(m, attr, orig)


def _ends_and_presets(orig):
    """Feature points reduced to the ends and the preset points."""
    def feature_points(points, preset_mask=None, **_):
        m = len(points)
        extra = np.flatnonzero(preset_mask) if preset_mask is not None else []
        return np.unique(np.r_[0, m - 1, extra]).astype(np.int64)
    return feature_points


def ends_only_features():
    """Make the paper fitter start from the ends and the preset points only."""
    return replaced("nurbspost.core.features", "feature_points", _ends_and_presets)


def paper_variant(**kw):
    quantize = kw.pop("quantize", True)
    no_features = kw.pop("no_features", False)

    def run(points, feed, quantizer):
        ctx = ends_only_features() if no_features else contextlib.nullcontext()
        with ctx:
            fit = fit_chain(points, TOL, quantizer=quantizer if quantize else None, feed=feed, **kw)
        return [(p.start, p.end, p.curve) for p in fit.pieces]
    return run


def _as_curve(spl, length: float, quantizer: Quantizer | None) -> NurbsCurve:
    c = np.asarray(spl.c)
    if c.shape[0] != len(spl.t) - 4:
        c = c.T
    curve = NurbsCurve(3, spl.t, c).reparametrized(0.0, length)
    return quantizer.curve(curve) if quantizer is not None else curve


def _splprep(x: np.ndarray, s: float):
    """``make_splprep`` (scipy >= 1.15) or, on older scipy, FITPACK's ``splprep``; returns a
    spline with ``t`` and ``c`` ``(n, ndim)`` and the data parameters."""
    try:
        from scipy.interpolate import make_splprep
    except ImportError:  # pragma: no cover - scipy < 1.15
        from types import SimpleNamespace

        from scipy.interpolate import splprep

        (t, c, _), u = splprep(x.T, s=s, k=3)
        n = len(t) - 4
        return SimpleNamespace(t=t, c=np.asarray(c)[:, :n].T), u
    return make_splprep(x.T, s=s, k=3)


def _fitpack_splprep(x: np.ndarray, s: float):
    """FITPACK's classic ``scipy.interpolate.splprep`` (knots chosen by FITPACK's own
    smoothing-spline knot placement for ``s``); same return shape as :func:`_splprep`."""
    from types import SimpleNamespace

    from scipy.interpolate import splprep

    (t, c, _), u = splprep(x.T, s=s, k=3)
    n = len(t) - 4
    return SimpleNamespace(t=t, c=np.asarray(c)[:, :n].T), u


def _scipy_region(x: np.ndarray, tol: float, quantizer: Quantizer, bow: bool,
                  prep=_splprep):
    """Fewest-control-point ``make_splprep`` fit of one region whose rounded curve keeps every
    point within ``tol`` (and, with ``bow``, every chord within the fitter's bow allowance);
    bisection on ``log s``, keeping the best feasible fit seen (the feasible set is not
    exactly an interval), stopped early once a fit with the fewest control points a cubic has
    (4) is feasible (the short regions of faceted CAM programs). ``None`` when even ``s = 0``
    (interpolation) is infeasible."""
    import warnings

    from nurbspost.core.fit_problem import _sagitta_allowance, chord_bow_excess

    m = len(x)
    length = float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())
    allowance = tol + _sagitta_allowance(x) if bow else None

    def attempt(s):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                spl, u = prep(x, s)
        except Exception:  # noqa: BLE001 - FITPACK refusals count as infeasible
            return None
        curve = _as_curve(spl, length, quantizer)
        uf, dev = curve.project(x, u0=np.asarray(u) * length)
        if not dev.max() <= tol:
            return None
        if bow and chord_bow_excess(curve, x, uf, allowance).max() > 0:
            return None
        return curve

    best = attempt(0.0)
    s_hi = m * tol * tol
    top = attempt(s_hi)
    if top is not None:
        return top
    lo, hi = np.log(1e-8 * s_hi), np.log(s_hi)
    for _ in range(18):
        if best is not None and best.n_control <= 4:
            break  # a cubic has no fewer control points: the search cannot do better
        mid = 0.5 * (lo + hi)
        c = attempt(float(np.exp(mid)))
        if c is None:
            hi = mid
        else:
            lo = mid
            if best is None or c.n_control <= best.n_control:
                best = c
    return best


def scipy_variant(bow: bool, prep=_splprep):
    def run(points, feed, quantizer):
        pts = np.asarray(points, dtype=float)
        chord_tol = estimate_chord_tolerance(pts) if len(pts) >= 3 else 0.0
        regions = split_regions(pts, TOL, chord_tol=chord_tol)
        out = []
        for a, b in regions:
            if b - a + 1 < MIN_POINTS:
                out.append((a, b, None))
                continue
            out.append((a, b, _scipy_region(pts[a:b + 1], TOL, quantizer, bow, prep)))
        return out
    return run


METHODS = {
    "chord": paper_variant(),
    "centripetal": paper_variant(parameters="centripetal"),
    "lsq": paper_variant(method="lsq"),
    "no-presets": paper_variant(max_shift=0.0),
    "presets-R100": paper_variant(min_radius=100.0),
    "no-features": paper_variant(no_features=True),
    "chord-exact": paper_variant(quantize=False),
    "chord-free": paper_variant(contour_tol=np.inf, allow_growth=True),
    "centr-exact": paper_variant(parameters="centripetal", quantize=False),
    "scipy": scipy_variant(bow=False),
    "scipy+bow": scipy_variant(bow=True),
    "splprep": scipy_variant(bow=False, prep=_fitpack_splprep),
    "splprep+bow": scipy_variant(bow=True, prep=_fitpack_splprep),
}


# ---------------------------------------------------------------------------------------------
# proposals (--proposals): the same fitter with one package function wrapped at run time, to
# show the figures of an alternative; no file is modified.

def _patched(module: str, attr: str, make, inner):
    """Run ``inner`` with ``module.attr`` replaced by ``make(original)`` (see :func:`replaced`)."""
    def run(points, feed, quantizer):
        with replaced(module, attr, make):
            return inner(points, feed, quantizer)
    return run


def _centripetal_pchip(orig):
    """Centripetal knots at the features, data parameters by a monotone C1 (PCHIP) map of arc
    length through them instead of the piecewise-linear one (the speed no longer jumps)."""
    from scipy.interpolate import PchipInterpolator

    def chord_parameters(points, feature_idx=None, exponent=1.0):
        if feature_idx is None or exponent == 1.0:
            return orig(points, feature_idx, exponent)
        pts = np.asarray(points, dtype=float)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        f = np.unique(np.asarray(feature_idx))
        uf = np.concatenate([[0.0], np.cumsum(np.diff(s[f]) ** exponent)])
        u = PchipInterpolator(s[f], uf)(s) if len(f) >= 3 else np.interp(s, s[f], uf)
        return u * (s[-1] / uf[-1])
    return chord_parameters


def _centripetal_per_point(orig):
    """Classic centripetal parameters (``|dP| ** 0.5`` at every point), features ignored."""
    return lambda points, feature_idx=None, exponent=1.0: orig(points, None, exponent)


PROPOSALS = {
    "centr-pchip": _patched("nurbspost.core.fit", "chord_parameters", _centripetal_pchip,
                            paper_variant(parameters="centripetal")),
    "centr-perpt": _patched("nurbspost.core.fit", "chord_parameters", _centripetal_per_point,
                            paper_variant(parameters="centripetal")),
}


# =============================================================================================
# measuring one (path, method)

def measure(path: TestPath, method: str) -> dict:
    fitter = METHODS.get(method) or PROPOSALS[method]
    ctrl = g01 = extrema = extrema_coarse = 0
    dev = dkds = tv = kmax = 0.0
    seconds = 0.0
    pieces_all = []
    for pts, feed in path.chains:
        t0 = time.perf_counter()
        pieces = fitter(pts, feed, path.quantizer)
        seconds += time.perf_counter() - t0
        for a, b, curve in pieces:
            if curve is None:
                g01 += b - a
                pieces_all.append(("g01", pts[a:b + 1]))
                continue
            ctrl += curve.n_control
            dev = max(dev, float(point_deviation(curve, pts[a:b + 1]).max()))
            p, k = sample_piece(curve)
            st = curvature_stats(k, p)
            extrema += st["extrema"]
            extrema_coarse += st["extrema_coarse"]
            dkds, tv, kmax = max(dkds, st["dkds"]), tv + st["tv"], max(kmax, st["kmax"])
            pieces_all.append(("curve", curve))
    n = path.n_points
    out = {"ctrl_per_pt": ctrl / n, "out_per_pt": (ctrl + g01) / n, "ctrl": ctrl, "g01": g01,
           "dev_um": 1e3 * dev, "extrema": extrema, "extrema_coarse": extrema_coarse,
           "dkds": dkds, "tv": tv, "rmin": 1.0 / kmax if kmax > 0 else np.inf,
           "ms": 1e3 * seconds, "design_um": np.nan}
    if path.design is not None:
        dp, _ = path.design.dense()
        d = np.full(len(dp), np.inf)
        for kind, obj in pieces_all:
            if kind == "curve":
                d = np.minimum(d, obj.deviation(dp))
            else:
                d = np.minimum(d, points_to_polylines(dp, [obj]))
        out["design_um"] = 1e3 * float(d.max())
    return out


def design_stats(path: TestPath) -> dict:
    p, k = path.design.dense()
    st = curvature_stats(k, p)
    st["rmin"] = 1.0 / st["kmax"] if st["kmax"] > 0 else np.inf
    return st


def chord_error_vs_design(path: TestPath) -> float:
    """Max distance of the design to the input polyline (the CAM chord error), um."""
    dp, _ = path.design.dense()
    return 1e3 * float(points_to_polylines(dp, [c for c, _ in path.chains]).max())


HEAD = (f"  {'method':12s} {'ctrl/pt':>7s} {'out/pt':>6s} {'g01':>5s} {'dev um':>6s} "
        f"{'design':>6s} {'extr':>5s} {'ex1%':>4s} {'dk/ds':>8s} {'TV(k)':>8s} {'Rmin mm':>8s} "
        f"{'ms':>7s}")


def row(method: str, r: dict) -> str:
    des = "-" if np.isnan(r["design_um"]) else f"{r['design_um']:6.3f}"
    return (f"  {method:12s} {r['ctrl_per_pt']:7.3f} {r['out_per_pt']:6.3f} {r['g01']:5d} "
            f"{r['dev_um']:6.3f} {des:>6s} {r['extrema']:5d} {r['extrema_coarse']:4d} "
            f"{r['dkds']:8.2e} {r['tv']:8.4f} {r['rmin']:8.2f} {r['ms']:7.1f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the corpus files")
    ap.add_argument("--paths", default="", help="comma-separated substrings of path names")
    ap.add_argument("--methods", default=",".join(METHODS),
                    help=f"comma-separated variants out of {', '.join(METHODS)}, "
                         f"{', '.join(PROPOSALS)}")
    ap.add_argument("--proposals", action="store_true",
                    help=f"add the variants with proposed core fixes ({', '.join(PROPOSALS)})")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    if args.proposals:
        methods += [m for m in PROPOSALS if m not in methods]
    for m in methods:
        if m not in METHODS and m not in PROPOSALS:
            ap.error(f"unknown method {m!r}; choose from {', '.join([*METHODS, *PROPOSALS])}")
    paths = []
    g = golden_path()
    if g is None:
        print(f"note: {GOLDEN}/discretized.nc or design.dxf missing: golden example skipped")
    else:
        paths.append(g)
    paths += synthetic_paths()
    if not args.quick:
        paths += corpus_paths()
    if args.paths:
        keys = [k.strip().lower() for k in args.paths.split(",") if k.strip()]
        paths = [p for p in paths if any(k in p.name.lower() for k in keys)]
    print(f"tol {1e3 * TOL:g} um; curvature: {SAMPLES_PER_SPAN} samples per knot span; extrema "
          f"hysteresis {RIPPLE:g} (extr) and {RIPPLE_COARSE:g} (ex1%) x max k per piece; "
          f"design: {DESIGN_SAMPLES} samples")
    print("out/pt = (control points + G01 segments kept) / input points; dev, design in um; "
          "dk/ds in 1/mm^2, TV(k) in 1/mm")
    for path in paths:
        head = f"\n== {path.name}: {path.n_points} points"
        if path.note:
            head += f" ({path.note})"
        print(head)
        if path.design is not None:
            st = design_stats(path)
            print(f"   design: extr {st['extrema']}, ex1% {st['extrema_coarse']}, max dk/ds "
                  f"{st['dkds']:.2e}, TV(k) {st['tv']:.4f}, Rmin {st['rmin']:.2f} mm; input "
                  f"chord error {chord_error_vs_design(path):.3f} um")
        print(HEAD)
        for m in methods:
            print(row(m, measure(path, m)))
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
