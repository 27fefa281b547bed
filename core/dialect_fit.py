"""Making a chain's fitted pieces writable in an output dialect (after :func:`fit_chain`).

``fit_chain`` fits cubic B-splines on its own knots, measured on the curve as the dialect's
writer rounds it (the quantizer: :class:`nurbspost.core.bezier.BezierQuantizer` for LinuxCNC,
the plain :class:`nurbspost.core.fit.Quantizer` otherwise). :func:`plan_chain` then decides,
piece by piece, what is written, and records it in ``stats["write_as"]``:

``g06.2``
    every curve as fitted.
``g5`` (LinuxCNC cubic Bezier)
    a piece whose points move in Z, or a chain outside the XY plane, stays G01 (LinuxCNC 2.9
    rejects G5 with a Z word or outside G17); so does a rational or non-cubic curve (the
    fitter makes none: its pieces are non-rational cubics, exact as Beziers). The others are checked on the path LinuxCNC
    executes (16 biarcs per Bezier, :mod:`nurbspost.core.lcnc`): a failed biarc or a cutter
    point farther than ``tol`` from it keeps the piece as G01.
``g5.2`` (LinuxCNC NURBS on its own uniform knots)
    the XY rules of ``g5``; the piece is refitted on uniform knots
    (:func:`nurbspost.core.uniform.uniform_refit`, same tolerance and bow rule, checked on the
    executed biarcs); when that fails the piece is written as ``g5`` (checked as above).
``bspline`` (Sinumerik)
    every curve as fitted, unless :func:`bspline_writable` says no (then G01).

A piece made G01 here has ``curve`` None and ``stats["kept_g01"] = "<format>: reason"``;
``stats["dialect_fallback"]`` says ``"g01"`` or ``"g5"``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .fit import ChainFit, Quantizer
from .lcnc import executed_path
from .uniform import uniform_refit

__all__ = ["FORMATS", "plan_chain", "dialect_counts", "g5_executed_paths", "bspline_writable", "BSPLINE_MAX_WEIGHT"]

FORMATS = ("g06.2", "g5", "g5.2", "bspline")
BSPLINE_MAX_WEIGHT = 3.0
"""Largest Sinumerik point weight ``PW``."""


def bspline_writable(curve) -> str | None:
    """None when a Sinumerik ``BSPLINE`` can express ``curve``, else why not: degree 1..3
    (``SD``), clamped knots without repeated interior knots (``PL > 0``), weights relative to
    the first (the current point, weight 1) within ``PW``'s range ``(0, 3]``."""
    if curve.degree not in (1, 2, 3):
        return f"degree {curve.degree} (SD is 1..3)"
    w = np.asarray(curve.weights) / curve.weights[0]
    if np.any(w > BSPLINE_MAX_WEIGHT):
        return f"weight {w.max():g} > {BSPLINE_MAX_WEIGHT:g} (PW range)"
    t = np.asarray(curve.knots)
    p = curve.degree
    if not (np.all(t[:p + 1] == t[0]) and np.all(t[-p - 1:] == t[-1])):
        return "unclamped knots"
    if np.any(np.diff(t[p:curve.n_control + 1]) <= 0):
        return "repeated interior knot (PL must be > 0)"
    return None


def g5_executed_paths(curve, unit_mm: float = 1.0):
    """The executed path of each G5 block of a (rounded, piecewise Bezier) cubic curve."""
    from .bezier import bezier_segments

    seg = bezier_segments(curve)
    z = float(curve.control_points[0, 2]) if curve.ndim > 2 else 0.0
    return [executed_path(s, np.ones(4), 4, z, unit_mm) for s in seg]


def _g5_check(points, curve, tol, unit_mm, contour_tol):
    paths = g5_executed_paths(curve, unit_mm)
    if any(p.failed for p in paths):
        return "LinuxCNC biarc step fails"
    from .distance import Segments, path_polylines, points_to_polylines, polyline_deviation

    polys = path_polylines(paths, 1e-5)
    d = points_to_polylines(points, polys)
    if d.max(initial=0.0) > tol:
        return f"LinuxCNC executes it {1e3 * d.max():.3f} um away"
    if np.isfinite(contour_tol):
        band = polyline_deviation(polys, Segments([points]))
        if band > contour_tol:
            return f"LinuxCNC's path leaves the contour band ({1e3 * band:.3f} um)"
    return None


def _xy_problem(points, xy_plane):
    if not xy_plane:
        return "not in the XY plane (G17)"
    if np.ptp(points[:, 2]) != 0:
        return "Z motion (G5/G5.2 are XY only)"
    return None


def plan_chain(points, fit: ChainFit, fmt: str, tol: float, quantizer: Quantizer, *,
               xy_plane: bool = True, sagitta_cap: float | None = None,
               contour_tol: float = np.inf, line_cost=None,
               run_lines: int = 0) -> ChainFit:
    """The pieces of ``fit`` (for the chain ``points``) as they will be written in ``fmt``.

    ``tol`` is the tolerance the fit worked to; ``quantizer`` the writer's rounding (its
    ``coords`` and ``unit_mm`` are used for the uniform refit); ``xy_plane``: whether the chain
    runs in G17; ``sagitta_cap``: the chord tolerance of the input (the bow rule), by default
    as :func:`fit_chain` estimates it; ``contour_tol``: the band the LinuxCNC paths must stay
    in (the fit's own, see :func:`fit_chain`); ``line_cost(kind, curve)``: the writer's line
    count of ``curve`` written as ``kind`` (``"g5"``, ``"g5.2"``), ``run_lines``: the lines
    :func:`fit_chain` charged each run of curves. ``fit_chain`` charged a ``g5.2`` piece its
    G5 lines, but a G5.2 curve takes a block per control point (three more than the G5 blocks
    of the same knots), so never bigger holds only if a uniform refit is written as G5.2 where
    it takes no more lines than the piece as G5, or fewer than the piece's G01 lines less
    ``run_lines`` (it then pays for its run on its own); otherwise the piece is written as G5.
    Without ``line_cost`` (``--allow-growth``) every uniform refit that holds is G5.2.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    pts = np.asarray(points, dtype=float)
    if fmt == "g06.2":
        return fit
    if sagitta_cap is None:
        from .segment import estimate_chord_tolerance

        sagitta_cap = max(tol, estimate_chord_tolerance(pts) if len(pts) >= 3 else 0.0)
    pieces = list(fit.pieces)
    out = []
    for i, piece in enumerate(pieces):
        if piece.curve is None:
            out.append(piece)
            continue
        p = pts[piece.start:piece.end + 1]
        stats = dict(piece.stats)

        def g01(reason):
            stats.update(kept_g01=f"{fmt}: {reason}", dialect_fallback="g01")
            return replace(piece, curve=None, max_error=0.0, stats=stats)

        if fmt == "bspline":
            why = bspline_writable(piece.curve)
            if why:
                out.append(g01(why))
            else:
                stats["write_as"] = "bspline"
                out.append(replace(piece, stats=stats))
            continue
        why = _xy_problem(p, xy_plane)
        if why is None and (piece.curve.is_rational or piece.curve.degree != 3):
            why = "not a non-rational cubic (no Bezier form for G5)"
        if why:
            out.append(g01(why))
            continue
        if fmt == "g5.2":
            prev_ok = i > 0 and out[-1].curve is not None and piece.join == "smooth"
            nxt = pieces[i + 1] if i + 1 < len(pieces) else None
            next_ok = nxt is not None and nxt.curve is not None and nxt.join == "smooth"
            uf = uniform_refit(p, tol, quantizer=quantizer, original=piece.curve,
                               start_tangent=prev_ok, end_tangent=next_ok,
                               sagitta_cap=sagitta_cap, contour_tol=contour_tol)
            if uf is not None and line_cost is not None:
                lines = line_cost("g5.2", uf.curve)
                if lines > line_cost("g5", piece.curve) and \
                        lines + run_lines >= piece.end - piece.start:
                    stats["g5_2_longer"] = f"G5.2 takes {lines} lines, not fewer than its G01"
                    uf = None
            if uf is not None:
                stats.update(write_as="g5.2", uniform_spans=uf.spans,
                             uniform_trials=uf.trials, control_points=int(uf.curve.n_control),
                             max_error_um=round(1e3 * uf.max_error, 3))
                out.append(replace(piece, curve=uf.curve, max_error=uf.max_error, stats=stats))
                continue
            stats["dialect_fallback"] = "g5"
        why = _g5_check(p, piece.curve, tol, quantizer.unit_mm, contour_tol)
        if why:
            out.append(g01(why))
            continue
        stats["write_as"] = "g5"
        out.append(replace(piece, stats=stats))
    return ChainFit(tuple(out))


def dialect_counts(chain_fits, fmt: str) -> dict:
    """Report figures of a planned program: pieces written per code, and the fallbacks
    (``fallback_g01``: fitted pieces the dialect could not write, kept as G01 lines;
    ``fallback_g5``: ``g5.2`` pieces written as G5 because no uniform refit held)."""
    written: dict = {}
    g01 = g5 = 0
    for fit in chain_fits:
        for p in fit.pieces:
            fb = p.stats.get("dialect_fallback")
            if p.curve is not None:
                kind = p.stats.get("write_as", fmt)
                written[kind] = written.get(kind, 0) + 1
                g5 += fb == "g5"
            else:
                g01 += fb == "g01"
    return {"format": fmt, "written": written, "fallback_g01": g01, "fallback_g5": g5}
