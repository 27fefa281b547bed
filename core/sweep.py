"""Checking one path against another by sweeping both in order (``verify`` of two programs).

Both paths traverse the same contour in the same order (a fitted program replaces runs of its
original's G01 moves, keeping everything else), so each point of one path has its nearest part
of the other nearby *in order*. A path is sampled once (:class:`PathBuilder`): lines as they
are, every other element (arc, NURBS, LinuxCNC's executed G5 path) cut into chords with a
*chord-error bound* ``sag`` per chord (the element lies within ``sag`` of the chord and the
chord within ``sag`` of the element: exact sagitta for arcs, ``L^2 kappa / 8`` with ``kappa``
the largest curvature at the chord's ends and middle for curves, second-order exact), no dense
10 nm sampling.

Correspondence
    *Anchors* are vertices where both paths have an element end at the same point (to 1 nm):
    the ends of every kept G01 move and of every curve that starts and ends on an input point.
    They are matched in order (a strictly increasing subsequence) and, together with the two
    path ends, map arc length on one path piecewise linearly onto the other. A point is then
    measured against a band of chords around its mapped position; where the nearest of them
    lies at the band's edge the band moves on (descent along the path) until it is inside.

Guarantees
    Every figure the sweep finds is an *upper bound* of the true one, because it is a distance
    to a part of the other path: (a) the distance of a point to a chord plus the chord's
    ``sag`` bounds its distance to the element; the largest candidates are refined by Newton
    foot points on the NURBS they belong to (the figure is then the true point-to-curve
    distance, as exact as the foot point). (b) The distance to the reference along a chord of
    the checked path is at most the larger of its ends' distances to one reference segment
    (convexity), plus both chords' ``sag``. So a sweep that loses the correspondence (a
    different or reordered program) can never pass a point that is out: its bounds only grow.
    Wherever a bound exceeds the tolerance, that point or chord is measured again against the
    *whole* other path (:class:`~nurbspost.core.distance.Segments`, exact nearest segment;
    :func:`~nurbspost.core.distance.chord_deviation` with bisection for (b)), so a failure
    reported is a true one and the figures match a global check there.

Cost: linear in the number of vertices of both paths (a band of ``2 w + 1`` chords per point,
vectorised), plus the global fallback for the points and chords that need it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import sweep_kernels as _kernels
from .distance import Segments, chord_deviation, segment_distances
from .sampled import JOIN_MM, SAG_MM, PathBuilder, SampledPath  # noqa: F401  (public here too)
from .sweep_anchors import ANCHOR_MM, anchors  # noqa: F401  (public here too)
from .sweep_feeds import feed_check

BAND = 2
"""Half-width of the band of chords measured around a point's mapped position."""
MAX_STEPS = 64
"""Moves of the band along the path (descent) before the point is left to the global check."""


def _map(s_from, anchors_from, anchors_to, s_to, x) -> np.ndarray:
    """Chord index on the ``to`` path at arc length ``x`` of the ``from`` path (piecewise
    linear between the anchors)."""
    xp = s_from[anchors_from]
    fp = s_to[anchors_to]
    y = np.interp(x, xp, fp)
    if _kernels.ENABLED and not (np.isnan(y).any() or np.isnan(s_to[-1])):
        at = _kernels.search_right(s_to, y)     # the same indices, from one to the next
    else:
        at = np.searchsorted(s_to, y, "right")
    return np.clip(at - 1, 0, len(s_to) - 2)


CHUNK = 1 << 15
"""Rows measured at a time (the temporaries of a band stay a few MB)."""


def _band_min(cost, j0, n_chords, band=BAND, steps=MAX_STEPS):
    """``(value, chord)``: the least ``cost(rows, chords)`` over a band of chords around
    ``j0`` per row, moving the band along while its least value lies at an edge (rows in
    chunks of :data:`CHUNK`)."""
    m = len(j0)
    best = np.full(m, np.inf)
    arg = np.zeros(m, dtype=np.int64)
    off = np.arange(-band, band + 1)
    center = np.array(j0, dtype=np.int64)
    for lo in range(0, m, CHUNK):
        rows = np.arange(lo, min(m, lo + CHUNK))
        for _ in range(steps):
            if rows.size == 0:
                break
            jj = np.clip(center[rows, None] + off[None, :], 0, n_chords - 1)
            c = cost(np.repeat(rows, len(off)), jj.ravel()).reshape(len(rows), len(off))
            k = np.argmin(c, axis=1)
            v = c[np.arange(len(rows)), k]
            jk = jj[np.arange(len(rows)), k]
            better = v < best[rows]
            best[rows[better]] = v[better]
            arg[rows[better]] = jk[better]
            edge = (((k == 0) & (jj[:, 0] > 0))
                    | ((k == len(off) - 1) & (jj[:, -1] < n_chords - 1)))
            edge &= better & np.isfinite(v)
            rows = rows[edge]
            center[rows] = jk[edge]
    return best, arg


def point_deviation(points, s_points, path: SampledPath, s_from, s_path, anchors_from,
                    anchors_path, limit: float, chords: list | None = None
                    ) -> tuple[np.ndarray, int]:
    """Distance bound of every point of ``points`` (at arc length ``s_points`` of their own
    path, whose vertices are at arc lengths ``s_from``) to ``path``: the sweep (see the module text), Newton foot points on the path's NURBS
    for the largest, the global nearest segment where the sweep's bound exceeds ``limit``.
    Returns the bounds and the number of points measured globally; ``chords`` (a list,
    optional) gets each point's nearest chord of ``path`` appended (the feed check,
    :mod:`nurbspost.core.sweep_feeds`)."""
    n = len(points)
    if n == 0:
        return np.zeros(0), 0
    if len(path) < 2 or not path.valid.any():
        if len(path) == 0:
            return np.full(n, np.inf), 0
        d = np.min(np.linalg.norm(points[:, None, :] - path.verts[None, :, :], axis=2), axis=1)
        return d, 0
    nc = len(path) - 1
    a_, b_ = path.verts[:-1], path.verts[1:]
    inf_chord = ~path.valid

    def cost(r, j):
        p = points[r]
        d = segment_distances(p, a_[j], b_[j]) + path.sag[j]
        # the chord's ends lie on the element: their distances are exact
        d = np.minimum(d, np.minimum(np.linalg.norm(p - a_[j], axis=1),
                                     np.linalg.norm(p - b_[j], axis=1)))
        d[inf_chord[j]] = np.inf
        return d

    j0 = _map(s_from, anchors_from, anchors_path, s_path, s_points)
    if _kernels.ENABLED:         # the same floats, compiled (core/sweep_kernels.py)
        d, j = _kernels.band_min(points, path, j0, BAND, MAX_STEPS, True)
    else:
        d, j = _band_min(cost, j0, nc)
    far = np.flatnonzero(d > limit)
    if far.size:
        if _kernels.ENABLED and far.size <= GLOBAL_KERNEL_POINTS:
            ub, jg = _kernels.global_nearest(points[far], path, d[far], GLOBAL_CHUNK)
        else:
            ub, jg = _global_nearest(points[far], path, d[far])
        better = ub < d[far]
        d[far[better]], j[far[better]] = ub[better], jg[better]
    d = _refine(points, path, d, j)
    if chords is not None:
        chords.append(j)
    return d, int(far.size)


GLOBAL_CHUNK = 1 << 14
"""Vertices of the path per nearest-segment structure of the global check (bounds its memory;
parts that cannot hold a nearer chord are not built)."""


def _first_of_ties(pts, path: SampledPath, dg, jg, lo):
    """The first of the chords before ``jg`` (down to ``lo``, each valid) at exactly the
    distance ``dg``: where a point's nearest point is the vertex two chords share, both are
    at the same distance; the earlier one is taken (the rule of the compiled check)."""
    jg = jg.copy()
    rows = np.arange(len(jg))
    while rows.size:
        rows = rows[jg[rows] > lo]
        prev = jg[rows] - 1
        rows, prev = rows[path.valid[prev]], prev[path.valid[prev]]
        if not rows.size:
            break
        tie = segment_distances(pts[rows], path.verts[prev], path.verts[prev + 1]) == dg[rows]
        rows = rows[tie]
        jg[rows] = prev[tie]
    return jg


GLOBAL_KERNEL_POINTS = 1 << 12
"""Up to this many points the global check is the compiled scan of bounding boxes
(:func:`nurbspost.core.sweep_kernels.global_nearest`); more (a program that is not the
original's fit at all) go to the k-d trees, whose cost grows more slowly with the points."""


def _global_nearest(pts, path: SampledPath, bound=None):
    """``(distance + sag, chord)`` of each point to the nearest chord of the *whole* path:
    :meth:`~nurbspost.core.distance.Segments.nearest` on consecutive parts of the path of
    :data:`GLOBAL_CHUNK` vertices, the least over the parts (exact: the nearest chord of the
    whole path is the nearest of its part; of two chords at exactly the same distance the
    earlier, :func:`_first_of_ties`). ``bound`` (per point, optional): what the caller
    has already; a part whose bounding box is farther than that from every point is skipped
    (it cannot give a smaller figure: its chords lie in the box), so the figures below
    ``bound`` are those of all parts. :func:`nurbspost.core.sweep_kernels.global_nearest`
    is the same check compiled (the same figures below ``bound``)."""
    n = len(path)
    best = np.full(len(pts), np.inf)
    arg = np.zeros(len(pts), dtype=np.int64)
    for lo in range(0, n - 1, GLOBAL_CHUNK):
        hi = min(n - 1, lo + GLOBAL_CHUNK)          # chords lo .. hi-1
        valid = path.valid[lo:hi]
        if not valid.any():
            continue
        verts = path.verts[lo:hi + 1]
        if bound is not None:
            gap = np.maximum(np.maximum(verts.min(axis=0) - pts, pts - verts.max(axis=0)), 0.0)
            near = np.sqrt(np.einsum("ij,ij->i", gap, gap)) - 1e-9 <= bound
            if not near.any():
                continue
        polys = [p for p in np.split(verts, np.flatnonzero(~valid) + 1) if len(p) >= 2]
        dg, kg = Segments(polys).nearest(pts)
        vidx = lo + np.flatnonzero(valid)
        jg = vidx[np.clip(kg, 0, len(vidx) - 1)]
        jg = _first_of_ties(pts, path, dg, jg, lo)
        ub = dg + path.sag[jg]
        better = ub < best
        best[better], arg[better] = ub[better], jg[better]
    return best, arg


def _refine(points, path: SampledPath, d, j, rounds: int = 4) -> np.ndarray:
    """Newton foot points on the NURBS (``project``) of the chords of the points whose bound
    may be the largest, until the largest bound is a foot-point distance."""
    d = d.copy()
    done = np.zeros(len(d), dtype=bool)
    done |= path.owner[j] < 0            # straight chords: the bound is exact already
    slack = 2.0 * float(path.sag[j].max(initial=0.0))
    for _ in range(rounds):
        if not len(d):
            break
        top = float(d.max())
        cand = np.flatnonzero(~done & (d >= top - slack))
        if cand.size == 0:
            break
        own = path.owner[j[cand]]
        order = np.argsort(own, kind="stable")     # per element its rows, in order
        own_s = own[order]
        cuts = np.flatnonzero(own_s[1:] != own_s[:-1]) + 1
        for rows, k in zip(np.split(cand[order], cuts), own_s[np.concatenate([[0], cuts])]):
            el = path.elements[k]
            done[rows] = True
            proj = getattr(el, "project", None)
            if proj is None:
                continue                 # arcs, executed G5 paths: the chord bound stands
            jj = j[rows]
            pts = points[rows]
            seg_a, seg_b = path.verts[jj], path.verts[jj + 1]
            ab = seg_b - seg_a
            ll = np.einsum("ij,ij->i", ab, ab)
            t = np.clip(np.einsum("ij,ij->i", pts - seg_a, ab) / np.where(ll > 0, ll, 1.0), 0, 1)
            u0 = path.u0[jj] + t * (path.u1[jj] - path.u0[jj])
            _, dn = proj(pts, u0)
            d[rows] = np.minimum(d[rows], dn)
    return d


def _local_nearest(points, ref: SampledPath, center):
    """``(bound, chord)``: the least ``distance to chord + sag`` of every point over the band
    of ``ref``'s chords around ``center`` (moved along while the least lies at its edge)."""
    ra, rb = ref.verts[:-1], ref.verts[1:]
    bad = ~ref.valid

    def cost(r, q):
        d = segment_distances(points[r], ra[q], rb[q]) + ref.sag[q]
        d[bad[q]] = np.inf
        return d

    if _kernels.ENABLED:
        return _kernels.band_min(points, ref, center, BAND, MAX_STEPS, False)
    return _band_min(cost, center, len(ref) - 1)


def _chord_to(p, ref: SampledPath, q):
    """``distance + sag`` of points ``p`` to ``ref``'s chords ``q`` (inf for invalid ones)."""
    d = segment_distances(p, ref.verts[q], ref.verts[q + 1]) + ref.sag[q]
    return np.where(ref.valid[q], d, np.inf)


def _levels(path, vc, dv, qv, ref, floor, limit, eps, max_levels, chunk=CHUNK):
    """The bisection of :func:`path_deviation`: per chord of ``path`` (the valid ones
    ``vc``, in chunks, level by level) the bound along it; ``floor`` is the running maximum
    of the figures that stand."""
    out = np.zeros(len(path) - 1)
    for lo in range(0, len(vc), chunk):          # chords in chunks: bounded temporaries
        owner = vc[lo:lo + chunk]
        p0, p1 = path.verts[owner], path.verts[owner + 1]
        d0, d1, j0, j1 = dv[owner], dv[owner + 1], qv[owner], qv[owner + 1]
        for level in range(max_levels + 1):
            length = np.linalg.norm(p1 - p0, axis=1)
            ub = np.minimum(np.minimum(np.maximum(d0, _chord_to(p1, ref, j0)),
                                       np.maximum(_chord_to(p0, ref, j1), d1)),
                            0.5 * (d0 + d1 + length))
            ends = np.maximum(d0, d1)
            open_ = (ub > ends + eps) & (ub > floor) & (ends <= limit)
            if level == max_levels:
                open_[:] = False
            shut = ~open_
            np.maximum.at(out, owner[shut], ub[shut])
            if not open_.any():
                break
            owner, p0, p1 = owner[open_], p0[open_], p1[open_]
            d0, d1, j0, j1 = d0[open_], d1[open_], j0[open_], j1[open_]
            mid = 0.5 * (p0 + p1)
            dm, jm = _local_nearest(mid, ref, j0)
            floor = max(floor, float(np.max(dm[dm <= limit], initial=0.0)))
            p0, p1 = np.vstack([p0, mid]), np.vstack([mid, p1])
            d0, d1 = np.concatenate([d0, dm]), np.concatenate([dm, d1])
            j0, j1 = np.concatenate([j0, jm]), np.concatenate([jm, j1])
            owner = np.concatenate([owner, owner])
    return out


def _banded(path: SampledPath, ref: SampledPath) -> bool:
    """Whether :func:`path_deviation` measures ``path`` by the band (else against the whole
    reference at once: no valid chord on one side)."""
    return (len(path) > 0 and len(ref) >= 2 and bool(path.valid.any())
            and bool(ref.valid.any()))


def vertex_nearest(path: SampledPath, ref: SampledPath, s_path, s_ref, anchors_path,
                   anchors_ref, lo: int = 0, hi: int | None = None):
    """``(dv, qv)`` of the vertices ``lo:hi`` of ``path``: the least ``distance + sag`` to a
    chord of ``ref`` in the band around each one's mapped position, and that chord
    (:func:`path_deviation`'s first step). Each vertex on its own, so parts give the values
    of the whole, concatenated."""
    q0 = _map(s_path, anchors_path, anchors_ref, s_ref, s_path[lo:hi])
    return _local_nearest(path.verts[lo:hi], ref, q0)


def path_deviation(path: SampledPath, ref: SampledPath, s_path, s_ref, anchors_path,
                   anchors_ref, limit: float, eps: float = 1e-6,
                   max_levels: int = 40, nearest=None) -> tuple[float, int]:
    """Upper bound of the distance of every point of ``path`` (each chord plus its ``sag``) to
    ``ref`` (each chord plus its ``sag``), exact to ``eps`` above the chords' bounds.

    Every vertex gets its nearest reference chord by the sweep; along a chord the distance to
    one reference chord is convex, so the larger end value against either end's nearest
    chord bounds it, and the 1-Lipschitz bound ``(d0 + d1 + L) / 2`` too; a chord whose bound
    exceeds its ends' by more than ``eps`` (it passes a reference vertex between two nearest
    chords) is bisected, its middle located by the sweep from its end's chord, as
    :func:`~nurbspost.core.distance.chord_deviation` does globally; chords that cannot exceed
    the running maximum are not refined. Where the bound exceeds ``limit`` the chord is
    measured against the whole reference (:func:`chord_deviation`). Returns the bound and the
    number of chords measured globally.

    ``nearest`` (optional): a function giving the vertices' nearest chords ``(dv, qv)``, as
    :func:`vertex_nearest` of all of them gives them (computed in parts elsewhere); asked
    only where :func:`_banded` holds."""
    if len(path) == 0:
        return 0.0, 0
    if len(ref) == 0:
        return float("inf"), 0
    vc = np.flatnonzero(path.valid)
    if not _banded(path, ref):
        segs = Segments(ref.polylines())
        return float(segs.nearest(path.verts)[0].max(initial=0.0)), 0
    if nearest is None:
        dv, qv = vertex_nearest(path, ref, s_path, s_ref, anchors_path, anchors_ref)
    else:
        dv, qv = nearest()
    # the running maximum counts only figures that stand (at most ``limit``): chords above it
    # are measured again globally, so their local values must not stop the refinement
    e = np.maximum(dv[vc], dv[vc + 1])
    floor = float(np.max(e[e <= limit], initial=0.0))
    if _kernels.ENABLED:         # the same floats, compiled (core/sweep_kernels.py)
        out = _kernels.path_levels(path, vc, dv, qv, ref, floor, limit, eps, max_levels,
                                   CHUNK, BAND, MAX_STEPS)
    else:
        out = _levels(path, vc, dv, qv, ref, floor, limit, eps, max_levels)
    bound = out[vc] + path.sag[vc]
    far = np.flatnonzero(bound > limit)
    if far.size:
        segs = Segments(ref.polylines())
        a, b = path.verts[vc[far]], path.verts[vc[far] + 1]
        pts = np.empty((2 * far.size, 3))
        pts[0::2], pts[1::2] = a, b
        valid = np.zeros(2 * far.size - 1, dtype=bool)
        valid[0::2] = True
        per, dpts = chord_deviation(segs, pts, valid, eps=eps)
        exact = np.maximum(per[0::2], np.maximum(dpts[0::2], dpts[1::2]))
        exact = exact + path.sag[vc[far]] + float(ref.sag.max(initial=0.0))
        bound[far] = np.minimum(bound[far], exact)
    return float(bound.max(initial=0.0)), int(far.size)


@dataclass
class SweepResult:
    points_checked: int
    max_point_deviation_mm: float
    max_path_deviation_mm: float
    points_global: int          # points the sweep left to the global check
    chords_global: int          # chords of the checked path measured globally
    anchors: int
    feeds: object = None        # sweep_feeds.FeedResult, None where the paths have no feeds


def sweep_check(original: SampledPath, fitted: SampledPath, tol: float,
                contour_tol: float, beside=None) -> SweepResult:
    """(a) every element end of ``original`` (its cutting points) to ``fitted``, (b) every
    point of ``fitted`` to ``original``'s polyline, by the sweep (see the module text).

    (a) and (b) are independent (each reads only the paths and the anchors, found once):
    ``beside`` (optional) is a function that starts a call in another thread of this process
    and returns a function waiting for its outcome
    (:func:`nurbspost.pipeline.beside.in_thread`: the time goes into compiled loops that
    release the GIL). (b) then runs there while this thread measures half of the fitted
    path's vertices for it (:func:`vertex_nearest`: each vertex on its own) and then (a).
    The same figures either way. The feeds (:func:`~nurbspost.core.sweep_feeds.feed_check`)
    are compared on (a)'s correspondence right after (a)."""
    if len(fitted) == 0:
        n = int(np.count_nonzero(original.node))
        return SweepResult(n, float("inf") if n else 0.0, 0.0, 0, 0, 0)
    ia, ib = anchors(original, fitted)
    so, sf = original.cum_length, fitted.cum_length
    io = np.flatnonzero(original.node)
    if len(io) == len(original):        # every vertex an element end (straight moves)
        pts, s_pts = original.verts, so
    else:
        pts, s_pts = original.verts[io], so[io]

    chords: list = []
    feeds: list = [None]

    def part_a():       # (a), then the feeds from its correspondence (while (b) runs beside)
        d, n = point_deviation(pts, s_pts, fitted, so, sf, ia, ib, tol, chords)
        if chords:
            feeds[0] = feed_check(original, fitted, io, chords[0], d <= tol, tol)
        return d, n

    if beside is None or not _banded(fitted, original):
        d_a, n_glob = part_a()
        d_b, n_chords = path_deviation(fitted, original, sf, so, ib, ia, contour_tol)
    else:
        d_a, n_glob, (d_b, n_chords) = _two_threads(fitted, original, sf, so, ib, ia,
                                                    contour_tol, part_a, beside)
    return SweepResult(len(pts), float(d_a.max(initial=0.0)), d_b, n_glob, n_chords,
                       max(0, len(ia) - 2), feeds[0])


def _two_threads(path, ref, s_path, s_ref, a_path, a_ref, limit, part_a, beside):
    """(b) started by ``beside``, its vertices' nearest chords in two halves (the first
    there, the second here), then (a) here; returns ``(d_a, n_a, (d_b, n_b))``."""
    import threading

    n = len(path)
    h = n // 2      # (a) here and the bisection of (b) there cost about the same
    here: list = []
    ready = threading.Event()

    def nearest():
        d0, q0 = vertex_nearest(path, ref, s_path, s_ref, a_path, a_ref, 0, h)
        ready.wait()
        if not here:
            raise RuntimeError("the other half was not measured")
        d1, q1 = here[0]
        return np.concatenate([d0, d1]), np.concatenate([q0, q1])

    wait_b = beside(lambda: path_deviation(path, ref, s_path, s_ref, a_path, a_ref, limit,
                                           nearest=nearest))
    try:
        try:
            here.append(vertex_nearest(path, ref, s_path, s_ref, a_path, a_ref, h, n))
        finally:
            ready.set()
        d_a, n_a = part_a()
    except BaseException:
        if hasattr(wait_b, "cancel"):
            wait_b.cancel()           # nobody will wait for (b)
        raise
    return d_a, n_a, wait_b()
