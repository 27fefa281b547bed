"""The hook API for CAM post-processors: :func:`fit_text` and :func:`fit_file`.

A post-processor written in Python calls these instead of running the command; they give the
same bytes, the same report and the same errors as ``nurbspost fit``:

- the output has passed the independent self-check (every cutter point within ``tol`` of the
  output path, every non-motion line kept byte for byte, in order), or nothing is returned;
- errors are :mod:`nurbspost.core.errors` exceptions whose ``str()`` is the CLI's one-line
  message: :class:`~nurbspost.core.errors.InputError` (``file:line: message``),
  :class:`~nurbspost.core.errors.FitCheckError`, :class:`~nurbspost.core.errors.OutputError`
  (the command's exit code 1) and :class:`~nurbspost.core.errors.OptionError` (exit code 2);
- the report is the ``--report`` JSON object as a dict, versioned by its ``schema`` field
  (:mod:`nurbspost.pipeline.report` lists the keys a hook may rely on).

Example (a quarter circle of 3-decimal G01 moves becomes one NURBS curve)::

    >>> import math
    >>> from nurbspost.pipeline.hooks import fit_text
    >>> moves = [f"X{40 * math.cos(t / 100):.3f} Y{40 * math.sin(t / 100):.3f}"
    ...          for t in range(0, 158)]
    >>> program = "\\n".join(["G21 G90 G17 G94", "G00 " + moves[0] + " Z0.",
    ...                       "G01 " + moves[1] + " F1200."] + moves[2:] + ["M30", ""])
    >>> text, report = fit_text(program, tol=0.005, name="arc.nc")
    >>> report["schema"], report["status"], report["nurbs_curves"]
    ('1.3.0', 'fitted', 1)
    >>> report["input_lines"], report["output_lines"] < 20, report["max_deviation_mm"] <= 0.005
    (160, True, True)
    >>> text.splitlines()[2].startswith("G06.2 P")
    True

``--fallback-copy`` (``fallback_copy=True`` here): when the fit of a G-code input fails for any
reason but a usage error, the output is the input, unchanged, and the report says so
(``status == "copied"``, ``error`` the message); the command says so on stderr and exits with
code 0 (the output is written: many CAM systems treat any other code as a failed post), so a
post never loses its output.
"""

from __future__ import annotations

import dataclasses

from ..core.errors import NurbspostError, OptionError
from ..gcode.reader import read_program
from .fit import dxf_program, fit_program, fitted_dxf
from .io import read_text, write_files
from .options import OUTPUT_FORMATS, FitOptions, program_format
from .report import copied_report

FORMATS = OUTPUT_FORMATS
"""Output formats of :func:`fit_text` (those of ``nurbspost fit --format``)."""

EXIT_WRITTEN, EXIT_ERROR, EXIT_USAGE = 0, 1, 2
"""Exit codes of ``nurbspost fit``: output written (fitted, or with ``--fallback-copy`` the input
copied unchanged: the report's ``status`` tells which); input or fit error, nothing written;
usage error, nothing written."""


def fit_options(tol: float = 0.005, contour_tol: float | None = None, **options) -> FitOptions:
    """The :class:`FitOptions` of keyword arguments named like its fields (``method``,
    ``parameters``, ``min_radius``, ``normal_accel``, ...). ``contour_tol`` is passed on when
    given. An invalid value raises :class:`OptionError` (as the command's usage error); a name
    that is no field raises :class:`TypeError`."""
    fields = {f.name for f in dataclasses.fields(FitOptions)}
    if contour_tol is not None:
        if "contour_tol" not in fields:
            raise OptionError("--contour-tol", "is not supported by this version")
        options["contour_tol"] = contour_tol
    unknown = sorted(set(options) - fields)
    if unknown:
        raise TypeError(f"unknown fit option(s): {', '.join(unknown)}")
    return FitOptions(tol=tol, **options)


def fit_text(text: str, *, tol: float = 0.005, contour_tol: float | None = None,
             format: str = "g06.2", name: str = "<text>", on_progress=None,
             **options) -> tuple[str, dict]:
    """Fit the G01 chains of the G-code program ``text`` within ``tol`` mm.

    Parameters
    ----------
    text : str
        The whole program, newlines kept (read files with
        :func:`nurbspost.pipeline.io.read_text` to keep any byte).
    tol, contour_tol : float
        ``--tol`` and ``--contour-tol`` in mm.
    format : {"g06.2", "g5", "g5.2", "bspline", "dxf"}
        ``--format``: the fitted program in a dialect, or a DXF drawing of its path.
    name : str
        The input's name in messages and in the report (``input``).
    on_progress : callable, optional
        Called with the number of cutter points of each fitted piece.
    **options
        The other fields of :class:`~nurbspost.pipeline.options.FitOptions` (``method``,
        ``parameters``, ``min_radius``, ``normal_accel``, ``max_shift``).

    Returns
    -------
    (str, dict)
        The output text (the same bytes ``nurbspost fit`` writes) and the report (the
        ``--report`` JSON as a dict).

    Raises
    ------
    InputError, FitCheckError
        The command's exit code 1; nothing is returned.
    OptionError
        An invalid option (the command's exit code 2).
    """
    opts = fit_options(tol, contour_tol, format=program_format(format), **options)
    program = read_program(text, name)
    run = fit_program(program, opts, on_progress=on_progress)
    out = fitted_dxf(run.text, program.units) if format == "dxf" else run.text
    return out, run.report


def fit_file(input: str, output: str = "-", *, report: str | None = None,
             fallback_copy: bool = False, tol: float = 0.005, contour_tol: float | None = None,
             format: str = "g06.2", feed: float = 1000.0, on_progress=None,
             **options) -> dict:
    """``nurbspost fit INPUT -o OUTPUT [--report REPORT] [--fallback-copy] ...`` as a call.

    ``input`` / ``output`` are paths, ``-`` for stdin / stdout. The output (and the report)
    are written atomically: on an error no file is left behind. A DXF ``input`` is written as
    drawn (G06.2 only; ``feed`` in mm/min is that command's ``--feed``). The other parameters are those of :func:`fit_text`.

    With ``fallback_copy`` a fit that fails for any reason but an invalid option writes the
    input unchanged instead, and the returned report has ``status == "copied"`` and the
    message as ``error`` (see :func:`copy_on_failure`). An input that cannot be read or an
    output that cannot be written still raises.

    Returns
    -------
    dict
        The report (also written to ``report`` when given).
    """
    import json

    if input.lower().endswith(".dxf"):
        if format != "g06.2":
            raise OptionError("--format", "a DXF input can only be written as --format g06.2")
        fit_options(tol, contour_tol, **options)  # the same checks of the options
        text, summary = dxf_program(input, feed, tol)
        write_files([(output, [text]),
                     (report, [json.dumps(summary, indent=2, sort_keys=True) + "\n"])])
        return summary
    if fallback_copy and format == "dxf":
        raise OptionError("--fallback-copy", "needs a G-code output, not --format dxf")
    source = read_text(input)
    try:
        out, rep = fit_text(source, tol=tol, contour_tol=contour_tol, format=format,
                            name=input, on_progress=on_progress, **options)
    except Exception as exc:
        if not (fallback_copy and copy_on_failure(exc)):
            raise
        out, rep = source, copied_report(input, source, failure_message(exc))
    write_files([(output, [out]), (report, [json.dumps(rep, indent=2, sort_keys=True) + "\n"])])
    return rep


def copy_on_failure(exc: BaseException) -> bool:
    """Whether ``--fallback-copy`` copies the input after ``exc``: for any error of the input
    or the fit, including unexpected ones (``Exception``), but not for an invalid option
    (a usage error the user must see) nor for an interrupt."""
    return isinstance(exc, Exception) and not isinstance(exc, OptionError)


def failure_message(exc: BaseException) -> str:
    """The one-line message of a failed fit: the library's own, or ``internal error: ...``."""
    if isinstance(exc, NurbspostError):
        return str(exc)
    return f"internal error: {type(exc).__name__}: {exc}".splitlines()[0]
