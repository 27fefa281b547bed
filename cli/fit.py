"""``nurbspost fit``: G01 chains in, NURBS blocks out (wiring of :mod:`nurbspost.pipeline.fit`)."""

from __future__ import annotations

import json
import os

import click

from ..gcode.reader import find_chains, read_program
from ..pipeline.fit import dxf_program, fit_path, fit_program, fitted_dxf
from ..pipeline.hooks import copy_on_failure, failure_message
from ..pipeline.options import FitOptions, program_format
from ..pipeline.report import copied_report, kept_reasons
from .options import (contour_tol_option, fit_options, five_axis_options, jobs_option,
                      output_option, progress, quiet_option, read_input_text, tol_option, wired,
                      write_outputs)


@click.command("fit")
@click.argument("input", type=click.Path(dir_okay=False, allow_dash=True))
@output_option
@tol_option
@contour_tol_option
@click.option("--format", "fmt", type=click.Choice(["g06.2", "g5", "g5.2", "bspline", "dxf"]),
              default="g06.2", show_default=True,
              help="Output: Fanuc/ISO G06.2, LinuxCNC G5 Beziers or G5.2 NURBS, Sinumerik "
              "BSPLINE, or a DXF drawing of the fitted path (SPLINEs, and LINEs/ARCs for the "
              "moves left as they were).")
@click.option("--feed", type=click.FloatRange(min=0, min_open=True), default=1000.0,
              show_default=True, help="Feed (mm/min) for programs made from a DXF input.")
@fit_options
@five_axis_options
@click.option("--report", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Write fit figures as JSON to this file.")
@click.option("--fallback-copy", is_flag=True,
              help="If the fit fails (not for usage errors), write the input unchanged, say so "
              "on stderr and in the report (status 'copied') and exit 0, so a post never loses "
              "its output.")
@jobs_option
@quiet_option
@wired
def fit_command(input, output, tol, contour_tol, fmt, feed, method, parameters, min_radius,
                normal_accel, allow_growth, angle_tol, five_axis_nurbs, g93_to_g94, report,
                fallback_copy, jobs, quiet):
    """Fit NURBS curves to the G01 chains of INPUT ('-' for stdin) within --tol mm.

    A DXF INPUT is written as it is drawn: its splines become G06.2 curves with the drawing's
    own knots, control points and weights (no refitting), lines G01, arcs G02/G03.

    Exit codes: 0 written (fitted, or the input copied unchanged with --fallback-copy),
    1 input or fit error (nothing written), 2 usage error (nothing written).
    """
    if report is not None and _same_file(report, output):
        raise click.UsageError(f"--report and -o name the same file ({report}): write the "
                               "report elsewhere")
    if input.lower().endswith(".dxf"):
        if fmt != "g06.2":
            raise click.UsageError("a DXF input can only be written as --format g06.2")
        text, summary = dxf_program(input, feed, tol)
        write_outputs([(output, [text]),
                       (report, [json.dumps(summary, indent=2, sort_keys=True) + "\n"])])
        if not quiet:
            click.echo(f"{input}: {summary['paths']} paths of {summary['elements']} elements -> "
                       f"{summary['output_lines']} lines, {summary['nurbs_curves']} curves, "
                       f"{summary['control_points']} control points as drawn, max deviation "
                       f"{1e3 * summary['max_deviation_mm']:.3f} um from the drawing", err=True)
        return
    if fallback_copy and fmt == "dxf":
        raise click.UsageError("--fallback-copy needs a G-code output, not --format dxf")
    options = FitOptions(tol=tol, method=method, parameters=parameters, min_radius=min_radius,
                         normal_accel=normal_accel, contour_tol=contour_tol,
                         format=program_format(fmt), allow_growth=allow_growth,
                         angle_tol=angle_tol, five_axis_nurbs=five_axis_nurbs,
                         g93_to_g94=g93_to_g94)
    if not fallback_copy and fmt != "dxf":        # streamed: memory bounded by the window
        total = lambda: _count_lines(input)  # noqa: E731
        with progress(None, total, "fitting", quiet) as bar:
            r = fit_path(input, output, options, report=report, on_progress=bar.update,
                         jobs=jobs)
        if not quiet:
            _summary(input, r)
        return
    source = read_input_text(input)
    try:
        program = read_program(source, input)
        total = lambda: int(sum(len(c.points) for c in find_chains(program)))  # noqa: E731
        with progress(None, total, "fitting", quiet) as bar:
            run = fit_program(program, options, on_progress=bar.update)
    except Exception as exc:
        if not (fallback_copy and copy_on_failure(exc)):
            raise
        copied = copied_report(input, source, failure_message(exc))
        write_outputs([(output, [source]),
                       (report, [json.dumps(copied, indent=2, sort_keys=True) + "\n"])])
        click.echo(f"{input}: not fitted, input copied unchanged to {output} "
                   f"(--fallback-copy): {copied['error']}", err=True)
        return
    write_outputs([(output, [fitted_dxf(run.text, program.units) if fmt == "dxf" else run.text]),
                   (report, [run.report_json()])])
    if not quiet:
        _summary(input, run.report)


def _same_file(a: str, b: str) -> bool:
    """Whether two output paths name the same file (``-``: stdout)."""
    if a == "-" or b == "-":
        return a == b
    return os.path.realpath(a) == os.path.realpath(b)


def _count_lines(path: str) -> int:
    """Lines of a file (the progress bar's length; 0 for stdin)."""
    if path == "-" or not os.path.isfile(path):     # stdin, a pipe: read once, by the fit
        return 0
    n = 0
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 22), b""):
            n += chunk.count(b"\n")
    return n


def _summary(input, r) -> None:
    kept = kept_reasons(r.get("regions") or ())
    why = ""
    if kept:
        why = "; regions kept as G01: " + ", ".join(f"{n} {reason}" for reason, n in kept[:4])
        if len(kept) > 4:
            why += f", {sum(n for _, n in kept[4:])} other"
    tools = [t.get("reason") or "" for t in r.get("tool_chains") or () if t.get("decision") == "keep"]
    if tools:
        why += f"; {len(tools)} tool chain{'s' if len(tools) > 1 else ''} kept as written"
        common = max(set(tools), key=tools.count)
        if common:
            why += f" ({tools.count(common)}: {common})"
    click.echo(f"{input}: {r['input_lines']} -> {r['output_lines']} lines, "
               f"{r['nurbs_curves']} curves, {r['control_points']} control points for "
               f"{r['points_in']} points, max deviation {1e3 * r['max_deviation_mm']:.3f} um, "
               f"path {1e3 * r['max_path_deviation_mm']:.3f} um, "
               f"{r['seconds']:.2f} s{why}", err=True)
