"""Feeds and motion kinds of the sweep (:mod:`nurbspost.core.sweep`): the fitted path cuts at the
feed of the original moves it covers, and where the original does not cut (a rapid, or any move
that is not a feed move) the fitted path does not cut either.

The correspondence is the one check (a) found: every cutting point ``k`` of the original (vertex
``v[k]``) and the fitted chord ``j[k]`` nearest to it. Three rules, each vectorised and linear:

feed at the points
    The fitted chord at point ``k`` runs at the feed of the original move into ``v[k]`` or of
    the one out of it (both are allowed: a point where the feed changes belongs to both moves);
    where the point is a vertex of the fitted path (to :data:`SHARED_MM`), the fitted chord on
    its other side may (either is the nearest; zero-length moves make such ties).
feed between the points
    Every fitted chord strictly between ``j[k]`` and ``j[k + 1]`` runs at the feed of the
    original move from ``v[k]`` to ``v[k + 1]`` (a curve covering one move of another feed
    is found so, though both its ends pass the first rule); a fitted chord of zero length
    (a zero-length move at a point, whose neighbours tie) is left to the first rule.
no cut across a rapid
    Where the original has a gap between ``v[k]`` and ``v[k + 1]`` (a rapid, or a move verify
    does not follow), the fitted chords ``j[k] .. j[k + 1]`` include a gap too; and where the
    original cuts from ``v[k]`` to ``v[k + 1]``, no fitted chord between them is a gap (a cut
    move turned into a rapid: ``kind`` ``"uncut"``).

Feeds are compared as values (:attr:`~nurbspost.core.sampled.SampledPath.feed`: mm/min, the
speed G93 implies, ``-mm/rev`` under G95), so a fitted curve that states the F its lines had
modally, or in another spelling, matches; two feeds match within :data:`FEED_REL` of the larger
plus :data:`FEED_ABS_MM_MIN` (F is written at controller precision: 3 decimals in mm, 4 in
inch). A feed the reader does not know (nan: an ``F#1``) matches only an unknown feed. Points
beyond the point tolerance are left out (check (a) fails there already), and so are the stretches
where the correspondence runs backwards (``j[k + 1] < j[k]``: the programs are not in the same
order there, which (a) and (b) measure)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FEED_REL = 1e-6
"""Relative tolerance of a feed comparison."""
FEED_ABS_MM_MIN = 0.0013
"""Absolute tolerance of a feed comparison (mm/min): half the last digit of an inch feed
written with 4 decimals (0.00005 inch/min = 0.00127 mm/min), more than that of 3 decimals in
mm (0.0005)."""
SHARED_MM = 1e-9
"""A cutting point this close (every axis) to a fitted vertex is at that vertex: the fitted
chords on both sides of it are its neighbours (either may be found the nearest)."""
TIE_BAND = 3
"""Chords on either side of the nearest one looked at for ties (:func:`_ties`)."""
SHOWN = 20
"""Mismatches listed (the first ones in the original's order); all are counted."""


@dataclass
class FeedResult:
    checked: int                       # cutting points compared
    mismatches: int                    # mismatches found (all of them)
    first: list = field(default_factory=list)   # up to SHOWN, dicts (see feed_check)

    @property
    def ok(self) -> bool:
        return self.mismatches == 0


def same_feed(a, b) -> np.ndarray:
    """Whether feeds ``a`` and ``b`` match (see the module text); two unknown feeds do."""
    with np.errstate(invalid="ignore"):
        close = np.abs(a - b) <= FEED_REL * np.maximum(np.abs(a), np.abs(b)) + FEED_ABS_MM_MIN
    return close | (np.isnan(a) & np.isnan(b))


def _value(x) -> float | None:
    x = float(x)
    return None if x != x else x


def _ties(original, fitted, v, j, rows):
    """``(lo, hi)``: for the points ``rows`` (of ``v``, nearest chords ``j``) the first and the
    last chord within :data:`TIE_BAND` of ``j`` that is as near to the point as ``j`` (to
    :data:`SHARED_MM`): where a path passes a point twice or has a zero-length move there,
    several chords are nearest and the sweep names one of them."""
    from .distance import segment_distances

    nf = len(fitted)
    p = original.verts[v[rows]]
    jr = j[rows]
    fv = fitted.verts
    base = segment_distances(p, fv[jr], fv[jr + 1]) + SHARED_MM
    lo, hi = jr.copy(), jr.copy()
    for o in range(1, TIE_BAND + 1):
        for sign, out in ((-1, lo), (1, hi)):
            c = jr + sign * o
            inside = (c >= 0) & (c <= nf - 2)
            cc = np.clip(c, 0, nf - 2)
            tie = inside & fitted.valid[cc] & (segment_distances(p, fv[cc], fv[cc + 1]) <= base)
            if sign < 0:
                np.minimum(out, np.where(tie, cc, out), out=out)
            else:
                np.maximum(out, np.where(tie, cc, out), out=out)
    return lo, hi


def feed_check(original, fitted, v, j, ok_points, tol: float = 0.0) -> FeedResult | None:
    """The feed rules of the module text for the cutting points ``v`` (vertex indices of
    ``original``, increasing) whose nearest chords of ``fitted`` are ``j``; ``ok_points``:
    the points within the point tolerance. None when a path has no feeds
    (:attr:`~nurbspost.core.sampled.SampledPath.feed`).

    Each rule is first applied to the chords ``j``; where it fails, again more widely: the
    point rule with every fitted chord from ``j`` of the point before to ``j`` of the point
    after (and :data:`TIE_BAND` more on either side) that passes within ``tol`` of the point
    (where two passes overlap, the nearest chord may be the other pass's:
    :func:`_matched_near`), the rule between the points from the last chord that ties with
    ``j`` of one point to the first of the next (:func:`_ties`), the rapid rule from the first
    tie of one to the last of the next. So a mismatch is one whichever of the candidates the
    sweep took.

    Each mismatch is a dict: ``kind`` (``"feed"`` or ``"rapid"``), ``fitted_line`` and
    ``original_line`` (the lines of the moves compared; for a rapid, the original's first move
    after it), ``fitted_feed`` and ``original_feed`` (mm/min as compared; None: unknown or no
    feed move)."""
    of, ff = original.feed, fitted.feed
    if of is None or ff is None:
        return None
    no, nf = len(original), len(fitted)
    if len(v) == 0 or nf < 2 or no < 2:
        return FeedResult(0, 0)
    ovalid, fvalid = original.valid, fitted.valid
    v = np.asarray(v, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)          # chords of the sweep: 0 .. nf - 2
    ok_points = np.asarray(ok_points, dtype=bool)
    bad_o, bad_f, kinds = [], [], []

    nan = np.nan
    # feed at the points: first the exact test for all (the same numbers read on both
    # sides), then the points it does not pass, by the rule itself
    every = len(v) == no            # every vertex a cutting point: no gathers needed
    if every:
        oin = np.empty(no)
        oin[0], oin[1:] = nan, of
        oout = np.empty(no)
        oout[:-1], oout[-1] = of, nan
    else:
        oin = np.where(v > 0, of[np.maximum(v - 1, 0)], nan)
        oout = np.where(v < no - 1, of[np.minimum(v, no - 2)], nan)
    fj = ff[j]
    exact = (fj == oin) | (fj == oout)

    def sides(rows):
        vr = v[rows]
        vin, vout = np.maximum(vr - 1, 0), np.minimum(vr, no - 2)
        return vin, vout, (vr > 0) & ovalid[vin], (vr < no - 1) & ovalid[vout]

    def at_point(rows, c):
        vin, vout, in_ok, out_ok = sides(rows)
        fc = ff[c]
        return fvalid[c] & ((in_ok & same_feed(fc, of[vin])) | (out_ok & same_feed(fc, of[vout])))

    k = np.flatnonzero(~exact)
    if k.size:
        vin, vout, in_ok, out_ok = sides(k)
        k = k[ok_points[k] & fvalid[j[k]] & (in_ok | out_ok) & ~at_point(k, j[k])]
    if k.size:
        k = k[~_matched_near(original, fitted, v, j, k, at_point, tol)]
        vin, vout, in_ok, _ = sides(k)
        bad_o.append(np.where(in_ok, vin, vout))
        bad_f.append(j[k])
        kinds.append(np.zeros(len(k), dtype=np.int8))

    if len(v) >= 2:
        # no cut across a rapid: an original gap right after v[k] (v[k + 1] = v[k] + 1)
        g = np.flatnonzero(~ovalid)
        k = g if every else np.searchsorted(v, g)
        if not every and k.size:
            inside = k < len(v) - 1
            k, g = k[inside], g[inside]
            k = k[(v[k] == g) & (v[k + 1] == g + 1)]
        if k.size:
            k = k[ok_points[k] & ok_points[k + 1] & (j[k + 1] >= j[k])]
        if k.size:
            gaps = np.flatnonzero(~fvalid)

            def no_gap(a, b):                   # no fitted gap among chords a .. b
                return np.searchsorted(gaps, a, "left") == np.searchsorted(gaps, b, "right")

            k = k[no_gap(j[k], j[k + 1])]
            if k.size:
                a, _ = _ties(original, fitted, v, j, k)
                _, b = _ties(original, fitted, v, j, k + 1)
                k = k[no_gap(a, b)]
                bad_o.append(np.minimum(v[k + 1], no - 2))     # the original's next move
                bad_f.append(j[k + 1])
                kinds.append(np.ones(len(k), dtype=np.int8))
        # feed between the points: chords strictly inside (j[k], j[k + 1]); first the
        # ranges whose chords are not all exactly at the feed of the original's move
        ja, jb = j[:-1], j[1:]
        k = _ranges_to_check(ff, j, fj != oout[:len(v)])
        if k.size:
            k = k[ok_points[k] & ok_points[k + 1] & ovalid[np.minimum(v[k], no - 2)]]
        if k.size:
            r, c = _inside(fitted, k, ja[k], jb[k], of[np.minimum(v[k], no - 2)], nf)
            if r.size:
                k = np.unique(r)
                _, a = _ties(original, fitted, v, j, k)
                b, _ = _ties(original, fitted, v, j, k + 1)
                r, c = _inside(fitted, k, a, b, of[np.minimum(v[k], no - 2)], nf)
                if r.size:
                    keep = np.concatenate([[True], r[1:] != r[:-1]])   # one per stretch
                    r, c = r[keep], c[keep]
                    gap = ~fvalid[c]          # named by the fitted move after the gap
                    bad_o.append(np.minimum(v[r], no - 2))
                    bad_f.append(np.where(gap, np.minimum(c + 1, nf - 2), c))
                    kinds.append(np.where(gap, 2, 0).astype(np.int8))

    checked = int(np.count_nonzero(ok_points))
    if not bad_o or not sum(len(x) for x in bad_o):
        return FeedResult(checked, 0)
    oc, fc, kd = np.concatenate(bad_o), np.concatenate(bad_f), np.concatenate(kinds)
    lo = original.line[oc] if original.line is not None else oc
    lf = fitted.line[fc] if fitted.line is not None else fc
    order = np.lexsort((kd, lf, lo))
    oc, fc, kd, lo, lf = oc[order], fc[order], kd[order], lo[order], lf[order]
    once = np.concatenate([[True], (lo[1:] != lo[:-1]) | (lf[1:] != lf[:-1])
                           | (kd[1:] != kd[:-1])])
    oc, fc, kd = oc[once], fc[once], kd[once]       # a pair of lines found twice: once
    first = []
    for o, f, kind in zip(oc[:SHOWN].tolist(), fc[:SHOWN].tolist(), kd[:SHOWN].tolist()):
        rapid = kind == 1
        first.append({"kind": ("feed", "rapid", "uncut")[kind],
                      "fitted_line": int(fitted.line[f]) if fitted.line is not None else None,
                      "original_line": (int(original.line[o])
                                        if original.line is not None else None),
                      "fitted_feed": None if kind == 2 else _value(ff[f]),
                      "original_feed": None if rapid else _value(of[o])})
    return FeedResult(checked, int(len(oc)), first)


NEAR_CHORDS = 64
"""Most chords :func:`_matched_near` looks at per point (more: the point stays a mismatch)."""


def _matched_near(original, fitted, v, j, rows, at_point, tol):
    """Per point of ``rows``: whether a valid fitted chord from ``j`` of the point before to
    ``j`` of the point after (widened by :data:`TIE_BAND`) lies within ``tol`` (plus its
    ``sag``) of the point and runs at the feed of the original move into or out of it
    (``at_point(rows, chords)``)."""
    from .distance import segment_distances

    nf, n = len(fitted), len(v)
    prev = j[np.maximum(rows - 1, 0)]
    nxt = j[np.minimum(rows + 1, n - 1)]
    a = np.maximum(np.minimum(np.minimum(prev, j[rows]), nxt) - TIE_BAND, 0)
    b = np.minimum(np.maximum(np.maximum(prev, j[rows]), nxt) + TIE_BAND, nf - 2)
    lens = b - a + 1
    lens = np.where(lens <= NEAR_CHORDS, lens, 0)
    total = int(lens.sum())
    found = np.zeros(len(rows), dtype=bool)
    if total == 0:
        return found
    idx = np.repeat(np.arange(len(rows)), lens)
    chords = np.repeat(a - (np.cumsum(lens) - lens), lens) + np.arange(total)
    p = original.verts[v[rows[idx]]]
    fv = fitted.verts
    near = segment_distances(p, fv[chords], fv[chords + 1]) <= tol + fitted.sag[chords]
    hit = near & at_point(rows[idx], chords)
    found[idx[hit]] = True
    return found


def _ranges_to_check(ff, j, differs) -> np.ndarray:
    """The ``k`` whose fitted chords strictly between ``j[k]`` and ``j[k + 1]`` may not all be
    exactly at the feed of the original's move out of point ``k``: ``differs[k]`` (the chord
    ``j[k]`` is not at it) or the fitted feed changes inside (``ff[c] != ff[c - 1]``, a gap's
    nan too). Where ``j`` increases (the sweep in order) the few changes are placed by a
    search, else every range is looked at."""
    ja, jb = j[:-1], j[1:]
    wide = jb > ja + 1
    change = np.flatnonzero(ff[1:] != ff[:-1]) + 1
    if change.size == 0:
        return np.flatnonzero(wide & differs[:-1])
    if bool(np.all(jb >= ja)):
        at = np.searchsorted(j, change, "left") - 1      # the last point before the change
        ok = (at >= 0) & (at < len(j) - 1)
        at, c = at[ok], change[ok]
        at = at[j[at + 1] > c]                # the change lies inside that range
        mark = wide & differs[:-1]
        mark[at] = True
        return np.flatnonzero(mark & wide)
    counts = np.concatenate([[0], np.cumsum(ff[1:] != ff[:-1])])     # changes at c <= i
    hi = np.maximum(jb - 1, ja)
    return np.flatnonzero(wide & (differs[:-1] | (counts[hi] != counts[ja])))


def _inside(fitted, k, a, b, want, nf):
    """``(rows, chords)``: the fitted chords strictly between ``a[i]`` and ``b[i]`` that
    move and run at another feed than ``want[i]``, or are gaps (the fitted program does not
    cut there: a rapid where the original cuts) (``rows``: ``k[i]``)."""
    lens = np.maximum(b - a - 1, 0)
    total = int(lens.sum())
    if total == 0 or total > 2 * nf:            # in order: at most every chord once
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    idx = np.repeat(np.arange(len(k)), lens)
    first = np.repeat(a + 1 - (np.cumsum(lens) - lens), lens)
    chords = first + np.arange(total)
    fv = fitted.verts
    moves = np.any(np.abs(fv[chords + 1] - fv[chords]) > SHARED_MM, axis=1)
    valid = fitted.valid[chords]
    wrong = (valid & moves & ~same_feed(fitted.feed[chords], want[idx])) | ~valid
    return k[idx[wrong]], chords[wrong]
