"""Distances between point sets and paths, for checking a fitted program against its original.

A path (a sequence of :class:`~nurbspost.core.curve.NurbsCurve`, :class:`~nurbspost.core.path.Line`
and :class:`~nurbspost.core.path.Arc` elements) is turned into one dense polyline within
``resolution`` of it (``sample_by_chord``), whose segments are then cut to at most ``max_seg``
long. The distance of a point to that polyline is exact (nearest vertex by k-d tree, then every
segment touching a vertex within reach); it differs from the distance to the true path by at
most ``resolution``.
"""

from __future__ import annotations

import numpy as np

from . import kernels
from scipy.spatial import cKDTree

from .curve import curvature_of


def path_polylines(elements, resolution: float = 1e-5) -> list[np.ndarray]:
    """Dense polylines of a path: one array per run of elements that join end to start
    (within 1e-9 mm). Runs of lines are gathered in bulk (no per-line arrays)."""
    from .path import Line

    chunks, counts = [], []
    run: list = []

    def flush():
        if run:
            k = len(run)
            both = np.empty((2 * k, 3))
            both[0::2] = np.array([e.start for e in run])[:, :3]
            both[1::2] = np.array([e.end for e in run])[:, :3]
            chunks.append(both)
            counts.extend([2] * k)
            run.clear()

    for el in elements:
        if type(el) is Line:
            run.append(el)
            continue
        flush()
        pts = np.asarray(el.sample_by_chord(resolution)[1], dtype=float)[:, :3]
        chunks.append(pts)
        counts.append(len(pts))
    flush()
    if not chunks:
        return []
    counts = np.asarray(counts, dtype=np.int64)
    allpts = np.vstack(chunks)
    first = np.cumsum(counts) - counts
    last = first + counts - 1
    joined = np.zeros(len(counts), dtype=bool)
    joined[1:] = np.abs(allpts[first[1:]] - allpts[last[:-1]]).max(axis=1) <= 1e-9
    keep = np.ones(len(allpts), dtype=bool)
    keep[first[joined]] = False  # a joined element's first point repeats the previous end
    run_start = np.flatnonzero(~joined)
    kept_index = np.cumsum(keep) - 1
    cuts = kept_index[first[run_start]][1:]
    return np.split(allpts[keep], cuts)


PIECES_BUDGET = 1 << 22
"""Most pieces :class:`Segments` cuts its segments into beyond one per segment: where
``max_seg`` would give more (a segment of 10^12 mm, a program whose numbers are out of any
machine's range), the pieces are made longer, as many as the budget allows. The distances stay
exact (only the query radii grow); ordinary programs never reach it."""


def _pieces(length, max_seg) -> np.ndarray:
    """Pieces per segment of ``length``: ``ceil(length / max_seg)``, at least 1, the total
    kept within ``len(length) + PIECES_BUDGET`` (a non-finite length: one piece)."""
    with np.errstate(invalid="ignore", over="ignore"):
        q = np.where(np.isfinite(length), length / max_seg, 0.0)
        total = float(np.sum(np.ceil(q))) if len(q) else 0.0
        if total > PIECES_BUDGET:
            q = q * (PIECES_BUDGET / total)
        return np.maximum(1, np.ceil(q).astype(np.int64))


def _split_long(a, b, max_seg):
    """Segments ``a[i] -> b[i]`` cut into pieces no longer than ``max_seg`` (longer where
    there would be more than :data:`PIECES_BUDGET`)."""
    length = np.linalg.norm(b - a, axis=1)
    k = _pieces(length, max_seg)
    if np.all(k == 1):
        return a, b
    rep = np.repeat(np.arange(len(a)), k)
    j = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
    step = (b - a)[rep] / k[rep, None]
    start = a[rep] + step * j[:, None]
    return start, start + step


def segment_distances(p, a, b):
    """Distance of each point ``p[i]`` to the segment ``a[i] -> b[i]``."""
    ab = b - a
    ll = np.einsum("ij,ij->i", ab, ab)
    s = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1)



class Segments:
    """The segments of a set of polylines, prepared for nearest-segment queries.

    ``a, b`` are the segments cut to at most ``max_seg`` long (short query radii); ``orig[k]``
    is the index into ``A, B`` (the uncut segments) that piece ``k`` belongs to.
    """

    def __init__(self, polylines, max_seg: float = 0.5):
        polylines = [np.asarray(p, dtype=float) for p in polylines if len(p)]
        self.verts = np.vstack(polylines) if polylines else np.zeros((0, 3))
        if not polylines:
            self.A = self.B = self.a = self.b = self.verts
            self.orig = np.zeros(0, dtype=np.int64)
            return
        ends = np.cumsum([len(p) for p in polylines]) - 1
        valid = np.ones(len(self.verts) - 1, dtype=bool)
        valid[ends[:-1]] = False  # no segment from the end of one polyline to the next
        self.A, self.B = self.verts[:-1][valid], self.verts[1:][valid]
        length = np.linalg.norm(self.B - self.A, axis=1)
        k = _pieces(length, max_seg)
        self.orig = np.repeat(np.arange(len(self.A)), k)
        self.a, self.b = _split_long(self.A, self.B, max_seg)
        self._trees = None

    def __len__(self):
        return len(self.a)

    def nearest(self, points):
        """``(distance, index)``: exact distance of each point to the union of the segments and
        the index (into ``A, B``) of a segment that attains it (-1 and the vertex distance when
        there are no segments).

        Nearest segment start first (k-d tree); then, per class of segment length
        ``[2^c, 2^(c+1))``, every segment whose midpoint lies within ``best + L_max / 2`` of the
        point -- a segment closer than ``best`` must pass that test -- is measured exactly (the 8
        nearest by one vectorised query, all of them by a ball query where those 8 do not
        exhaust the radius). Points on a vertex cost nothing.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if len(self.verts) == 0 or len(pts) == 0:
            return np.full(len(pts), np.inf), np.full(len(pts), -1, dtype=np.int64)
        if len(self.a) == 0:
            return cKDTree(self.verts).query(pts)[0], np.full(len(pts), -1, dtype=np.int64)
        a, b = self.a, self.b
        if self._trees is None:
            length = np.linalg.norm(b - a, axis=1)
            cls = np.floor(np.log2(np.clip(np.nan_to_num(length, nan=1e308, posinf=1e308),
                                           1e-12, None))).astype(np.int64)
            mids = 0.5 * (a + b)
            classes = []
            for c in np.unique(cls):
                sel = np.flatnonzero(cls == c)
                classes.append((sel, cKDTree(mids[sel]), 0.5 * float(length[sel].max())))
            self._trees = (cKDTree(a), classes)
        start_tree, classes = self._trees
        # upper bound from the segments at the nearest segment start: usually already exact
        _, near = start_tree.query(pts)
        prev = np.maximum(near - 1, 0)
        d0 = segment_distances(pts, a[near], b[near])
        d1 = segment_distances(pts, a[prev], b[prev])
        best = np.minimum(d0, d1)
        idx = np.where(d0 <= d1, near, prev)
        k = 8
        for sel, tree, half in classes:
            need = np.flatnonzero(best > 0)
            if need.size == 0:
                break
            radius = best[need] + half
            kk = min(k, len(sel))
            dist, nn = tree.query(pts[need], k=kk, distance_upper_bound=float(radius.max()))
            dist, nn = dist.reshape(len(need), kk), nn.reshape(len(need), kk)
            hit = dist <= radius[:, None]
            qq = np.repeat(need, hit.sum(axis=1))
            ss = sel[nn[hit]]
            self._take(best, idx, qq, ss, pts)
            # where all k neighbours fell inside the radius there may be more: take them all
            full = need[hit[:, -1]] if kk == k else need[:0]
            if full.size:
                groups = tree.query_ball_point(pts[full], best[full] + half)
                counts = np.fromiter((len(g) for g in groups), dtype=np.int64, count=len(groups))
                qq = np.repeat(full, counts)
                ss = sel[np.concatenate([np.asarray(g, dtype=np.int64) for g in groups])]
                self._take(best, idx, qq, ss, pts)
        return best, self.orig[idx]

    def _take(self, best, idx, qq, ss, pts):
        if qq.size == 0:
            return
        dd = segment_distances(pts[qq], self.a[ss], self.b[ss])
        np.minimum.at(best, qq, dd)
        win = dd <= best[qq]
        idx[qq[win]] = ss[win]

    def distance_to(self, points, seg):
        """Distance of ``points[i]`` to the uncut segment ``seg[i]``."""
        return segment_distances(points, self.A[seg], self.B[seg])


def points_to_polylines(points, polylines, max_seg: float = 0.5) -> np.ndarray:
    """Exact Euclidean distance of each point to the union of ``polylines``
    (:meth:`Segments.nearest`). Segments longer than ``max_seg`` are cut first, so that query
    radii stay small."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if not polylines or len(pts) == 0:
        return np.full(len(pts), np.inf)
    return Segments(polylines, max_seg).nearest(pts)[0]


def _chord_bound(segs, p0, p1, d0, d1, j0, j1):
    """Upper bound of the distance to ``segs`` along each chord ``p0 -> p1``, whose ends are
    ``d0, d1`` from it with nearest segments ``j0, j1``.

    The distance to one segment is convex along a straight chord, so the distance to the union
    is at most ``max`` of the two end distances to either end's nearest segment; and it is
    1-Lipschitz, so at most ``(d0 + d1 + L) / 2``. Where ``j0 == j1`` the bound is exact.
    """
    length = np.linalg.norm(p1 - p0, axis=1)
    c0 = np.maximum(d0, segs.distance_to(p1, j0))
    c1 = np.maximum(segs.distance_to(p0, j1), d1)
    return np.minimum(np.minimum(c0, c1), 0.5 * (d0 + d1 + length))


def chord_deviation(segs: Segments, points, valid=None, *, floor: float = 0.0,
                    running: bool = False, eps: float = 1e-6, max_levels: int = 48):
    """Largest distance to the polylines ``segs`` along each chord of the polyline ``points``.

    Parameters
    ----------
    segs : Segments
        The reference polylines (an original program's path, a region's cutter points).
    points : (n, 3) array
        A dense polyline (the samples of a curve).
    valid : (n - 1,) bool array, optional
        Which chords ``points[k] -> points[k + 1]`` exist (False between two separate paths).
    floor : float
        Chords whose bound is at most ``floor`` are not refined further (their value is a bound
        <= ``floor``); 0 refines every chord to ``eps``.
    running : bool
        Raise ``floor`` to the largest distance found so far (enough when only the overall
        maximum matters: chords that cannot exceed it are left).
    eps : float
        Accuracy: each returned value is an upper bound of the chord's true largest distance
        and, where above ``floor``, exceeds it by at most ``eps``.

    Returns
    -------
    ndarray, shape (n - 1,)
        The bound per chord (0 for invalid chords) and the distances of ``points`` (shape (n,)).

    Notes
    -----
    The ends of every chord get their exact distance and nearest segment
    (:meth:`Segments.nearest`); :func:`_chord_bound` bounds the interior. A chord whose bound
    exceeds both its end distances by more than ``eps`` (it passes a vertex of the reference
    between two nearest segments) is bisected, repeatedly; a bisection level costs one
    nearest-segment query for the chords still open, and the Lipschitz term halves with each
    level, so no chord needs more than ``log2(L / eps)`` levels. Chords whose ends share their
    nearest segment are exact at once, which is nearly all of them on a path that follows the
    reference: the cost is linear in ``n``.
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n < 2:
        return np.zeros(0), segs.nearest(pts)[0] if n else np.zeros(0)
    if valid is None:
        valid = np.ones(n - 1, dtype=bool)
    d, j = segs.nearest(pts)
    ch = np.flatnonzero(valid)
    out = np.zeros(n - 1)
    p0, p1, d0, d1, j0, j1 = pts[ch], pts[ch + 1], d[ch], d[ch + 1], j[ch], j[ch + 1]
    owner = ch
    ub = _chord_bound(segs, p0, p1, d0, d1, j0, j1)
    level_floor = max(float(floor), float(d.max(initial=0.0)) if running else 0.0)
    for level in range(max_levels + 1):
        ends = np.maximum(d0, d1)
        open_ = (ub > ends + eps) & (ub > level_floor)
        if level == max_levels:
            open_[:] = False
        shut = ~open_
        np.maximum.at(out, owner[shut], ub[shut])
        if not open_.any():
            break
        owner = owner[open_]
        p0, p1, d0, d1, j0, j1 = p0[open_], p1[open_], d0[open_], d1[open_], j0[open_], j1[open_]
        mid = 0.5 * (p0 + p1)
        dm, jm = segs.nearest(mid)
        if running:
            level_floor = max(level_floor, float(dm.max(initial=0.0)))
        p0, p1 = np.vstack([p0, mid]), np.vstack([mid, p1])
        d0, d1 = np.concatenate([d0, dm]), np.concatenate([dm, d1])
        j0, j1 = np.concatenate([j0, jm]), np.concatenate([jm, j1])
        owner = np.concatenate([owner, owner])
        ub = _chord_bound(segs, p0, p1, d0, d1, j0, j1)
    return out, d


def polyline_deviation(polylines, reference, *, eps: float = 1e-6) -> float:
    """Largest distance of any point of ``polylines`` (a dense sampling of a path, taken as
    the straight chords between its points) to the ``reference`` polylines, within ``eps``
    above (an upper bound; :func:`chord_deviation` with the running maximum as floor)."""
    polylines = [np.asarray(p, dtype=float) for p in polylines if len(p)]
    if not polylines:
        return 0.0
    ref = reference if isinstance(reference, Segments) else Segments(reference)
    if len(ref.verts) == 0:
        return float("inf")
    pts = np.vstack(polylines)
    ends = np.cumsum([len(p) for p in polylines]) - 1
    valid = np.ones(len(pts) - 1, dtype=bool)
    valid[ends[:-1]] = False
    per_chord, d = chord_deviation(ref, pts, valid, running=True, eps=eps)
    return max(float(d.max(initial=0.0)), float(per_chord.max(initial=0.0)))


def curve_polyline_deviation(curve, polyline, u_breaks=None, *, resolution: float = 5e-4,
                             floor: float = 0.0, eps: float = 1e-6):
    """Largest distance from a curve piece to a polyline, per parameter interval.

    Parameters
    ----------
    curve : NurbsCurve (or anything with ``sample_by_chord``, ``domain``, ``curvature``)
    polyline : (m, ndim) array or Segments
        The reference: the cutter points the curve replaces.
    u_breaks : (k + 1,) increasing array, optional
        Parameters that cut the domain into the intervals reported (the cutter points' foot
        parameters, say); default: the whole domain as one interval.
    resolution : float
        Chord tolerance of the curve's sampling (mm).
    floor, eps : see :func:`chord_deviation`.

    Returns
    -------
    ndarray, shape (k,)
        Upper bound of the distance of every curve point in each interval to the polyline:
        the chords' bound plus each chord's sagitta ``L^2 kappa / 8`` (``kappa`` the largest
        curvature at the chord's ends and middle; second-order exact for chords this short).
    """
    ref = polyline if isinstance(polyline, Segments) else Segments([polyline])
    a, b = curve.domain
    if u_breaks is None:
        u_breaks = np.array([a, b])
    brk = np.clip(np.asarray(u_breaks, dtype=float), a, b)
    u, pts = curve.sample_by_chord(resolution)
    u = np.union1d(u, brk)
    pts = curve(u)
    per_chord, _ = chord_deviation(ref, pts, floor=floor, eps=eps)
    mid = 0.5 * (u[:-1] + u[1:])
    kap = np.maximum.reduce([curve.curvature(u[:-1]), curve.curvature(mid), curve.curvature(u[1:])])
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    per_chord = per_chord + length ** 2 * kap / 8.0
    interval = np.clip(np.searchsorted(brk, mid, side="right") - 1, 0, len(brk) - 2)
    out = np.zeros(len(brk) - 1)
    np.maximum.at(out, interval, per_chord)
    return out


def piece_band_bound(curve, points, u_foot, *, sagitta_tol: float = 1e-4) -> float:
    """Upper bound of the distance of every point of a curve piece to the polyline of the
    cutter points it replaced, from the known correspondence (linear cost).

    ``u_foot[i]`` is the curve parameter of cutter point ``points[i]`` (its foot point), so
    the curve between ``u_foot[i]`` and ``u_foot[i + 1]`` belongs to segment ``i``. Each such
    interval (and the parts before ``u_foot[0]`` and after ``u_foot[-1]``) is cut into chords
    short enough that their sagitta ``L^2 kappa / 8`` (``kappa`` the largest curvature at the
    chord's ends and middle) stays near ``sagitta_tol``. The distance to one segment is convex
    along a chord, so on each chord it is at most the larger of its ends' distances to that
    segment; the bound is the smallest such value over the segments ``i - 1, i, i + 1``, plus
    the chord's sagitta. Exact to second order in the chord length, like
    :func:`curve_polyline_deviation`, which it bounds from above.

    Parameters
    ----------
    curve : NurbsCurve
    points : (n, ndim) array, n >= 2
    u_foot : (n,) array, non-decreasing foot parameters of ``points``
    sagitta_tol : float
        Target sagitta of the chords (mm).
    """
    return float(segment_band_bounds(curve, points, u_foot, sagitta_tol=sagitta_tol).max(initial=0.0))


BAND_SAGITTA = 1e-4
"""Chord sagitta (mm) of the samples of :func:`segment_band_bounds` (its default)."""


def segment_band_bounds(curve, points, u_foot, *, sagitta_tol: float = BAND_SAGITTA) -> np.ndarray:
    """:func:`piece_band_bound` per segment: ``(n - 1,)`` upper bounds, entry ``i`` for the
    part of the curve between the foot parameters of points ``i`` and ``i + 1`` (the parts
    before the first and after the last foot parameter count to the first and last segment).
    Their maximum is :func:`piece_band_bound`."""
    p = np.asarray(points, dtype=float)
    n = len(p)
    tck = curve.kernel_tck() if kernels.ENABLED else None
    if tck is not None and 2 <= p.shape[1] <= kernels.MAX_DIM and n >= 2:
        return _band_bounds_compiled(tck, p, u_foot, sagitta_tol)
    a, b = curve.domain
    uf = np.clip(np.maximum.accumulate(np.asarray(u_foot, dtype=float)), a, b)
    # interval k = [brk[k], brk[k+1]] belongs to segment seg_of[k]
    brk = np.concatenate([[a], uf, [b]])
    seg_of = np.clip(np.arange(n + 1) - 1, 0, n - 2)
    width = np.diff(brk)
    # chords per interval from a pilot estimate: speed and curvature at the interval middle
    mid = 0.5 * (brk[:-1] + brk[1:])
    d1, d2 = curve(mid, 1), curve(mid, 2)
    speed = np.linalg.norm(d1, axis=1)
    kap = curvature_of(d1, d2)
    length = speed * width
    k = np.ceil(length * np.sqrt(np.maximum(kap, 1e-12) / (8.0 * sagitta_tol))).astype(np.int64)
    k = np.clip(k, 1, 64)
    k[width <= 0] = 1
    # sample parameters: each interval's start plus k - 1 inner points, then b
    owner = np.repeat(np.arange(n + 1), k)
    j = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
    u = np.concatenate([brk[owner] + width[owner] * (j / k[owner]), [b]])
    c, d1, d2 = curve.derivatives(u, 2)
    ku = curvature_of(d1, d2)
    u_mid = 0.5 * (u[:-1] + u[1:])
    kk = np.maximum.reduce([ku[:-1], curvature_of(curve(u_mid, 1), curve(u_mid, 2)), ku[1:]])
    chord = np.linalg.norm(np.diff(c, axis=0), axis=1)
    sag = chord ** 2 * kk / 8.0
    # chord j runs from sample j to j + 1 and belongs to segment sj = seg[j]; the distance of
    # every sample i to the segments seg[i] - 2 .. seg[i] + 1 serves both ends of its chords
    # (seg grows by 0 or 1 from a chord to the next, so the far end's segment sj + off is
    # seg[j + 1] + off or seg[j + 1] + off - 1)
    seg = seg_of[owner]
    seg_s = np.append(seg, seg[-1])
    s = np.clip(np.concatenate([seg_s + off for off in (-2, -1, 0, 1)]), 0, n - 2)
    dd = segment_distances(np.tile(c, (4, 1)), p[s], p[s + 1]).reshape(4, -1)
    dist = {off: dd[off + 2] for off in (-2, -1, 0, 1)}
    step = seg_s[1:] - seg  # 0 or 1
    best = np.full(len(owner), np.inf)
    for off in (-1, 0, 1):
        d1_ = np.where(step == 0, dist[off][1:], dist[off - 1][1:])
        best = np.minimum(best, np.maximum(dist[off][:-1], d1_))
    out = np.zeros(n - 1)
    np.maximum.at(out, seg, best + sag)
    return out


def _band_bounds_compiled(tck, p, u_foot, sagitta_tol) -> np.ndarray:
    """:func:`segment_band_bounds` by the compiled kernels (the same operations; numpy's
    power ``s1 ** 1.5`` of the curvature between the stages)."""
    t, c, k = tck
    d = p.shape[1]
    pc = np.ascontiguousarray(p, dtype=np.float64)
    brk, speed, s1, cross2 = kernels.band_pilot(
        t, c, k, d, np.ascontiguousarray(u_foot, dtype=np.float64))
    with np.errstate(over="ignore", invalid="ignore"):
        owner, pts, s1u, cru, s1m, crm = kernels.band_samples(
            t, c, k, d, brk, speed, s1, cross2, s1 ** 1.5, float(sagitta_tol))
        return kernels.band_finish(pc, owner, pts, s1u, cru, s1u ** 1.5, s1m, crm, s1m ** 1.5)


def chord_foot_points(curve, pts, limit: float) -> tuple[np.ndarray, float]:
    """Foot parameters of ``pts`` on ``curve`` and their largest distance: Newton from the
    chord-length parameters, then from the curve's robust seeds for the points not yet within
    ``limit`` (an upper bound of the true distance either way: every foot point lies on the
    curve)."""
    a, b = curve.domain
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u0 = a + (b - a) * (s / s[-1] if s[-1] > 0 else np.linspace(0, 1, len(pts)))
    u, d = curve.project(pts, u0)
    far = np.flatnonzero(d > limit)
    if far.size:
        u2, d2 = curve.project(pts[far])
        better = d2 < d[far]
        u[far[better]], d[far[better]] = u2[better], d2[better]
    return u, float(d.max(initial=0.0))
