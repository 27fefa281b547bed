"""Joining the pieces of a chain: smooth joins written as one curve (a knot of multiplicity
``degree``), and the chain-wide never-bigger decision of which runs of pieces stay curves.

Part of the fitter of :mod:`.fit`."""

from __future__ import annotations


import numpy as np

from .curve import NurbsCurve
from .fit_problem import DEGREE, FitPiece


JOIN_KNOT_LIMIT = 99999.0
"""Largest knot a joined curve may reach: 9 digits with 4 decimals (Fanuc takes knots as 9-digit
numbers of the least input increment, Series 15i/150i-MA operator's manual, NURBS interpolation;
the writer's knots have 4 decimals). Runs longer than this start a new curve."""


def joinable(first: NurbsCurve | None, second: NurbsCurve | None) -> bool:
    """Whether :func:`join_curves` can make one curve of ``first`` then ``second``: both
    non-rational, same degree and axes, the second starting exactly (bit for bit, as written)
    at the first's last control point, and the joined domain within :data:`JOIN_KNOT_LIMIT`."""
    if first is None or second is None or first.degree != second.degree \
            or first.ndim != second.ndim or first.is_rational or second.is_rational:
        return False
    if not np.array_equal(first.control_points[-1], second.control_points[0]):
        return False
    a, b = first.domain
    c, d = second.domain
    return b + (d - c) <= JOIN_KNOT_LIMIT


def join_curves(first: NurbsCurve, second: NurbsCurve) -> NurbsCurve:
    """One curve that is exactly ``first`` followed by ``second`` (see :func:`joinable`).

    The second curve's knots are shifted to continue the first's domain and the join becomes
    an interior knot of multiplicity ``degree``: the basis functions of a span depend only on
    the ``degree`` knots on either side of it, which at the join are the join itself, so each
    side keeps its own basis and control points (The NURBS Book, curve splitting by knot
    insertion, read backwards). The shared point is written once: ``n1 + n2 - 1`` control
    points and one set of ``order`` closing knots instead of two, 5 fewer G06.2 blocks for
    cubics. The curve's tangent and curvature at the join are those of the two curves (a
    smooth join stays as smooth as it was fitted; a triple knot does not make it smoother).
    Fanuc accepts interior knots repeated up to the order (more is alarm PS1008, Series
    15i/150i-MA operator's manual, NURBS interpolation).

    Examples
    --------
    >>> from nurbspost.core.lsq import clamped_knots
    >>> one = NurbsCurve(3, clamped_knots([], 0.0, 2.0), [[0, 0], [1, 1], [2, 1], [3, 0]])
    >>> two = NurbsCurve(3, clamped_knots([0.5], 0.0, 1.0), [[3, 0], [4, -1], [5, 0], [6, 1], [7, 0]])
    >>> both = join_curves(one, two)
    >>> both.n_control, both.knots.tolist()
    (8, [0.0, 0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 2.5, 3.0, 3.0, 3.0, 3.0])
    >>> u = np.linspace(0.0, 1.0, 7)
    >>> bool(np.allclose(both(2.0 + u), two(u)) and np.allclose(both(2 * u), one(2 * u)))
    True
    """
    p = first.degree
    a, b = first.domain
    c, _ = second.domain
    t1 = first.knots[:first.n_control]                    # up to the join, which appears p times
    t2 = second.knots[p + 1:] - c + b                     # after the second's first p + 1 knots
    knots = np.concatenate([t1, np.full(p, b), t2])
    cp = np.vstack([first.control_points, second.control_points[1:]])
    return NurbsCurve(p, knots, cp)


def g06_2_line_cost(curve: NurbsCurve | None) -> int:
    """Blocks of a Fanuc G06.2 curve: one per control point and ``order`` knot-only ones
    (the default of :func:`fit_chain`; the writer's own count is passed by the pipeline).
    ``None``: the smallest curve (cubic, 4 control points)."""
    n, order = (DEGREE + 1, DEGREE + 1) if curve is None else (curve.n_control, curve.order)
    return n + order


def curve_runs(pieces):
    """``(first, end)`` index ranges of the runs of consecutive pieces with a curve (computed
    as it goes: the caller may make the pieces of a yielded run G01)."""
    k = 0
    while k < len(pieces):
        if pieces[k].curve is None:
            k += 1
            continue
        j = k
        while j < len(pieces) and pieces[j].curve is not None:
            j += 1
        yield k, j
        k = j


def _pay_for_runs(pieces, run_lines: int) -> list:
    """Runs of consecutive curve pieces whose savings (G01 lines less curve lines) do not
    exceed ``run_lines`` go back to G01 (see :func:`fit_chain`)."""
    out = list(pieces)
    for k, j in curve_runs(out):
        saved = sum(p.stats["lines_g01"] - p.stats["lines_curve"] for p in out[k:j])
        if saved <= run_lines:
            for i in range(k, j):
                p = out[i]
                stats = dict(p.stats, kept_g01="more lines",
                             rule=f"G01: the run of curves saves {saved} lines, its "
                                  f"{run_lines} extra lines cancel that")
                out[i] = FitPiece(p.start, p.end, None, 0.0, p.join, stats)
    return out


def _decide_runs(pieces, line_cost, run_lines: int) -> list:
    """The never-bigger decision over a whole chain when smooth joins are written as one curve
    (:func:`fit_chain` with ``join_smooth``): which fitted pieces are written as curves, and
    which consecutive ones are joined (:func:`join_curves`), for the fewest output lines.

    A piece costs its G01 lines, or as a curve its writer's count ``line_cost(curve)``, or,
    right after a curve it joins smoothly, only what joining adds (``line_cost`` of the joined
    curve less that of the first; ``n - 1`` blocks in G06.2); each run of consecutive curves
    pays ``run_lines`` once. A dynamic programme over the pieces (two states: the piece is
    G01, or a curve) finds the cheapest choice, G01 on ties; so a region too short to pay for
    a curve of its own is written as a curve when joining it to its neighbour's pays. All-G01
    is one of the choices, so the chain never grows, and every run of curves saves more than
    its ``run_lines`` (:func:`_pay_for_runs` checks it again)."""
    n = len(pieces)
    lines = [p.stats.get("lines_g01", p.end - p.start) for p in pieces]
    alone = [None if p.curve is None else int(line_cost(p.curve)) for p in pieces]
    merge = [False] * n
    extra = [0] * n
    span = 0.0
    for i, p in enumerate(pieces):
        c = p.curve
        if c is None:
            continue
        d = c.domain[1] - c.domain[0]
        if i and p.join == "smooth" and joinable(pieces[i - 1].curve, c) \
                and span + d <= JOIN_KNOT_LIMIT:
            prev = pieces[i - 1].curve
            merge[i] = True
            extra[i] = int(line_cost(join_curves(prev, c))) - alone[i - 1]
            span += d
        else:
            span = d
    inf = float("inf")
    g_cost, c_cost = [0.0] * n, [inf] * n
    g_from, c_from = [""] * n, [""] * n   # state of the previous piece
    for i in range(n):
        pg, pc = (g_cost[i - 1], c_cost[i - 1]) if i else (0.0, inf)
        g_cost[i], g_from[i] = (pg + lines[i], "g") if pg <= pc else (pc + lines[i], "c")
        if alone[i] is not None:
            start = pg + run_lines + alone[i]
            cont = pc + (extra[i] if merge[i] else alone[i])
            c_cost[i], c_from[i] = (cont, "c") if cont < start else (start, "g")
    state = "g" if g_cost[-1] <= c_cost[-1] else "c"
    states = [""] * n
    for i in range(n - 1, -1, -1):
        states[i] = state
        state = g_from[i] if state == "g" else c_from[i]
    out = []
    for i, p in enumerate(pieces):
        stats = dict(p.stats)
        if states[i] == "g":
            if p.curve is not None:
                stats["kept_g01"] = "more lines"
                stats["rule"] = (f"G01: the curve takes {alone[i]} lines for {lines[i]}"
                                 if alone[i] >= lines[i] else
                                 f"G01: the curve takes {alone[i]} lines for {lines[i]}, with "
                                 f"the {run_lines} its run adds no fewer")
            out.append(FitPiece(p.start, p.end, None, 0.0, p.join, stats))
            continue
        if merge[i] and states[i - 1] == "c":
            last = out[-1]
            joined = join_curves(last.curve, p.curve)
            k = last.stats.get("joined_regions", 1) + 1
            g01 = last.stats["lines_g01"] + lines[i]
            cost = int(line_cost(joined))
            merged = dict(last.stats, joined_regions=k, lines_g01=int(g01), lines_curve=cost,
                          cutter_points=int(p.end - last.start + 1),
                          control_points=int(joined.n_control),
                          rule=f"curve: {k} regions in one curve (smooth joins as knots of "
                               f"multiplicity {joined.degree}), {cost} lines for {g01}")
            out[-1] = FitPiece(last.start, p.end, joined, max(last.max_error, p.max_error),
                               last.join, merged)
            continue
        stats["rule"] = f"curve: {alone[i]} lines for {lines[i]}"
        stats["lines_g01"], stats["lines_curve"] = int(lines[i]), int(alone[i])
        out.append(FitPiece(p.start, p.end, p.curve, p.max_error, p.join, stats))
    return out
