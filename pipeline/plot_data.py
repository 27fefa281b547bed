"""The measured data behind ``nurbspost plot``'s figures (:mod:`nurbspost.cli.plot` draws them):
sampled runs of the cutting path, the deviations both ways, the radius profiles before and after
the curvature smoothing, and the limit that binds the feed."""

from __future__ import annotations

import math

import numpy as np

from ..core.curve import NurbsCurve
from ..core.path import Line
from ..gcode.reader import find_chains
from ..gcode.verify import FEED_MOTIONS, feed_elements


MAX_PLOT_SAMPLES = 200_000
"""Longer series are reduced to the min and max of each bin before plotting."""


def _element_samples(e, step):
    if type(e) is Line:
        return np.vstack([e.start[:3], e.end[:3]])
    return np.asarray(e.sample_by_chord(step)[1], dtype=float)[:, :3]


def _nan_join(parts):
    """Concatenate (k, d) arrays with a NaN row between them (one matplotlib line)."""
    out = []
    for p in parts:
        if out:
            out.append(np.full((1, p.shape[1]), np.nan))
        out.append(p)
    return np.vstack(out) if out else np.zeros((0, 3))


def _runs_of(elements, step):
    """Sampled polylines, one per run of joined elements (a jump starts a new one)."""
    runs, cur, prev = [], [], None
    for e in elements:
        pts = _element_samples(e, step)
        if prev is not None and np.linalg.norm(pts[0] - prev) > 1e-6:
            runs.append(np.vstack(cur))
            cur = []
        cur.append(pts if not cur else pts[1:])
        prev = pts[-1]
    if cur:
        runs.append(np.vstack(cur))
    return runs


def _rapids(program):
    segs = [np.vstack([b.element.start[:3], b.element.end[:3]]) for b in program.blocks
            if b.motion == "G0" and b.element is not None and b.element.length() > 0]
    return _nan_join(segs)


def _feed_block_arclength(program):
    """Arc length along the cutting path at the start and end of every feed block
    (dict block index -> (s0, s1)), feed moves only, in program order."""
    out, s = {}, 0.0
    for b in program.blocks:
        if b.motion in FEED_MOTIONS and b.element is not None:
            L = float(b.element.length())
            out[b.index] = (s, s + L)
            s += L
    return out


def _window_mask(xy, window):
    if window is None:
        return np.ones(len(xy), bool)
    x0, y0, x1, y1 = window
    return ((xy[:, 0] >= min(x0, x1)) & (xy[:, 0] <= max(x0, x1))
            & (xy[:, 1] >= min(y0, y1)) & (xy[:, 1] <= max(y0, y1)))


def _decimate(x, y, n=MAX_PLOT_SAMPLES):
    """At most about ``n`` points: the min and max of each bin, in order (keeps dips and peaks)."""
    if x.size <= n:
        return x, y
    k = int(math.ceil(x.size / (n / 2)))
    m = (x.size // k) * k
    yb = np.where(np.isnan(y[:m]), np.inf, y[:m]).reshape(-1, k)
    lo = np.argmin(yb, axis=1) + np.arange(0, m, k)
    yb2 = np.where(np.isnan(y[:m]), -np.inf, y[:m]).reshape(-1, k)
    hi = np.argmax(yb2, axis=1) + np.arange(0, m, k)
    idx = np.unique(np.concatenate([lo, hi, np.arange(m, x.size)]))
    return x[idx], y[idx]


def _s_range(s, xy, window):
    """Arc-length range of the samples inside the window (None: whole path)."""
    if window is None or s.size == 0:
        return None
    inside = _window_mask(xy, window) & np.isfinite(s)
    if not np.any(inside):
        return None
    lo, hi = float(s[inside].min()), float(s[inside].max())
    pad = 0.02 * max(hi - lo, 1e-6)
    return lo - pad, hi + pad


DEVIATION_SAMPLES = 100_000
"""Samples of the fitted curves for the deviation figure (at least one per ``tol`` of length)."""


def _dense_samples(c, chord, step):
    """Points of a NURBS within ``chord`` of it and at most about ``step`` apart."""
    u, pts = c.sample_by_chord(chord)
    u = np.unique(np.asarray(u, float))
    pts = np.asarray(c(u), float)
    lens = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    k = np.maximum(1, np.ceil(lens / step)).astype(np.int64)
    cid = np.repeat(np.arange(k.size), k)
    j = np.arange(int(k.sum())) - (np.cumsum(k) - k)[cid]
    uu = np.concatenate([u[:-1][cid] + np.diff(u)[cid] * (j / k[cid]), u[-1:]])
    out = np.asarray(c(uu), float)
    if out.shape[1] < 3:
        out = np.c_[out, np.zeros((len(out), 3 - out.shape[1]))]
    return out[:, :3]


def deviations(original, fitted, tol):
    """``(s_fit, d_fit, xy_fit, s_pts, d_pts, xy_pts)``: arc length, deviation (mm) and XY of
    (1) samples of the fitted NURBS curves (every ``tol / 10`` of chord) measured to the original
    polyline, (2) the original G01 chain points measured to the fitted path."""
    from ..core.distance import path_polylines, points_to_polylines

    res = 1e-5
    # (1) fitted NURBS samples -> original path
    elems = feed_elements(fitted)
    total = sum(float(e.length()) for e in elems if isinstance(e, NurbsCurve))
    step = max(total / DEVIATION_SAMPLES, tol)
    s_f, p_f, s = [], [], 0.0
    for e in elems:
        if isinstance(e, NurbsCurve):
            pts = _dense_samples(e, tol / 10, step)
            ds = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
            s_f.append(s + ds)
            p_f.append(pts)
        s += float(e.length())
    orig_polys = path_polylines(feed_elements(original), res)
    fit_polys = path_polylines(feed_elements(fitted), res)
    if p_f and orig_polys:
        P = np.vstack(p_f)
        d_f = points_to_polylines(P, orig_polys)
        s_f = np.concatenate(s_f)
    else:
        P, d_f, s_f = np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    # (2) original chain points -> fitted path
    arc = _feed_block_arclength(original)
    s_p, p_p = [], []
    for ch in find_chains(original):
        s0 = arc[ch.first][0]
        ends = [arc[k][1] for k in range(ch.first, ch.last + 1)]
        s_p.append(np.concatenate([[s0], ends]))
        p_p.append(ch.points)
    if p_p and fit_polys:
        Q = np.vstack(p_p)
        d_p = points_to_polylines(Q, fit_polys)
        s_p = np.concatenate(s_p)
    else:
        Q, d_p, s_p = np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    return s_f, d_f, P[:, :2], s_p, d_p, Q[:, :2]


def radius_profiles(original, fitted, tol, normal_accel):
    """Per G01 chain of ``original``: ``(index, R_before, R_after, R_fit, R_c, xy)``.

    ``R_after`` is the three-point radius after ``preset_points`` applied per segment region
    (``split_regions`` as in ``fit_chain``; regions under 5 points are left as the fitter leaves
    them), ``R_fit`` the radius of the fitted NURBS at the sample nearest to each cutter point
    (NaN where the nearest fitted element is not a NURBS)."""
    from scipy.spatial import cKDTree

    from ..core.segment import estimate_chord_tolerance, split_regions
    from ..core.smoothing import min_radius_from_feed, preset_points, three_point_radius

    curves = [e for e in feed_elements(fitted) if isinstance(e, NurbsCurve)]
    samples, radii = [], []
    for c in curves:
        u, pts = c.sample_by_chord(tol / 10)
        k = np.abs(c.curvature(np.asarray(u, float)))
        samples.append(np.asarray(pts, float)[:, :3])
        with np.errstate(divide="ignore"):
            radii.append(np.where(k > 0, 1.0 / k, np.inf))
    tree = cKDTree(np.vstack(samples)) if samples else None
    rad = np.concatenate(radii) if radii else np.zeros(0)
    out = []
    first = 0
    for ch in find_chains(original):
        pts = ch.points
        before = three_point_radius(pts)
        rc = min_radius_from_feed(ch.feed, normal_accel) if ch.feed else None
        adj = pts.copy()
        if rc and len(pts) >= 3:
            ct = estimate_chord_tolerance(pts)
            reg = split_regions(pts, tol, chord_tol=ct)
            for a, b in np.asarray(reg.bounds):
                if b - a + 1 >= 5:
                    adj[a:b + 1] = preset_points(pts[a:b + 1], rc, tol / 2)[0]
        after = three_point_radius(adj)
        if tree is not None:
            d, i = tree.query(pts)
            r_fit = np.where(d <= 2 * tol, rad[i], np.nan)
        else:
            r_fit = np.full(len(pts), np.nan)
        idx = first + np.arange(len(pts))
        first += len(pts) + 1
        out.append((idx, before, after, r_fit, rc if rc else math.nan, pts[:, :2]))
    return out


BINDING_GROUPS = (
    ("feed F / axis velocity", "tab:green", ("FEED", "AXIS")),
    ("curvature (accel, jerk, chord)", "tab:purple", ("CURVATURE_ACCEL", "CURVATURE_JERK", "CHORD")),
    ("jerk filter", "tab:orange", ("JERK_FILTER",)),
    ("junction / corner", "tab:red", ("JUNCTION", "ENDPOINT")),
    ("block time L / 1.02 T", "tab:brown", ("SEGMENT_TIME",)),
    ("accelerating / braking", "tab:gray", ("ACCEL_RAMP",)),
)
"""Colour classes of the feed figure: which limit binds the speed at each sample."""


def binding_group(codes) -> np.ndarray:
    """Index into :data:`BINDING_GROUPS` of each :class:`~nurbspost.core.feed.Limit` code
    (-1 for none, e.g. between runs)."""
    from ..core.feed import Limit

    codes = np.asarray(codes)
    out = np.full(codes.shape, -1, dtype=np.int16)
    for g, (_, _, names) in enumerate(BINDING_GROUPS):
        for n in names:
            out[codes == int(Limit[n])] = g
    return out
