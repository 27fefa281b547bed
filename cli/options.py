"""Options and helpers shared by the commands: the click options in one place, library errors
as one-line messages, ``-`` for stdin/stdout, progress on stderr only when it is a terminal.

The commands are thin wiring: they turn options into a
:class:`~nurbspost.pipeline.options.FitOptions` and call :mod:`nurbspost.pipeline`.
"""

from __future__ import annotations

import contextlib
import functools
import sys

import click

from ..core.errors import NurbspostError, OptionError
from ..pipeline.io import read_text, write_atomic, write_files

tol_option = click.option(
    "--tol", type=click.FloatRange(min=0, min_open=True), default=0.005, show_default=True,
    help="Tolerance in mm: every cutter point lies within it of the output path.")
contour_tol_option = click.option(
    "--contour-tol", type=click.FloatRange(min=0, min_open=True), default=None,
    help="Contour band in mm: every point of the output path lies within it of the input "
         "polyline. Default --tol + 0.010 (the allowance for the CAM system's own chord error).")
quiet_option = click.option("-q", "--quiet", is_flag=True, help="No progress bar or messages.")
jobs_option = click.option(
    "--jobs", type=click.IntRange(min=1), default=None,
    help="Processes used (the result is the same for any number). Default: the cores this "
    "process may run on for an input of 256 KiB or more, else 1.")
output_option = click.option(
    "-o", "--output", type=click.Path(dir_okay=False, allow_dash=True), default="-",
    show_default=True, help="Output file ('-' for stdout).")
method_option = click.option(
    "--method", type=click.Choice(["paper", "lsq"]), default="paper", show_default=True,
    help="paper: curvature-smoothing preset points + feature knots; lsq: first fitter.")
params_option = click.option(
    "--params", "parameters", type=click.Choice(["chord", "centripetal"]), default="chord",
    show_default=True, help="Parameterisation of the cutter points.")
min_radius_option = click.option(
    "--min-radius", type=click.FloatRange(min=0, min_open=True), default=None,
    help="Minimum machining radius R_c in mm (default F^2 / a_n from the feed).")
normal_accel_option = click.option(
    "--max-normal-accel", "normal_accel", type=click.FloatRange(min=0, min_open=True),
    default=1000.0, show_default=True, help="Normal acceleration limit a_n in mm/s^2 for R_c.")

angle_tol_option = click.option(
    "--angle-tol", type=click.FloatRange(min=0.0001), default=0.01, show_default=True,
    help="Rotary tolerance in degrees: every rotary axis within it at the matching point.")
five_axis_option = click.option(
    "--five-axis-nurbs", is_flag=True,
    help="Fit chains whose rotary axes move also outside G43.4/G43.5: the control is in tool "
    "centre point mode by other means (Fanuc 5-axis NURBS needs TCP).")
g93_option = click.option(
    "--g93-to-g94", is_flag=True,
    help="Write G93 chains whose implied tip feed is constant within 2 percent in G94 at that feed "
    "and fit them (G93 restored after each curve).")


def five_axis_options(command):
    """``--angle-tol``, ``--five-axis-nurbs``, ``--g93-to-g94`` (chains with rotary axes)."""
    for option in (g93_option, five_axis_option, angle_tol_option):
        command = option(command)
    return command


allow_growth_option = click.option(
    "--allow-growth", is_flag=True,
    help="Replace G01 runs by curves even where the curve takes more lines (default: a curve "
         "replaces G01 lines only when it takes fewer, so the program never grows).")


def fit_options(command):
    """The options of a :class:`~nurbspost.pipeline.options.FitOptions` (``--tol`` apart)."""
    for option in (allow_growth_option, normal_accel_option, min_radius_option, params_option,
                   method_option):
        command = option(command)
    return command


@contextlib.contextmanager
def library_errors():
    """Library errors as click errors: an :class:`OptionError` is a usage error (exit 2),
    any other :class:`NurbspostError` one line on stderr and exit 1."""
    try:
        yield
    except OptionError as exc:
        raise click.BadParameter(exc.message, param_hint=exc.option) from None
    except NurbspostError as exc:
        raise click.ClickException(str(exc)) from None


def wired(command):
    """Run ``command`` inside :func:`library_errors`."""
    @functools.wraps(command)
    def run(*args, **kwargs):
        with library_errors():
            return command(*args, **kwargs)
    return run


def read_input_text(path: str) -> str:
    """:func:`~nurbspost.pipeline.io.read_text` with its error as a click error."""
    with library_errors():
        return read_text(path)


def write_output(path: str, chunks) -> None:
    """:func:`~nurbspost.pipeline.io.write_atomic` with its error as a click error."""
    with library_errors():
        write_atomic(path, chunks)


def write_outputs(pairs) -> None:
    """:func:`~nurbspost.pipeline.io.write_files` (``(path, chunks)`` pairs, None paths
    skipped: all written or none) with its error as a click error."""
    with library_errors():
        write_files(pairs)


def progress(items, length, label: str, quiet: bool):
    """click's progress bar on stderr when it is a terminal and not ``quiet``; else the items.
    With ``items=None`` the bar is advanced by hand (``bar.update(n)``; a no-op when hidden).
    ``length`` may be a function, called only when the bar is shown."""
    if quiet or not sys.stderr.isatty():
        return contextlib.nullcontext(_Silent() if items is None else items)
    if callable(length):
        length = length()
    return _finished_at_100(click.progressbar(items, length=length, label=label, file=sys.stderr))


@contextlib.contextmanager
def _finished_at_100(bar):
    """The bar, drawn full when the work ends without an error (a fit advances it by cutter
    points, and the lines that are not fitted never do)."""
    with bar:
        yield bar
        if bar.length and bar.pos < bar.length:
            bar.update(bar.length - bar.pos)


class _Silent:
    def update(self, n):
        pass
