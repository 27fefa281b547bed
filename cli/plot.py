"""``nurbspost plot ORIGINAL FITTED -o PREFIX``: figures of a fit (PNG).

Writes four files with deterministic names:

* ``PREFIX-path.png``: XY projection of the original cutting path (G01 cutter points marked),
  the fitted path and the control polygons of its NURBS curves; rapids dotted.
* ``PREFIX-deviation.png`` (paper Figs. 10-11): along the cutting path, the distance of samples
  of the fitted NURBS curves to the original polyline and of each original chain point to the
  fitted path, and the histogram of both.
* ``PREFIX-radius.png`` (paper Fig. 12): three-point radius at the cutter points of every G01
  chain before and after the curvature-smoothing step (``preset_points`` per segment region, as
  the fitter applies it, with ``R_c = min_radius_from_feed(F, a_n)`` and ``xi_p = tol / 2``),
  log scale, with the radius of the fitted curve at the point nearest to each cutter point.
* ``PREFIX-feed.png``: the scheduled feed along the cutting path of both programs (one panel
  each) under the same machine and controller model as ``nurbspost analyze --controller``,
  each stretch coloured by the limit that binds it (feed, curvature, jerk filter, junction,
  block time, accelerating; :data:`BINDING_GROUPS`).

The data behind the figures is measured by :mod:`nurbspost.pipeline.plot_data`; this module
draws it. matplotlib is an optional dependency (``pip install 'nurbspost[plot]'``), imported only here;
the figures are drawn with the Agg canvas (no display needed).
"""

from __future__ import annotations

import click
import numpy as np

from ..core.curve import NurbsCurve
from ..gcode.verify import feed_elements
from ..pipeline.plot_data import (BINDING_GROUPS, DEVIATION_SAMPLES,  # noqa: F401 (re-exported)
                                  MAX_PLOT_SAMPLES, _decimate, _nan_join, _rapids, _runs_of,
                                  _s_range, _window_mask, binding_group, deviations,
                                  radius_profiles)
from .analyze import (Settings, analysis_tol_option, analyze_program, controller_option, ds_option,
                      jerk_option,
                      load_machine_option, machine_option, read_program_file)


SUFFIXES = ("path", "deviation", "radius", "feed")
RADIUS_CLIP_MM = 1e5
"""Upper end of the radius figure's axis (nearly collinear points have huge radii)."""


def output_names(prefix: str) -> list[str]:
    """The four PNG file names written for ``prefix``, in the order of :data:`SUFFIXES`."""
    return [f"{prefix}-{s}.png" for s in SUFFIXES]


def _import_matplotlib():
    try:
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise click.ClickException(
            "plot needs matplotlib, which is not installed: pip install 'nurbspost[plot]'") from None
    return matplotlib, Figure, FigureCanvasAgg


def _base(name: str) -> str:
    import os

    return os.path.basename(name) or name


# ----------------------------------------------------------------------------------------------
# the four figures
# ----------------------------------------------------------------------------------------------
def figure_path(Figure, original, fitted, tol, window):
    fig = Figure(figsize=(10, 8), dpi=100)
    ax = fig.add_subplot()
    step = tol / 10
    orig_runs = _runs_of(feed_elements(original), step)
    fit_runs = _runs_of(feed_elements(fitted), step)
    rap = _rapids(original)
    if len(rap):
        ax.plot(rap[:, 0], rap[:, 1], ":", color="0.7", lw=0.8, label="rapids (original)")
    o = _nan_join(orig_runs)
    if len(o):
        ax.plot(o[:, 0], o[:, 1], "-", color="tab:blue", lw=0.8, label="original path")
    vert = [np.vstack([b.element.start[:3], b.element.end[:3]]) for b in original.blocks
            if b.motion == "G1" and b.element is not None]
    if vert:
        v = np.unique(np.vstack(vert), axis=0)
        vis = v[_window_mask(v[:, :2], window)]
        if 0 < len(vis) <= 5000:
            ax.plot(vis[:, 0], vis[:, 1], ".", color="tab:blue", ms=3, label="G01 cutter points")
    curves = [e for e in feed_elements(fitted) if isinstance(e, NurbsCurve)]
    if curves:
        cp = _nan_join([np.asarray(c.control_points, float)[:, :3] if c.control_points.shape[1] >= 3
                        else np.c_[c.control_points, np.zeros(len(c.control_points))] for c in curves])
        ax.plot(cp[:, 0], cp[:, 1], "--", color="tab:green", lw=0.7, marker="s", ms=3,
                mfc="none", label="control polygon")
    f = _nan_join(fit_runs)
    if len(f):
        ax.plot(f[:, 0], f[:, 1], "-", color="tab:red", lw=1.2, alpha=0.85, label="fitted path")
    ax.set_aspect("equal", adjustable="datalim" if window is None else "box")
    if window is not None:
        x0, y0, x1, y1 = window
        ax.set_xlim(min(x0, x1), max(x0, x1))
        ax.set_ylim(min(y0, y1), max(y0, y1))
    ax.set_xlabel("X / mm")
    ax.set_ylabel("Y / mm")
    ax.set_title(f"{_base(original.filename)} vs {_base(fitted.filename)}: {len(curves)} NURBS "
                 f"curves, {sum(c.n_control for c in curves)} control points", fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def figure_deviation(Figure, original, fitted, tol, window):
    s_f, d_f, xy_f, s_p, d_p, xy_p = deviations(original, fitted, tol)
    fig = Figure(figsize=(10, 8), dpi=100)
    ax1, ax2 = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 2]})
    um = 1e3
    if d_f.size:
        ax1.plot(*_decimate(s_f, um * d_f), "-", color="tab:red", lw=0.7,
                 label=f"fitted curve samples -> original polyline (max {um * d_f.max():.2f} um)")
    if d_p.size:
        ax1.plot(s_p, um * d_p, ".", color="tab:blue", ms=3,
                 label=f"original chain points -> fitted path (max {um * d_p.max():.2f} um)")
    ax1.axhline(um * tol, color="k", ls="--", lw=0.8, label=f"tolerance {um * tol:g} um")
    rng = _s_range(np.concatenate([s_f, s_p]), np.vstack([xy_f, xy_p]), window)
    if rng:
        ax1.set_xlim(*rng)
    ax1.set_ylim(bottom=0)
    if window is not None:
        vis = [um * d[_window_mask(xy, window)] for d, xy in ((d_f, xy_f), (d_p, xy_p)) if d.size]
        top = max([float(v.max()) for v in vis if v.size] + [um * tol])
        ax1.set_ylim(0, 1.1 * top)
    ax1.set_xlabel("arc length along the cutting path / mm")
    ax1.set_ylabel("deviation / um")
    ax1.set_title("Fitting error along the path (paper Fig. 10); curve -> polyline includes the "
                  "sagitta of the G01 chords", fontsize=10)
    ax1.grid(True, lw=0.3)
    ax1.legend(loc="upper right", fontsize=8)
    sel_f = _window_mask(xy_f, window) if d_f.size else np.zeros(0, bool)
    sel_p = _window_mask(xy_p, window) if d_p.size else np.zeros(0, bool)
    data = [um * d_f[sel_f], um * d_p[sel_p]]
    top = max([x.max() for x in data if x.size] + [um * tol])
    bins = np.linspace(0, top * 1.0001, 41)
    if data[0].size:
        w = np.full(data[0].size, 100.0 / data[0].size)
        ax2.hist(data[0], bins=bins, weights=w, color="tab:red", alpha=0.6,
                 label=f"fitted curve samples ({data[0].size})")
    if data[1].size:
        w = np.full(data[1].size, 100.0 / data[1].size)
        ax2.hist(data[1], bins=bins, weights=w, color="tab:blue", alpha=0.6,
                 label=f"original chain points ({data[1].size})")
    ax2.axvline(um * tol, color="k", ls="--", lw=0.8)
    ax2.set_xlabel("deviation / um")
    ax2.set_ylabel("share / %")
    ax2.set_title("Distribution of the fitting error (paper Fig. 11)")
    ax2.grid(True, lw=0.3)
    ax2.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def figure_radius(Figure, original, fitted, tol, normal_accel, window):
    prof = radius_profiles(original, fitted, tol, normal_accel)
    fig = Figure(figsize=(10, 6), dpi=100)
    ax = fig.add_subplot()

    def joined(col):
        xs, ys = [], []
        for p in prof:
            sel = _window_mask(p[5], window)
            x = p[0].astype(float)
            y = np.where(np.isfinite(p[col]), p[col], np.nan)
            xs += [np.where(sel, x, np.nan), [np.nan]]
            ys += [np.where(sel, y, np.nan), [np.nan]]
        return (np.concatenate(xs), np.concatenate(ys)) if xs else (np.zeros(0), np.zeros(0))

    moved = sum(int(np.sum(p[1] != p[2])) for p in prof)
    if prof:
        x, y = joined(1)
        ax.plot(x, y, "-", color="tab:blue", lw=1.0, marker=".", ms=3,
                label="three-point radius, original cutter points")
        x, y = joined(2)
        ax.plot(x, y, "--", color="tab:orange", lw=1.0,
                label=f"after curvature smoothing (preset points, xi_p = tol/2; {moved} radii changed)")
        x, y = joined(3)
        if np.any(np.isfinite(y)):
            ax.plot(x, y, "-", color="tab:red", lw=0.6, alpha=0.6,
                    label="fitted NURBS radius at the nearest point")
        xr, yr = [], []
        for p in prof:
            xr += [[p[0][0], p[0][-1]], [np.nan]]
            yr += [[p[4], p[4]], [np.nan]]
        ax.plot(np.concatenate(xr), np.concatenate(yr), ":", color="k", lw=1.0,
                label="R_c = (F/60)^2 / a_n")
    ax.set_yscale("log")
    top = max([float(np.max(p[c][np.isfinite(p[c])], initial=0.0)) for p in prof for c in (1, 2)]
              + [0.0])
    if top > RADIUS_CLIP_MM:  # nearly collinear points: radii of 1e14 mm would flatten the rest
        ax.set_ylim(top=RADIUS_CLIP_MM)
        ax.text(0.01, 0.99, f"radii above {RADIUS_CLIP_MM:g} mm clipped", transform=ax.transAxes,
                va="top", fontsize=8)
    if window is not None and prof:
        xw = np.concatenate([p[0][_window_mask(p[5], window)] for p in prof])
        if xw.size:
            ax.set_xlim(xw.min() - 1, xw.max() + 1)
    ax.set_xlabel("cutter point (chains in program order)")
    ax.set_ylabel("radius of curvature / mm")
    ax.set_title(f"Curvature smoothing pre-adjustment (paper Fig. 12), a_n = {normal_accel:g} mm/s^2")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def figure_feed(Figure, a_orig, a_fit, machine, tol, window, controller="jerk"):
    """Feed along the path of both programs (one panel each), each stretch coloured by the
    limit that binds it (:data:`BINDING_GROUPS`)."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(11, 7), dpi=100)
    axes = fig.subplots(2, 1, sharex=True)
    rng = None
    fmax = 0.0
    for ax, a, name in zip(axes, (a_orig, a_fit), ("original", "fitted")):
        s, v, _, b = a.feed_along_path(with_binding=True)
        m = a.metrics
        ax.set_title(f"{name}: {_base(a.filename)} (cycle {m['cycle_time_s']:.3f} s, "
                     f"CV {m['feed_cv']:.3f}, within limits: "
                     f"{'yes' if m.get('within_limits') else 'no'})", fontsize=9)
        if s.size < 2:
            continue
        step = max(1, s.size // MAX_PLOT_SAMPLES)
        s, f, g = s[::step], 60.0 * v[::step], binding_group(b[::step])
        seg = np.stack([np.c_[s[:-1], f[:-1]], np.c_[s[1:], f[1:]]], axis=1)
        ok = np.isfinite(seg).all(axis=(1, 2)) & (g[:-1] >= 0)
        colors = [BINDING_GROUPS[k][1] for k in g[:-1][ok]]
        ax.add_collection(LineCollection(seg[ok], colors=colors, linewidths=1.2))
        fmax = max(fmax, float(np.nanmax(f)))
        if a.profiles:
            prog = np.concatenate([p.programmed for p in a.profiles]) * 60
            ax.axhline(float(prog.max()), color="0.5", ls=":", lw=0.8)
            fmax = max(fmax, float(prog.max()))
        if rng is None and window is not None and a.profiles:
            xy = np.vstack([p.points[:, :2] for p in a.profiles])
            ss = np.concatenate([p.s - p.s[0] + off for p, off in zip(a.profiles, a.offsets)])
            rng = _s_range(ss, xy, window)
        ax.set_xlim(float(np.nanmin(s)), float(np.nanmax(s)))
        ax.set_ylabel("feed / (mm/min)")
        ax.grid(True, lw=0.3)
    for ax in axes:
        ax.set_ylim(0, 1.25 * fmax if fmax > 0 else 1.0)
        if rng:
            ax.set_xlim(*rng)
    axes[-1].set_xlabel("arc length along the cutting path / mm")
    handles = [Line2D([], [], color=c, lw=2, label=lab) for lab, c, _ in BINDING_GROUPS]
    handles.append(Line2D([], [], color="0.5", ls=":", label="programmed F (max)"))
    axes[0].legend(handles=handles, loc="upper right", fontsize=7, ncol=3, framealpha=0.9)
    fig.suptitle(f"Scheduled feed, machine {machine.name}, controller {controller}, "
                 f"junction deviation {tol:g} mm", fontsize=10)
    fig.tight_layout()
    return fig


def _save(fig, FigureCanvasAgg, path):
    FigureCanvasAgg(fig)
    try:
        fig.savefig(path, format="png", metadata={"Software": None})
    except OSError as exc:
        raise click.ClickException(f"{path}: cannot write: {exc.strerror or exc}") from None


@click.command("plot")
@click.argument("original", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("fitted", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("-o", "--output", "prefix", required=True,
              help="Prefix of the PNG files: PREFIX-path.png, -deviation.png, -radius.png, -feed.png.")
@click.option("--window", nargs=4, type=float, default=None, metavar="X0 Y0 X1 Y1",
              help="Zoom: the XY rectangle to show (path) and the stretch of path inside it (others).")
@machine_option
@analysis_tol_option
@click.option("--normal-accel", type=click.FloatRange(min=0, min_open=True), default=1000.0,
              show_default=True, help="a_n in mm/s^2 for R_c = (F/60)^2 / a_n in the radius figure.")
@controller_option
@jerk_option
@ds_option
def plot_command(original, fitted, prefix, window, machine_file, tol, normal_accel, controller,
                 jerk, ds):
    """Figures of FITTED against ORIGINAL: path, deviation, radius, feed (PNG files)."""
    _, Figure, FigureCanvasAgg = _import_matplotlib()
    machine = load_machine_option(machine_file)
    prog_a = read_program_file(original)
    prog_b = read_program_file(fitted)
    settings = Settings(tol=tol, ds=ds, jerk=jerk, exact_stop=False, controller=controller)
    from ..gcode.errors import InputError

    try:
        a_orig = analyze_program(prog_a, machine, settings, keep_profiles=True)
        a_fit = analyze_program(prog_b, machine, settings, keep_profiles=True)
    except InputError as exc:
        raise click.ClickException(str(exc)) from exc
    names = output_names(prefix)
    figs = (
        lambda: figure_path(Figure, prog_a, prog_b, tol, window),
        lambda: figure_deviation(Figure, prog_a, prog_b, tol, window),
        lambda: figure_radius(Figure, prog_a, prog_b, tol, normal_accel, window),
        lambda: figure_feed(Figure, a_orig, a_fit, machine, tol, window,
                            settings.controller_for(machine)),
    )
    for name, make in zip(names, figs):
        _save(make(), FigureCanvasAgg, name)
        click.echo(name)
