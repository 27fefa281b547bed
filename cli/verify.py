"""``nurbspost verify ORIGINAL FITTED``: independent check of a fitted program
(wiring of :mod:`nurbspost.pipeline.verify`)."""

from __future__ import annotations

import json

import click

from ..pipeline.verify import failure_message, verify_files
from .options import angle_tol_option, contour_tol_option, jobs_option, tol_option, wired


def print_verification(v, as_json: bool) -> None:
    if as_json:
        click.echo(json.dumps(v.as_dict(), indent=2, sort_keys=True))
        return
    click.echo(f"cutting points checked       {v.points_checked}")
    click.echo(f"max point -> fitted path     {1e3 * v.max_point_deviation_mm:.3f} um "
               f"(tolerance {1e3 * v.tol_mm:.3f} um)")
    click.echo(f"max fitted path -> polyline  {1e3 * v.max_path_deviation_mm:.3f} um "
               f"(contour band {1e3 * v.contour_tol_mm:.3f} um)")
    click.echo(f"max rotary deviation         {v.max_angle_deviation_deg:.5f} deg "
               f"(tolerance {v.angle_tol_deg:g} deg)")
    click.echo(f"NURBS curves in fitted       {v.nurbs_curves}")
    click.echo(f"non-motion lines missing     {len(v.missing_lines)}"
               + (f" (first at line {v.missing_lines[0]})" if v.missing_lines else ""))
    if v.feeds is None:
        click.echo("feeds and rapids             not compared")
    else:
        click.echo(f"feed / rapid mismatches      {v.feeds['mismatches']} "
                   f"({v.feeds['checked']} cutting points compared)")
        for m in v.feeds["first"]:
            if m["kind"] == "uncut":
                click.echo(f"  fitted line {m['fitted_line']}: a rapid (no feed move) just before "
                           f"it where original line {m['original_line']} cuts at "
                           f"{_feed(m['original_feed'])}")
            elif m["kind"] == "rapid":
                click.echo(f"  fitted line {m['fitted_line']}: cuts across a rapid of the "
                           f"original (before its line {m['original_line']})")
            else:
                click.echo(f"  fitted line {m['fitted_line']}: feed {_feed(m['fitted_feed'])}, "
                           f"original line {m['original_line']}: {_feed(m['original_feed'])}")
    click.echo("OK" if v.ok else "FAILED")


def _feed(f) -> str:
    if f is None:
        return "unknown"
    return f"F{-f:g} mm/rev" if f < 0 else f"F{f:g} mm/min"


@click.command("verify")
@click.argument("original", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("fitted", type=click.Path(dir_okay=False, allow_dash=True))
@tol_option
@contour_tol_option
@angle_tol_option
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@jobs_option
@wired
def verify_command(original, fitted, tol, contour_tol, angle_tol, as_json, jobs):
    """Check FITTED against ORIGINAL: every cutting point within --tol of the fitted path,
    every point of the fitted path within --contour-tol of the original polyline (default
    --tol + 0.010), every rotary axis within --angle-tol degrees at the matched points, every non-motion line
    kept in order, every stretch of the fitted path at the feed of the original moves it
    covers and no cut across a rapid of the original. Exit 1 when not."""
    v = verify_files(original, fitted, tol, contour_tol, angle_tol=angle_tol, jobs=jobs)
    print_verification(v, as_json)
    if not v.ok:
        raise click.ClickException(failure_message(v, original, fitted))
