"""The ``nurbspost`` command group; each subcommand lives in its own module."""

import click

from .analyze import analyze_command
from .discretize import discretize_command
from .fit import fit_command
from .plot import plot_command
from .verify import verify_command
from .warm import warm_command


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="nurbspost")
def cli():
    """Fit smooth NURBS curves to G01 chains of a G-code program."""


cli.add_command(fit_command)
cli.add_command(discretize_command)
cli.add_command(verify_command)
cli.add_command(analyze_command)
cli.add_command(plot_command)
cli.add_command(warm_command)


DEBUG_ENV = "NURBSPOST_DEBUG"
"""Set (to anything but ``""``/``0``) to let an unexpected exception out with its traceback."""

REPORT_HINT = "this is a bug in nurbspost: please report it with the input file"


def _input_position(exc: BaseException, argv) -> str:
    """Where the input was being read when ``exc`` escaped: the input named on the command
    line (the first argument after the subcommand that is an existing file, or ``-``) and,
    if a frame of the reader or the pipeline had one, the line it was at (the innermost
    ``line_no`` local of a nurbspost frame)."""
    import os

    name = None
    for arg in list(argv)[1:]:
        if arg == "-" or (not arg.startswith("-") and os.path.isfile(arg)):
            name = "<stdin>" if arg == "-" else arg
            break
    line = None
    tb = exc.__traceback__
    while tb is not None:
        frame = tb.tb_frame
        if frame.f_globals.get("__name__", "").startswith("nurbspost."):
            v = frame.f_locals.get("line_no")
            if isinstance(v, int) and not isinstance(v, bool):
                line = v
        tb = tb.tb_next
    if name is None:
        return "" if line is None else f" near line {line}"
    return f" in {name}" + ("" if line is None else f":{line}")


def internal_error_message(exc: BaseException, argv) -> str:
    """The one line an unexpected exception becomes: type, message, input position, where in
    the code, and the hint to report it."""
    text = str(exc).strip().splitlines()
    what = type(exc).__name__ + (f": {text[0][:200]}" if text else "")
    where = ""
    tb = exc.__traceback__
    while tb is not None:          # the innermost frame of nurbspost's own code
        module = tb.tb_frame.f_globals.get("__name__", "")
        if module.startswith("nurbspost."):
            where = f" at {module}:{tb.tb_lineno}"
        tb = tb.tb_next
    return (f"nurbspost: internal error{_input_position(exc, argv)}: {what}{where} - "
            f"{REPORT_HINT} (set {DEBUG_ENV}=1 for the traceback)")


def _on_terminate(signum, frame):
    raise KeyboardInterrupt


def _terminate_like_interrupt() -> None:
    """SIGTERM (a CAM hook's time-out, ``timeout``, a service stop) ends a command as Ctrl-C
    does: the temporary output files are removed on the way out and nothing is written."""
    import signal

    try:
        signal.signal(signal.SIGTERM, _on_terminate)
    except (ValueError, OSError):    # not the main thread: leave the signal alone
        pass


def main(argv=None):
    """The ``nurbspost`` console script: :data:`cli` behind a top-level guard.

    Any exception that escapes a command (a bug: every expected failure is a one-line
    ``NurbspostError``) becomes one line on stderr, :func:`internal_error_message`, and exit
    code 1, so a user never sees a traceback; the output file is never partial because
    outputs are written atomically. With :data:`DEBUG_ENV` set the exception propagates
    (tests invoking ``cli`` directly, e.g. with click's ``CliRunner``, always see it).
    """
    import os
    import sys

    args = sys.argv[1:] if argv is None else list(argv)
    _terminate_like_interrupt()
    try:
        cli.main(args=args, prog_name="nurbspost", standalone_mode=True)
    except SystemExit:
        raise
    except Exception as exc:  # noqa: BLE001 - the guard is the point
        if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
            raise
        try:
            sys.stdout.flush()
        except Exception:  # noqa: BLE001
            pass
        click.echo(internal_error_message(exc, ["nurbspost", *args]), err=True)
        sys.exit(1)
