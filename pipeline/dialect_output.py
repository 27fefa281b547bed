"""The lines a dialect writes around a chain, for the streaming engine (:mod:`.stream`).

:func:`nurbspost.gcode.program.output_lines` (the whole-program assembly) writes a dialect's
path-control context (LinuxCNC ``G64 P..``, Sinumerik ``G642``...) before the move *into*
each chain that has a curve - the last motion block between the previous chain and this one,
or the chain's first block when there is none - and the program's own path-control
statement after the chain (:meth:`~nurbspost.gcode.dialects.CurveWriter.restore_lines`).
Whether a chain has a curve is known only once it is fitted, so :class:`DialectOutput` holds
back the blocks from that last motion block on (only blocks between two chains that come
after the last move there: usually a few lines) until the chain's output is ready, and writes
the same lines in the same order as ``output_lines``.

A chain longer than one window (:data:`~nurbspost.pipeline.stream.WINDOW` blocks, which the
whole-program path fits in one piece) gets its context before the first window that has a
curve: before the move into the chain if that is its first window, else just before that
window's lines; the restore line follows its last window.
"""

from __future__ import annotations

from ..gcode.dialects import path_statement, writer_for
from ..gcode.program import _PATH_HINT, inside_curve


class DialectOutput:
    """Writes through ``write`` the blocks outside chains and the chains' output, with the
    context and restore lines of dialect ``fmt`` (see the module text); ``extra`` counts the
    lines it added."""

    def __init__(self, fmt: str, tol: float, write):
        self.fmt = fmt
        self.writer = writer_for(fmt, tol)
        self.write = write
        self.pending: list = []     # texts from the last motion block since the previous chain
        # the program's last path-control statement so far (blocks outside chains only: a
        # chain's blocks have no G words but G1, gcode.interpreter.is_fittable)
        self.stated = None
        self.restore = None         # restore lines of the chain being written (context given)
        self.extra = 0
        self.in_curve = False       # the last block was inside a multi-block curve

    def block(self, b) -> None:
        """A block outside the chains."""
        t = b.text
        if _PATH_HINT.search(t):
            self.stated = path_statement(b.words, self.fmt) or self.stated
        if b.motion is not None and not self.in_curve:
            self.flush()
            self.pending.append(t)
        elif self.pending:
            self.pending.append(t)
        else:
            self.write(t)
        self.in_curve = inside_curve(b)     # a multi-block curve's lines stay together

    def flush(self) -> None:
        for t in self.pending:
            self.write(t)
        self.pending = []

    def chain(self, lines, has_curve: bool, units: str, nl: str, first: bool,
              final: bool) -> None:
        """One window's output ``lines`` (``first``/``final``: the chain's first/last window)."""
        if has_curve and self.restore is None:
            context = self.writer.context_lines(units)
            if first:
                for line in context:
                    self.write(line + nl)
            self.restore = self.writer.restore_lines(self.stated)
            self.flush()
            if not first:
                for line in context:
                    self.write(line + nl)
            self.extra += len(context)
        else:
            self.flush()
        for line in lines:
            self.write(line)
        if final:
            for line in self.restore or ():
                self.write(line + nl)
                self.extra += 1
            self.restore = None
