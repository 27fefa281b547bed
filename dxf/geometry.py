"""Geometry the DXF reader needs (representation changes only): exact conics as rational
quadratic NURBS, clamping by knot insertion, reversal, and chaining elements into paths.

Part of :mod:`.reader`."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..core.curve import NurbsCurve
from ..core.path import Arc, Line

Element = NurbsCurve | Line | Arc


# ------------------------------------------------------------------------------------------
# geometry helpers (representation changes only)
# ------------------------------------------------------------------------------------------
def conic_nurbs(center, x_axis, y_axis, t0: float, sweep: float) -> NurbsCurve:
    """Exact rational quadratic NURBS of ``C(t) = center + x_axis cos t + y_axis sin t`` for
    ``t`` from ``t0`` over ``sweep`` radians (negative sweeps run the other way).

    One Bezier segment per started quarter turn; middle control points have weight
    ``cos(delta / 2)``. Knots are the swept angle from 0 (double interior knots). A full turn
    ends exactly on its first control point.
    """
    c = np.asarray(center, dtype=float)
    x = np.asarray(x_axis, dtype=float)
    y = np.asarray(y_axis, dtype=float)
    if sweep < 0:
        y, t0, sweep = -y, -t0, -sweep
    if not sweep > 0:
        raise ValueError("conic_nurbs: empty sweep")
    full = abs(sweep - 2 * math.pi) < 1e-12
    k = max(1, int(math.ceil(sweep / (math.pi / 2) - 1e-9)))
    delta = sweep / k
    wm = math.cos(delta / 2)
    pts, w = [], []
    for j in range(k + 1):
        t = t0 + j * delta
        pts.append(c + x * math.cos(t) + y * math.sin(t))
        w.append(1.0)
        if j < k:
            tm = t + delta / 2
            pts.append(c + (x * math.cos(tm) + y * math.sin(tm)) / wm)
            w.append(wm)
    if full:
        pts[-1] = pts[0]
    knots = [0.0] * 3 + [j * delta for j in range(1, k) for _ in (0, 1)] + [sweep] * 3
    return NurbsCurve(2, knots, np.array(pts), np.array(w))


def _insert_knot(p, t, pw, u):
    """Boehm single knot insertion on homogeneous control points ``pw``."""
    n = pw.shape[0]
    k = int(np.searchsorted(t, u, side="right")) - 1  # t[k] <= u < t[k + 1]
    s = int(np.count_nonzero(t == u))
    q = np.empty((n + 1, pw.shape[1]))
    q[: k - p + 1] = pw[: k - p + 1]
    for i in range(k - p + 1, k - s + 1):
        alpha = (u - t[i]) / (t[i + p] - t[i])
        q[i] = alpha * pw[i] + (1.0 - alpha) * pw[i - 1]
    q[k - s + 1:] = pw[k - s:]
    return np.insert(t, k + 1, u), q


def _clamp_start(p, t, pw):
    a = t[p]
    while np.count_nonzero(t == a) < p:
        t, pw = _insert_knot(p, t, pw, a)
    first = int(np.argmax(t == a))
    if first >= 1:
        t = t[first - 1:].copy()
        t[0] = a
        pw = pw[first - 1:]
    return t, pw


def clamped(curve: NurbsCurve) -> NurbsCurve:
    """The same curve on its domain with a clamped knot vector (end knots of multiplicity
    ``p + 1``); returned unchanged when already clamped."""
    p = curve.degree
    t = np.array(curve.knots, dtype=float)
    if t[0] == t[p] and t[-1] == t[-p - 1]:
        return curve
    w = np.array(curve.weights, dtype=float)
    pw = np.hstack([curve.control_points * w[:, None], w[:, None]])
    t, pw = _clamp_start(p, t, pw)
    t, pw = _clamp_start(p, -t[::-1], pw[::-1])
    t, pw = -t[::-1], pw[::-1]
    t = t + 0.0  # no negative zeros
    w = pw[:, -1]
    return NurbsCurve(p, t, pw[:, :-1] / w[:, None], w if curve.is_rational else None)


def reversed_element(e: Element) -> Element:
    """The element traversed the other way."""
    if isinstance(e, Line):
        return Line(e.end, e.start)
    if isinstance(e, Arc):
        return Arc(e.end, e.start, e.center, e.plane, not e.clockwise, e.turns)
    t = e.knots
    return NurbsCurve(e.degree, (t[0] + t[-1]) - t[::-1], e.control_points[::-1],
                      e.weights[::-1] if e.is_rational else None)


def _element_ends(e: Element):
    if isinstance(e, NurbsCurve):
        return e.control_points[0], e.control_points[-1]  # clamped
    return e.start, e.end


# ------------------------------------------------------------------------------------------
# chaining
# ------------------------------------------------------------------------------------------
def chain_paths(chains: list[list[Element]], join_tol: float = 1e-6) -> list[list[Element]]:
    """Join chains of elements whose end points lie within ``join_tol`` (see module doc)."""
    from scipy.spatial import cKDTree

    n = len(chains)
    if n == 0:
        return []
    starts = np.array([_element_ends(c[0])[0][:3] for c in chains], dtype=float)
    ends = np.array([_element_ends(c[-1])[1][:3] for c in chains], dtype=float)
    tree = cKDTree(np.vstack([starts, ends]))
    used = np.zeros(n, dtype=bool)

    def find(point):
        idx = tree.query_ball_point(point, join_tol)
        best = None
        for k in idx:
            j, at_start = k % n, k < n
            if used[j]:
                continue
            if best is None or (j, not at_start) < (best[0], not best[1]):
                best = (j, at_start)
        return best

    def closed(path):
        return np.linalg.norm(_element_ends(path[0])[0] - _element_ends(path[-1])[1]) <= join_tol

    paths = []
    for i in range(n):
        if used[i]:
            continue
        used[i] = True
        path = deque(chains[i])
        while not closed(path):
            hit = find(_element_ends(path[-1])[1])
            if hit is None:
                break
            j, at_start = hit
            used[j] = True
            path.extend(chains[j] if at_start else [reversed_element(x) for x in chains[j][::-1]])
        while not closed(path):
            hit = find(_element_ends(path[0])[0])
            if hit is None:
                break
            j, at_start = hit
            used[j] = True
            piece = chains[j] if not at_start else [reversed_element(x) for x in chains[j][::-1]]
            path.extendleft(piece[::-1])
        paths.append(list(path))
    return paths
