"""A path sampled once for the sweep check (:mod:`nurbspost.core.sweep`): one polyline, with a
chord-error bound, owner element, parameters, feed and line per chord."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import sample_kernels as _sk

SAG_MM = 1e-4
"""Chord-error bound used to sample curves and arcs (mm): figures are exact to about this
before the Newton refinement of (a)."""
JOIN_MM = 1e-9
"""Two elements join when the end of one is within this of the start of the next."""

@dataclass(frozen=True)
class SampledPath:
    """A path as one polyline with per-chord data.

    ``verts`` (n, 3); chord ``k`` joins ``verts[k]`` and ``verts[k + 1]`` when ``valid[k]``
    (False across a gap between two elements that do not join), lies within ``sag[k]`` of its
    element, belongs to ``elements[owner[k]]`` (-1: a straight move) between the element's
    parameters ``u0[k]`` and ``u1[k]``. ``node[i]`` marks element ends (the cutting points).
    ``feed[k]`` (optional) is the feed of the move chord ``k`` belongs to, as the builder was
    given it (:func:`nurbspost.gcode.verify.summarize`: mm/min, ``-mm/rev`` under G95, nan
    where unknown and on the gaps); ``line[k]`` the line of that move (0 on the gaps).
    """

    verts: np.ndarray
    valid: np.ndarray
    sag: np.ndarray
    owner: np.ndarray
    u0: np.ndarray
    u1: np.ndarray
    node: np.ndarray
    elements: list
    feed: np.ndarray | None = None
    line: np.ndarray | None = None

    def __len__(self):
        return len(self.verts)

    @cached_property
    def cum_length(self) -> np.ndarray:
        """Arc length at every vertex (gaps counted as straight jumps; computed once, kept:
        it goes with the path when a summary is handed between processes)."""
        seg = np.linalg.norm(np.diff(self.verts, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])

    def __reduce__(self):
        """Pickled with its constant arrays as a value and a length (a path of straight moves
        has ``owner`` -1, ``u0`` 0, ``u1`` 1, ``sag`` 0 everywhere: half its bytes), the same
        bits back (handed between processes: ``verify`` on two cores)."""
        arrays = tuple(_packed(getattr(self, name)) for name in _ARRAYS)
        extra = tuple(None if getattr(self, name) is None else _packed(getattr(self, name))
                      for name in _EXTRA)
        return (_unpacked_path, (arrays, self.elements, self.__dict__.get("cum_length"),
                                 extra))

    def polylines(self) -> list:
        """The polylines of the path (split at the invalid chords)."""
        cuts = np.flatnonzero(~self.valid) + 1
        return [p for p in np.split(self.verts, cuts)]


_ARRAYS = ("verts", "valid", "sag", "owner", "u0", "u1", "node")
_EXTRA = ("feed", "line")


def _packed(a: np.ndarray):
    """``a``, or ``(dtype, first value, length)`` for a 1-D array whose items all have the
    bits of its first (a sign of zero or a nan is kept)."""
    if a.ndim != 1 or len(a) < 2 or a.dtype.itemsize not in (1, 4, 8):
        return a
    bits = a.view({8: np.int64, 4: np.int32, 1: np.int8}[a.dtype.itemsize])
    if not bool((bits == bits[0]).all()):
        return a
    return (a.dtype.str, a[:1].copy(), len(a))


def _unpacked(p) -> np.ndarray:
    if type(p) is tuple:
        dtype, first, n = p
        return np.repeat(first.astype(dtype, copy=False), n)
    return p


def _unpacked_path(arrays, elements, cum_length, extra=(None, None)):
    path = SampledPath(*(_unpacked(p) for p in arrays), elements,
                       *(None if p is None else _unpacked(p) for p in extra))
    if cum_length is not None:
        path.__dict__["cum_length"] = cum_length   # the cached_property's value, kept
    return path


def _chord_sag(el, u, pts) -> np.ndarray:
    """Chord-error bound of the chords ``pts[k] -> pts[k + 1]`` of element ``el`` sampled at
    parameters ``u``."""
    from .curve import NurbsCurve
    from .path import Arc

    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if isinstance(el, Arc):
        r = max(float(el.radius), 1e-12)
        half = np.clip(chord / (2.0 * r), 0.0, 1.0)
        return r * (1.0 - np.cos(np.arcsin(half))) + 1e-12
    if isinstance(el, NurbsCurve):
        mid = 0.5 * (u[:-1] + u[1:])
        k = el.curvature(np.concatenate([u, mid]))       # one evaluation: ends and middles
        n = len(u)
        kap = np.maximum.reduce([k[:n - 1], k[n:], k[1:n]])
        return chord ** 2 * kap / 8.0 + 1e-12
    curve = getattr(el, "curve", None)      # LinuxCNC's executed path: lines and arcs
    if hasattr(el, "_sweeps"):
        _, sw, r = el._sweeps()
        seg = np.clip(np.floor(0.5 * (u[:-1] + u[1:])).astype(np.int64), 0, len(r) - 1)
        rr = np.maximum(r[seg], 1e-12)
        half = np.clip(chord / (2.0 * rr), 0.0, 1.0)
        return np.where(sw[seg] == 0.0, 0.0, rr * (1.0 - np.cos(np.arcsin(half)))) + 1e-12
    if curve is not None:
        return _chord_sag(curve, u, pts)
    raise TypeError(f"no chord-error bound for {type(el).__name__}")


_NAN = float("nan")

FLUSH = 1 << 16
"""Straight moves gathered before they go into one array (bounds the list of reader arrays)."""
BATCH = 1 << 11
"""Plain cubic curves sampled in one compiled batch (bounds the batch's temporaries)."""
BACKGROUND_BATCH = 1 << 9
"""The batch when batches are sampled in the background (:class:`PathBuilder`'s
``background``): smaller, so that little is left to sample when the reading ends."""


def _element_chunk(k, u, pts, sag, prev, feed=float("nan"), line=0) -> dict:
    """The chunk of element ``k`` sampled at ``u`` (points ``pts``, chord bounds ``sag``),
    after the vertex ``prev`` (or None)."""
    joined_first = prev is not None and bool(np.all(np.abs(pts[0] - prev) <= JOIN_MM))
    n = len(pts)
    node = np.zeros(n, dtype=bool)
    node[[0, -1]] = True
    return dict(verts=pts, joined_first=joined_first, sag=sag,
                owner=np.full(n - 1, k, dtype=np.int64), u0=u[:-1], u1=u[1:], node=node,
                feed=feed, line=line)


class PathBuilder:
    """Collects a path element by element into a :class:`SampledPath`.

    :meth:`line` takes straight moves (start, end: arrays whose first 3 values are X Y Z; the
    reader's shared position arrays make the join test an identity test), :meth:`element`
    anything with ``sample_by_chord`` (sampled within ``sag_tol``).

    ``background`` (optional): a function that starts a call elsewhere and returns a
    function waiting for its outcome (:func:`nurbspost.pipeline.beside.in_thread`, or a
    one-thread executor's ``lambda fn: ex.submit(fn).result``); the batches of plain cubics
    are then sampled there while the caller goes on reading (the compiled loops release the
    GIL), each into its own chunks, so the path is the same array for array.

    Each move may come with its ``feed`` and ``line`` (the path's :attr:`SampledPath.feed`
    and :attr:`SampledPath.line`; nan and 0 when not given)."""

    def __init__(self, sag_tol: float = SAG_MM, background=None):
        self.sag_tol = sag_tol
        self._background = background
        self._batch = BATCH if background is None else BACKGROUND_BATCH
        self._waits: list = []          # batches sampled in the background, in order
        self._singles: list = []        # vertices of lines since the last chunk (arrays)
        self._joined: list = []         # per single vertex: chord from the previous vertex
        self._sfeed: list = []          # per single vertex: that chord's feed and line
        self._sline: list = []
        self._chunks: list = []         # finished pieces: dicts of arrays
        self._prev = None               # the last vertex (array) or None
        self._prev_xyz = None
        self._pending: list = []        # chunks of plain cubics not sampled yet
        self.elements: list = []

    def line(self, start, end, feed=_NAN, line=0) -> None:
        prev = self._prev if self._prev is not None else self._prev_xyz
        if start is not prev and (prev is None or not _same(start, prev)):
            self._singles.append(start)
            self._joined.append(False)
            self._sfeed.append(_NAN)
            self._sline.append(0)
        self._singles.append(end)
        self._joined.append(True)
        self._sfeed.append(feed)
        self._sline.append(line)
        self._prev = end
        self._prev_xyz = None
        if len(self._singles) >= FLUSH:   # the reader's arrays go into one array at a time
            self._flush()

    def lines(self, start, ends, feed=_NAN, line=0) -> None:
        """Straight moves from ``start`` through every row of ``ends`` ((m, >= 3), a run of
        the reader read as an array, on the consecutive lines from ``line``, all at ``feed``):
        the same path as :meth:`line` for each move."""
        prev = self._prev if self._prev is not None else self._prev_xyz
        if start is not prev and (prev is None or not _same(start, prev)):
            self._singles.append(start)
            self._joined.append(False)
            self._sfeed.append(_NAN)
            self._sline.append(0)
        self._flush()
        v = np.ascontiguousarray(ends[:, :3], dtype=float)
        m = len(v)
        self._chunks.append(dict(verts=v, joined=np.ones(m, dtype=bool), sag=np.zeros(m - 1),
                                 owner=np.full(m - 1, -1, dtype=np.int64),
                                 u0=np.zeros(m - 1), u1=np.ones(m - 1),
                                 node=np.ones(m, dtype=bool), feed=feed, line=line))
        self._prev = ends[-1]
        self._prev_xyz = v[-1]

    def element(self, el, feed=_NAN, line=0) -> None:
        from .curve import NurbsCurve

        if (_sk.ENABLED and type(el) is NurbsCurve and el.kernel_tck() is not None
                and el.ndim == 3):
            self._pend(el, feed, line)
            return
        # NURBS at sag_tol (their points are refined by Newton foot points), arcs and the
        # lines and arcs of an executed G5 path at a tenth of it (cheap: analytic sagitta)
        tol = self.sag_tol if isinstance(el, NurbsCurve) else 0.1 * self.sag_tol
        u, pts = el.sample_by_chord(tol)
        pts = np.asarray(pts, dtype=float)[:, :3]
        u = np.asarray(u, dtype=float)
        sag = _chord_sag(el, u, pts)
        prev = self._last_xyz()
        k = len(self.elements)
        self.elements.append(el)
        self._flush()
        self._chunks.append(_element_chunk(k, u, pts, sag, prev, feed, line))
        self._prev = None
        self._prev_xyz = pts[-1]

    def _pend(self, el, feed=_NAN, line=0) -> None:
        """A plain cubic: its chunk is sampled later with others in one compiled batch
        (:func:`~nurbspost.core.sample_kernels.sample_cubics`: the same floats as
        :meth:`element`'s numpy code); its end point (what the next move's join test needs)
        now, by the same evaluation."""
        prev = self._last_xyz()
        k = len(self.elements)
        self.elements.append(el)
        self._flush()
        t, cc, _ = el._tck
        end = _sk.end_point(t, cc)
        chunk = {"pending": (k, el, prev), "feed": feed, "line": line}
        self._chunks.append(chunk)
        self._pending.append(chunk)
        self._prev = None
        self._prev_xyz = end
        if len(self._pending) >= self._batch:
            if self._background is None:
                self._sample_pending()
            else:
                pend, self._pending = self._pending, []
                self._waits.append(self._background(lambda: self._sample_batch(pend)))

    def _sample_pending(self) -> None:
        pend, self._pending = self._pending, []
        self._sample_batch(pend)

    def _sample_batch(self, pend) -> None:
        """Sample the pending chunks ``pend`` (their curves) and fill them in."""
        if not pend:
            return
        els = [c["pending"][1] for c in pend]
        u, pts, sag, count, flag = _sk.sample_cubics([e._tck for e in els], self.sag_tol)
        # the chunks of the whole batch at once (each curve's arrays are views of these):
        # _element_chunk's join test, owners and element ends
        n = len(pend)
        prev = np.full((n, 3), np.nan)              # nan: no previous vertex, not joined
        ks = np.empty(n, dtype=np.int64)
        for i, c in enumerate(pend):
            k, _, p = c["pending"]
            ks[i] = k
            if p is not None:
                prev[i] = p
        first = np.minimum(count[:-1], max(len(pts) - 1, 0))
        joined = (np.all(np.abs(pts[first] - prev) <= JOIN_MM, axis=1) if len(pts)
                  else np.zeros(n, dtype=bool)).tolist()
        owner = np.repeat(ks, np.diff(count))
        node = np.zeros(len(pts), dtype=bool)
        node[count[:-1][count[:-1] < count[1:]]] = True
        node[count[1:][count[:-1] < count[1:]] - 1] = True
        cl = count.tolist()
        for i, c in enumerate(pend):
            k, el, p = c.pop("pending")
            if flag[i]:             # numpy's special cases: the numpy code
                uu, pp = el.sample_by_chord(self.sag_tol)
                pp = np.asarray(pp, dtype=float)[:, :3]
                uu = np.asarray(uu, dtype=float)
                c.update(_element_chunk(k, uu, pp, _chord_sag(el, uu, pp), p, c["feed"],
                                        c["line"]))
                continue
            a, b = cl[i], cl[i + 1]
            c.update(verts=pts[a:b], joined_first=p is not None and joined[i],
                     sag=sag[a:b - 1], owner=owner[a:b - 1], u0=u[a:b - 1], u1=u[a + 1:b],
                     node=node[a:b])

    def _last_xyz(self):
        if self._singles:
            return np.asarray(self._singles[-1][:3], dtype=float)
        return self._prev_xyz

    def _flush(self) -> None:
        if not self._singles:
            return
        v = np.ascontiguousarray(np.array(self._singles, dtype=float)[:, :3])
        j = np.array(self._joined, dtype=bool)
        m = len(v)
        self._chunks.append(dict(verts=v, joined=j, sag=np.zeros(m - 1),
                                 owner=np.full(m - 1, -1, dtype=np.int64),
                                 u0=np.zeros(m - 1), u1=np.ones(m - 1),
                                 node=np.ones(m, dtype=bool),
                                 feed=np.array(self._sfeed, dtype=float),
                                 line=np.array(self._sline, dtype=np.int32)))
        self._prev_xyz = v[-1]
        self._singles, self._joined, self._sfeed, self._sline = [], [], [], []
        # ``_prev`` (the last end, an array of the reader) stays: the next line's start is
        # usually that very array

    def finish(self) -> SampledPath:
        self._flush()
        self._sample_pending()
        waits, self._waits = self._waits, []
        for wait in waits:                    # every batch in the background filled in
            wait()
        verts, valid, sag, owner, u0, u1, node = [], [], [], [], [], [], []
        # per piece of chords: its feed and first line (repeated at the end, in one call), the
        # singles' arrays and the runs' consecutive lines filled in after
        fval, fcnt, lbase, arrays, steps = [], [], [], [], []
        nan = float("nan")
        first = True
        for c in self._chunks:
            v = c["verts"]
            if "joined" in c:                     # lines: a joined flag per vertex
                j = c["joined"]
                if first:
                    j = j.copy()
                    j[0] = False
                f, ln = c["feed"], c["line"]
                m = len(v)
                run = type(f) is not np.ndarray   # a run: one feed, consecutive lines
                if not first:                     # the chord into this chunk's first vertex
                    valid.append(j[:1])
                    sag.append(np.zeros(1))
                    owner.append(np.full(1, -1, dtype=np.int64))
                    u0.append(np.zeros(1))
                    u1.append(np.ones(1))
                    if not j[0]:
                        fval.append(nan), lbase.append(0)
                    elif run:
                        fval.append(f), lbase.append(ln)
                    else:
                        fval.append(float(f[0])), lbase.append(int(ln[0]))
                    fcnt.append(1)
                fcnt.append(m - 1)
                if run:
                    fval.append(f), lbase.append(ln + 1)
                    if m > 2:
                        steps.append((len(fcnt) - 1, m - 1))
                else:
                    fval.append(nan), lbase.append(0)
                    arrays.append((len(fcnt) - 1, f[1:], ln[1:]))
                verts.append(v)
                node.append(c["node"])
                valid.append(j[1:])
                sag.append(c["sag"])
                owner.append(c["owner"])
                u0.append(c["u0"])
                u1.append(c["u1"])
            else:                                 # a sampled element
                if not first:
                    if c["joined_first"]:
                        v = v[1:]                 # its start is the previous end
                        nd = c["node"][1:]
                    else:
                        nd = c["node"]
                        valid.append(np.zeros(1, dtype=bool))
                        sag.append(np.zeros(1))
                        owner.append(np.full(1, -1, dtype=np.int64))
                        u0.append(np.zeros(1))
                        u1.append(np.ones(1))
                        fval.append(nan), fcnt.append(1), lbase.append(0)
                else:
                    nd = c["node"]
                fval.append(c["feed"]), fcnt.append(len(c["sag"])), lbase.append(c["line"])
                verts.append(v)
                node.append(nd)
                valid.append(np.ones(len(c["sag"]), dtype=bool))
                sag.append(c["sag"])
                owner.append(c["owner"])
                u0.append(c["u0"])
                u1.append(c["u1"])
            first = False
        if not verts:
            z = np.zeros(0)
            return SampledPath(np.zeros((0, 3)), z.astype(bool), z, z.astype(np.int64), z, z,
                               z.astype(bool), self.elements, z, z.astype(np.int32))
        counts = np.array(fcnt, dtype=np.int64)
        feed = np.repeat(np.array(fval, dtype=float), counts)
        line = np.repeat(np.array(lbase, dtype=np.int32), counts)
        if arrays or steps:
            start = np.cumsum(counts) - counts
            for i, f, ln in arrays:               # the singles: a feed and line per chord
                a = int(start[i])
                feed[a:a + len(f)] = f
                line[a:a + len(ln)] = ln
            for i, k in steps:                    # the runs: consecutive lines
                a = int(start[i])
                line[a:a + k] += np.arange(k, dtype=np.int32)
        return SampledPath(np.vstack(verts), np.concatenate(valid).astype(bool),
                           np.concatenate(sag), np.concatenate(owner), np.concatenate(u0),
                           np.concatenate(u1), np.concatenate(node), self.elements,
                           feed, line)


def _same(a, b) -> bool:
    return (abs(a[0] - b[0]) <= JOIN_MM and abs(a[1] - b[1]) <= JOIN_MM
            and abs(a[2] - b[2]) <= JOIN_MM)
