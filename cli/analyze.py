"""``nurbspost analyze PROGRAM``: feed figures of a program under a machine and controller
model (click wiring of :mod:`nurbspost.pipeline.analyze`, where the model is documented)."""

from __future__ import annotations

import click

from ..core.controller import CONTROLLERS
from ..core.errors import NurbspostError
from ..core.machine import Machine
from ..pipeline.analyze import (  # noqa: F401  (re-exported for plot, bench and older callers)
    EXACT_STOP_CHUNK, GAP_MM, JSON_KEYS, PROGRESS_RUNS, RATIO_KEYS, STOP_GCODES, TABLE_ROWS,
    Analysis, CuttingPath, CuttingRun, Settings, analyze_program, cutting_path,
    exact_stop_time, machine_for, ratios, run_profile, strict, table_lines, to_json)
from ..gcode.reader import read_program
from ..pipeline.pool import input_size, kernels_for
from .options import progress, quiet_option, read_input_text


def load_machine_option(path) -> Machine:
    try:
        return machine_for(path)
    except NurbspostError as exc:
        raise click.ClickException(str(exc)) from exc


def read_program_file(path):
    try:
        return read_program(read_input_text(path), path)
    except NurbspostError as exc:
        raise click.ClickException(str(exc)) from exc


machine_option = click.option(
    "--machine", "machine_file", type=click.Path(dir_okay=False, exists=False), default=None,
    help="Machine profile (TOML, see nurbspost.core.machine); default: the built-in machine "
         "(100 mm/s, 1000 mm/s^2, 10000 mm/s^3 per axis, T = 1 ms).")
analysis_tol_option = click.option(
    "--tol", type=click.FloatRange(min=0, min_open=True), default=0.005, show_default=True,
    help="Junction deviation in mm for G01 corners and non-tangent joins (use the fit tolerance).")
jerk_option = click.option(
    "--jerk", type=click.Choice(["fir", "fir-strict", "none"]), default="fir", show_default=True,
    help="Jerk handling of the scheduler (see nurbspost.core.feed).")
controller_option = click.option(
    "--controller", type=click.Choice(list(CONTROLLERS)), default=None,
    help="Controller model (nurbspost.core.controller): jerk (jerk-limited CNC, FIR corner "
         "smoothing), linuxcnc (LinuxCNC 2.9 planner), junction (grbl junction deviation); "
         "default: the machine profile's controller key, else jerk.")
ds_option = click.option(
    "--ds", type=click.FloatRange(min=0, min_open=True), default=0.01, show_default=True,
    help="Arc-length step of the scheduler's path grid, mm.")


def analyze_files(program_path, machine, settings, quiet, label="scheduling", prog=None):
    """``analyze_program`` of the file ``program_path`` (``prog``: the program, read already)."""
    if prog is None:
        prog = read_program_file(program_path)
    try:
        n = len(cutting_path(prog).runs) if not quiet else 0
        # the compiled kernels (the same figures) only where loading them pays
        with kernels_for(input_size(program_path)), \
                progress(None, n, f"{label} {prog.filename}", quiet or n < PROGRESS_RUNS) as bar:
            return analyze_program(prog, machine, settings, on_progress=bar.update)
    except NurbspostError as exc:
        raise click.ClickException(str(exc)) from exc


@click.command("analyze")
@click.argument("program", type=click.Path(dir_okay=False, allow_dash=True))
@machine_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (strict: inf/NaN -> null).")
@click.option("--compare", "fitted", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Fitted program to compare with PROGRAM (side by side, with fitted/original ratios).")
@analysis_tol_option
@controller_option
@jerk_option
@ds_option
@click.option("--no-exact-stop", is_flag=True, help="Skip the exact-stop bound (halves the work).")
@click.option("--no-rotary-limits", is_flag=True,
              help="Schedule the tool tip alone (the rotary axes' [axes.A|B|C] limits are then "
                   "only checked, not kept).")
@quiet_option
def analyze_command(program, machine_file, as_json, fitted, tol, controller, jerk, ds, no_exact_stop,
                    no_rotary_limits, quiet):
    """Cycle time and feed figures of PROGRAM under a machine model.

    Cutting runs (feed moves between rapids, M codes, dwells) are scheduled rest to rest with
    the junction-deviation model (deviation --tol) and the block-time cap; rapids are not timed.
    With --compare FITTED both programs are scheduled under the same model and limits. The
    schedule keeps to the machine's rotary-axis limits unless --no-rotary-limits.
    """
    machine = load_machine_option(machine_file)
    settings = Settings(tol=tol, ds=ds, jerk=jerk, exact_stop=not no_exact_stop,
                        controller=controller, rotary_limits=not no_rotary_limits)
    ctl = settings.controller_for(machine)
    # both programs read before the long scheduling: a bad FITTED fails at once
    prog_b = read_program_file(fitted) if fitted is not None else None
    a = analyze_files(program, machine, settings, quiet)
    if fitted is None:
        if as_json:
            click.echo(to_json(dict(a.metrics, program=program, machine=machine.name, tol_mm=tol)))
        else:
            click.echo(f"{program}: machine {machine.name}, controller {ctl}, junction deviation "
                       f"{tol:g} mm, jerk {jerk}")
            for line in table_lines([("value", a.metrics)]):
                click.echo(line)
        return
    b = analyze_files(fitted, machine, settings, quiet, prog=prog_b)
    r = ratios(a.metrics, b.metrics)
    if as_json:
        click.echo(to_json({"original": dict(a.metrics, program=program),
                            "fitted": dict(b.metrics, program=fitted), "ratio": r,
                            "machine": machine.name, "controller": ctl, "tol_mm": tol}))
        return
    click.echo(f"{program} vs {fitted}: machine {machine.name}, controller {ctl}, junction deviation {tol:g} mm, "
               f"jerk {jerk}; ratio = fitted / original")
    for line in table_lines([("original", a.metrics), ("fitted", b.metrics)], r):
        click.echo(line)
