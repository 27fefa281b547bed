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
    blocks = [SimpleNamespace(state=state, text=t) for t in texts]
    first_run = True
    changed = False
    for i, j in curve_runs(pieces):
        writer = writer_for(fmt, tol)
        written = sum(len(line) for line in chain_lines(
            blocks, points, feed, ChainFit(tuple(pieces[i:j])), nl=nl, decimals=decimals,
            knot_decimals=knot_decimals, writer=writer))
        if first_run and writer is not None:
            written += sum(len(line) + len(nl) for line in
                           writer.context_lines(state.units) + writer.restore_lines(None))
        first_run = False
        original = sum(len(t) for p in pieces[i:j] for t in texts[p.start:p.end])
        if written >= original:
            for k in range(i, j):
                p = pieces[k]
                pieces[k] = replace(p, curve=None, max_error=0.0, stats=dict(
                    p.stats, kept_g01="more bytes",
                    rule=f"G01: the curves take {written} bytes for {original}"))
            changed = True
    return ChainFit(tuple(pieces)) if changed else fit
