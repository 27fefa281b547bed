"""``nurbspost warm``: compile the numba kernels now (wiring of :mod:`nurbspost.pipeline.warm`)."""

from __future__ import annotations

import click

from ..pipeline import warm
from .options import wired


@click.command("warm")
@wired
def warm_command():
    """Compile the numba kernels now (about 15-30 s of CPU, once per installation).

    fit, verify and analyze use numba kernels for inputs of 128 KiB and more. Until they are
    compiled, inputs below 4 MiB run on the numpy code (the same bytes) and a low-priority
    background process compiles them for the next run (NURBSPOST_WARM=0 switches that off).
    Run this after installing to have the kernels from the first program on.
    """
    from ..core import jit

    if not jit.AVAILABLE:   # not a failure: fit, verify and analyze run on the numpy code
        click.echo("numba is not installed (or NURBSPOST_JIT=0): nothing to compile, the "
                   "numpy code is used", err=True)
        return
    try:
        seconds = warm.warm()
    except OSError as exc:   # the marker's directory not writable: compiled, but not marked
        raise click.ClickException(f"cannot write {warm.marker_path()}: {exc.strerror or exc}")
    click.echo(f"kernels compiled and cached in {seconds:.1f} s ({warm.marker_path()})", err=True)
