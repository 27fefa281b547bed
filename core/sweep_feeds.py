"""Feeds and motion kinds of the sweep (:mod:`nurbspost.core.sweep`): the fitted path cuts at the
feed of the original moves it covers, and where the original does not cut (a rapid, or any move
that is not a feed move) the fitted path does not cut either.

The correspondence is the one check (a) found: every cutting point ``k`` of the original (vertex
``v[k]``) and the fitted chord ``j[k]`` nearest to it. Three rules, each vectorised and linear:

feed at the points
    The fitted chord at point ``k`` runs at the feed of the original move into ``v[k]`` or of
    the one out of it (both are allowed: a point where the feed changes belongs to both moves).
feed between the points
    Every fitted chord strictly between ``j[k]`` and ``j[k + 1]`` runs at the feed of the
    original move from ``v[k]`` to ``v[k + 1]`` (a curve covering one move of another feed
    is found so, though both its ends pass the first rule).
no cut across a rapid
    Where the original has a gap between ``v[k]`` and ``v[k + 1]`` (a rapid, or a move verify
    does not follow), the fitted chords ``j[k] .. j[k + 1]`` include a gap too.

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


def feed_check(original, fitted, v, j, ok_points) -> FeedResult | None:
    """The feed rules of the module text for the cutting points ``v`` (vertex indices of
    ``original``, increasing) whose nearest chords of ``fitted`` are ``j``; ``ok_points``:
    the points within the point tolerance. None when a path has no feeds
    (:attr:`~nurbspost.core.sampled.SampledPath.feed`).

    Each mismatch is a dict: ``kind`` (``"feed"`` or ``"rapid"``), ``fitted_line`` and
    ``original_line`` (the lines of the moves compared; for a rapid, the original's first move
    after it), ``fitted_feed`` and ``original_feed`` (mm/min as compared; None: unknown or no
    feed move)."""
    of, ff = original.feed, fitted.feed
    if of is None or ff is None or len(v) == 0 or len(fitted) < 2:
        return None if of is None or ff is None else FeedResult(0, 0)
    no, nf = len(original), len(fitted)
    ovalid, fvalid = original.valid, fitted.valid
    v = np.asarray(v, dtype=np.int64)
    j = np.clip(np.asarray(j, dtype=np.int64), 0, nf - 2)
    ok_points = np.asarray(ok_points, dtype=bool)
    bad_o, bad_f, kinds, o_feed, f_feed = [], [], [], [], []

    # feed at the points
    has_in = v > 0
    has_out = v < no - 1
    vin, vout = np.maximum(v - 1, 0), np.minimum(v, no - 2)
    in_ok = has_in & ovalid[vin] if no > 1 else np.zeros(len(v), dtype=bool)
    out_ok = has_out & ovalid[vout] if no > 1 else np.zeros(len(v), dtype=bool)
    fj = ff[j]
    if no > 1:
        match = (in_ok & same_feed(fj, of[vin])) | (out_ok & same_feed(fj, of[vout]))
    else:
        match = np.zeros(len(v), dtype=bool)
    bad = ok_points & fvalid[j] & (in_ok | out_ok) & ~match
    if bad.any():
        k = np.flatnonzero(bad)
        oc = np.where(in_ok[k], vin[k], vout[k])
        bad_o.append(oc)
        bad_f.append(j[k])
        kinds.append(np.zeros(len(k), dtype=np.int8))

    if len(v) >= 2 and no > 1:
        pair = ok_points[:-1] & ok_points[1:]
        ja, jb = j[:-1], j[1:]
        forward = pair & (jb >= ja)
        # no cut across a rapid: an original gap right after v[k] (v[k + 1] = v[k] + 1)
        gap = forward & (v[1:] == v[:-1] + 1) & ~ovalid[np.minimum(v[:-1], no - 2)]
        if gap.any():
            k = np.flatnonzero(gap)
            cut = np.concatenate([[0], np.cumsum(~fvalid)])     # gaps among chords < i
            covered = cut[jb[k] + 1] - cut[ja[k]] == 0
            if covered.any():
                k = k[covered]
                after = np.minimum(v[k + 1], no - 2)            # the original's next move
                bad_o.append(after)
                bad_f.append(jb[k])
                kinds.append(np.ones(len(k), dtype=np.int8))
        # feed between the points: chords strictly inside (j[k], j[k + 1])
        inner = forward & (jb > ja + 1) & ovalid[np.minimum(v[:-1], no - 2)]
        if inner.any():
            k = np.flatnonzero(inner)
            lens = jb[k] - ja[k] - 1
            if int(lens.sum()) <= 2 * nf:                      # in order: at most every chord
                rows = np.repeat(k, lens)
                first = np.repeat(ja[k] + 1 - (np.cumsum(lens) - lens), lens)
                chords = first + np.arange(len(rows))
                want = of[np.minimum(v[rows], no - 2)]
                wrong = fvalid[chords] & ~same_feed(ff[chords], want)
                if wrong.any():
                    r, c = rows[wrong], chords[wrong]
                    keep = np.concatenate([[True], r[1:] != r[:-1]])   # one per stretch
                    bad_o.append(np.minimum(v[r[keep]], no - 2))
                    bad_f.append(c[keep])
                    kinds.append(np.zeros(int(keep.sum()), dtype=np.int8))

    if not bad_o:
        return FeedResult(int(np.count_nonzero(ok_points)), 0)
    oc, fc, kd = np.concatenate(bad_o), np.concatenate(bad_f), np.concatenate(kinds)
    order = np.lexsort((kd, fc, oc))
    oc, fc, kd = oc[order], fc[order], kd[order]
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
        first.append({"kind": "rapid" if rapid else "feed",
                      "fitted_line": int(fitted.line[f]) if fitted.line is not None else None,
                      "original_line": (int(original.line[o])
                                        if original.line is not None else None),
                      "fitted_feed": _value(ff[f]),
                      "original_feed": None if rapid else _value(of[o])})
    return FeedResult(int(np.count_nonzero(ok_points)), int(len(oc)), first)
