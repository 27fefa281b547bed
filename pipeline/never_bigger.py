"""Never bigger in bytes: a run of curves stays only where its text is shorter than the G01
lines it replaces.

The fitter's never-bigger rule (:func:`nurbspost.core.fit.fit_chain`) counts lines; a curve
of few lines can still take more bytes than terse G01 lines (``x.076y.574``: 12 bytes a line,
against ~25 for a control-point block). :func:`drop_bigger_runs` writes each run of
consecutive curve pieces as :func:`nurbspost.gcode.program.chain_lines` would (its ``G90`` /
``G94`` before the run, the restated ``G01`` and the dialect's lines after it; the first run of
a chain also pays the dialect's context lines before the chain and the restored mode after it)
and turns the run back into its G01 lines when that text is not shorter than theirs.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from ..core.fit import ChainFit
from ..core.joins import curve_runs
from ..gcode.dialects import writer_for
from ..gcode.program import chain_lines


def drop_bigger_runs(points, fit: ChainFit, texts, state, feed, *, fmt: str, tol: float,
                     decimals: int, knot_decimals: int) -> ChainFit:
    """``fit`` with every run of curves whose written text is not shorter (in bytes, line ends
    included) than the chain lines ``texts`` it replaces (``texts[j]`` moves from
    ``points[j]`` to ``points[j + 1]``) made G01 again (``stats["kept_g01"] = "more bytes"``).
    ``state``: the chain's first modal state, ``feed`` its feed (mm/min)."""
    pieces = list(fit.pieces)
    if not any(p.curve is not None for p in pieces):
        return fit
    nl = "\r\n" if texts and texts[0].endswith("\r\n") else "\n"
    blocks = [SimpleNamespace(state=state)]   # chain_lines reads a run's state from its first
    first_run = True
    changed = False
    for i, j in curve_runs(pieces):
        original = sum(len(t) for p in pieces[i:j] for t in texts[p.start:p.end])
        writer = writer_for(fmt, tol)
        context = 0
        if first_run and writer is not None:
            context = sum(len(line) + len(nl) for line in
                          writer.context_lines(state.units) + writer.restore_lines(None))
        first_run = False
        if context + _written_bound(pieces[i:j], decimals, knot_decimals, feed, nl) < original:
            continue                        # surely shorter: not written out to count it
        written = context + sum(len(line) for line in chain_lines(
            blocks, points, feed, ChainFit(tuple(pieces[i:j])), nl=nl, decimals=decimals,
            knot_decimals=knot_decimals, writer=writer))
        if written >= original:
            for k in range(i, j):
                p = pieces[k]
                pieces[k] = replace(p, curve=None, max_error=0.0, stats=dict(
                    p.stats, kept_g01="more bytes",
                    rule=f"G01: the curves take {written} bytes for {original}"))
            changed = True
    return ChainFit(tuple(pieces)) if changed else fit


def _written_bound(run, decimals: int, knot_decimals: int, feed, nl: str) -> int:
    """An upper bound of the bytes any writer takes for the curves of ``run`` and the lines
    around it: per curve at most ``n_control + order + 2`` lines (G06.2's control-point and
    knot blocks; G5, G5.2 and BSPLINE take fewer), each a 16-character code and at most
    ``ndim + 4`` words no wider than the largest number the curve holds (control points,
    knots, weights, the feed, twice: G5's I J P Q are differences) at the widest decimals,
    plus six lines around the run."""
    total = 6 * (24 + len(nl))
    for p in run:
        c = p.curve
        big = 2.0 * max(float(np.abs(c.control_points).max()), float(np.abs(c.knots).max()),
                        float(np.abs(c.weights).max()), abs(float(feed or 0.0)))  # G5's offsets
        # sign, point, letter; a chain's first point may take two decimals more
        width = len(str(int(big))) + max(decimals + 2, knot_decimals, 4) + 3
        total += (c.n_control + c.order + 2) * (16 + (c.ndim + 4) * (width + 1) + len(nl))
    return total
