"""G-code reader: the public entry points and what a read program means.

The reader is split the grbl/LinuxCNC way, one idea per module:

=====================  ========================================================================
:mod:`.tokens`         tokenizer (fast and careful), :class:`Word`
:mod:`.modal`          G-code tables (modal groups, cycles, transforms) and constants
:mod:`.model`          :class:`ModalState`, :class:`Block`, :class:`Chain`, :class:`Program`
:mod:`.interpreter`    the incremental interpreter (a generator of blocks), its shared rules and
                       the seams for other dialects (``MOTION_READERS``, ``LINE_READERS``)
:mod:`.nurbs_read`     G06.2 read-back (``CURVE_READERS``: multi-block curves)
:mod:`.elements`       fast Line/Arc constructors
:mod:`.chains`         fittable chains: :func:`find_chains` (whole program), :func:`stream_items`
                       (as the blocks stream by)
this module            :func:`read_program`, :func:`read_file`, :func:`read_blocks`,
                       :func:`file_lines`
=====================  ========================================================================

Every line is one :class:`Block`; it is tokenized with one compiled regular expression, read
into a *copy* of the modal state, checked, and only then committed. Every problem raises
:class:`~nurbspost.core.errors.InputError` (``file:line: message``).

Text and round trip
    Lines are split on ``\\n`` only (on ``\\r`` in a file without any ``\\n``); ``Block.text``
    is the original line *including* its terminator (``\\n``, ``\\r\\n`` or nothing on an
    unterminated last line), so
    ``"".join(b.text for b in program.blocks) == text`` always. :func:`read_file` decodes UTF-8
    with ``errors="surrogateescape"`` and ``newline=""``, so encoding the joined text the same
    way gives back the input bytes exactly.

Words
    ``Word.letter`` is upper case, ``Word.text`` is the number *as written* without the letter
    (``"01"`` for ``G01``, ``".5"`` for ``Z.5``), ``Word.value`` its float value. Spaces between
    a letter and its number are allowed (``F 318``). G and M codes are canonicalised without
    leading zeros (``G01`` -> ``"G1"``, ``G06.2`` -> ``"G6.2"``, ``M03`` -> ``"M3"``).

Units and frames
    All positions are mm (rotary axes A B C in degrees), absolute, in the *current program
    coordinate frame*: the frame the program's own coordinates are written in. Feeds are mm/min
    under G94 (mm/rev under G95), converted from inch under G20; under G93 the F value is kept
    as written (1/min). Positions are read-only arrays of shape (6,), X Y Z A B C.
    The program starts at the origin (all zeros) with the defaults of :class:`ModalState`.

    A coordinate that cannot be known from the text is NaN ("unknown"): after G28/G30 (homed
    axes), G53 moves (machine coordinates), G10 L2 on the active system, a change of work
    coordinate system G54..G59.3, a change of tool length compensation (Z), probing G38.x,
    threading/spline/unknown motion codes, G16/G15 polar or G7/G8 diameter switches, and axis
    letters used as parameters of an M code that opens its block (``M201 X2500``: printer
    firmware limits; a CNC control would move). Moves that start or end at an unknown XYZ have
    ``element`` None and are never fittable; the coordinates become known again as soon as
    absolute moves give them. Moves under cutter compensation (G41/G42) or a coordinate
    transform (G16, G51, G51.1, G68, G7) are never fittable; transforms also give no elements.

G92 / G52
    ``G92 X..`` is a coordinate-system shift: the current point *gets* the given coordinates,
    so the position jumps to them and every later block is read in the shifted frame, exactly as
    the controller reads it (and as a writer has to write it). The offset is remembered, so
    G92.1/G92.2 (cancel) and G92.3 (restore) move the frame back consistently. ``G92 E0`` (3-D
    printers) only touches E, which is not tracked. G52 (local system) is handled alike.

Motion
    G0/G1 give :class:`~nurbspost.core.path.Line` elements, G2/G3
    :class:`~nurbspost.core.path.Arc` (IJK incremental under G91.1, absolute under G90.1, or R
    with R < 0 for the large arc, P for turns, full circles with IJK when the end equals the
    start, helical moves). Canned cycles
    G73/G74/G76/G81..G89 are passed through: their in-plane end point and the retract level
    (G98/G99 with R) are tracked in G90, everything else is made unknown; ``Block.motion`` is
    then the cycle code (e.g. ``"G81"``) and ``element`` None. G80 cancels the cycle and, as on
    Fanuc, the previous G0..G3 mode is active again. Other motion codes (G33, G38.x, G5.x) and
    unknown G codes with axis words also set ``Block.motion`` to their code and make the
    mentioned axes unknown.

G06.2 (Fanuc NURBS)
    ``G06.2 [P<order>] K X Y Z [R] [F]`` then one ``K X Y Z [R]`` block per control point, then
    ``order`` blocks with K only; omitted coordinates repeat the previous control point (the
    current position for the first). All blocks of the curve have motion ``"G6.2"``; the last
    one carries the :class:`~nurbspost.core.curve.NurbsCurve` (mm) as ``element`` and ends at the
    last control point. G06.2 is modal: an axis move or a knot after the curve without a new
    G0..G3 is an error. G06.2 under G91 is rejected; rotary words A B C are read
    (:mod:`nurbspost.gcode.nurbs_read`).

Lenient cases (all kept verbatim and never fittable)
    ``%`` lines; block delete ``/`` (the block is read and executed as with the switch off);
    a UTF-8 BOM; ``O`` words with control-flow keywords (``o100 sub``, not executed);
    3-D printer conventions: flag words without a number in blocks that start with an M code
    or G28/G29 (``M84 X Y E``, ``G28 X Y``), quoted strings or free text in M blocks
    (``M117 message``, ``M862.3 P "MK4"``), Klipper-style extended commands
    (``SET_FAN_SPEED FAN=x``); a DOS ``^Z`` end marker; everything after program end (M2/M30)
    is passed through without interpretation (free text there is not an error). Unknown G and
    M codes and unknown letters are kept and passed through; they only make the block
    non-fittable.

Speed and memory
    One compiled regular expression per line; blocks of the common shapes (G0..G3 moves,
    parameter and comment lines) take a fast path without per-word objects: ``Block.words`` is
    then built from ``Block.text`` on first access. Positions are shared read-only arrays and the
    Line/Arc elements hold read-only views of them. Cyclic garbage collection is paused while a
    program is read (the blocks hold no cycles). 120k-180k lines/s on the corpus.
    :func:`read_blocks` yields the blocks one by one from any iterable of lines (such as
    :func:`file_lines`), so a program need never be in memory as a whole.
    :func:`read_items` (text chunks, :func:`file_chunks`) reads runs of plain G1 lines as
    arrays (:mod:`.runs`: one :class:`~nurbspost.gcode.runs.MoveRun` per run, no Block per
    line) and everything else as above: about 1 s CPU per 10^6 raster lines, 3x a bare
    ``re.findall`` of the words, against 4 s for :func:`read_blocks`; ``fit`` and ``verify``
    read with it.

Errors
    Malformed numbers (``X1.2.3``, ``X-``), a letter without a number (outside the lenient
    cases), stray characters (a ``#`` or ``[`` that is no variable, assignment or expression
    value), unclosed ``(`` comments, repeated axis or parameter words, conflicting G codes of
    one modal group, invalid arcs, malformed G06.2 curves. Controller-language lines (macro
    variables ``#101=5``, ``G1 X#101``, Sinumerik ``R1=5``, ``CYCLE832(..)``...) are not
    errors: they pass through as written and the reader does not follow them
    (:class:`~nurbspost.gcode.tokens.LanguageLine`, :mod:`.flow`). Axis words before any motion mode are read
    as a rapid (Fanuc's power-up G00); a bare ``;`` (Fanuc's end-of-block mark) is no comment.

Numbers are read as in LinuxCNC/grbl (``X1`` is 1 mm); the Fanuc convention of reading a number
without a decimal point in least input increments is not supported.

Fittable blocks and chains: see :attr:`Block.fittable` and :func:`find_chains`.
"""

from __future__ import annotations

import gc
import sys
from collections.abc import Iterable, Iterator

from ..core.errors import InputError
from .chains import find_chains, stream_items  # noqa: F401  (public API)
from .flow import jump_targets
from .source import CHUNK_BYTES, file_byte_chunks  # noqa: F401  (CHUNK_BYTES: public)
from .interpreter import _Interpreter, split_lines  # noqa: F401
from .modal import AXES, MM_PER_INCH  # noqa: F401
from .model import Block, Chain, ModalState, Program  # noqa: F401
from .tokens import _FAST_TOKEN, _TOKEN, Word  # noqa: F401  (tests look at the token grammar)
from . import dialect_read  # noqa: F401,E402  (registers the G5 / G5.2 / BSPLINE readers)
from . import orient  # noqa: F401,E402  (registers the A3= B3= C3= orientation reader)

__all__ = ["Word", "ModalState", "Block", "Chain", "Program", "read_program", "read_file",
           "read_blocks", "read_items", "file_lines", "file_chunks", "find_chains", "stream_items",
           "MM_PER_INCH"]



def read_program(text: str, filename: str = "<stdin>") -> Program:
    """Read a whole program from ``text`` (see the module documentation); the lines its jumps
    name are found first (:func:`~nurbspost.gcode.flow.jump_targets`)."""
    it = _Interpreter(filename, jump_targets(text))
    # the blocks hold no reference cycles; cyclic GC passes over millions of new objects
    # would double the reading time
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        blocks = it.run(text)
    finally:
        if was_enabled:
            gc.enable()
    return Program(filename, blocks, "G20" if it.ever_g20 else "G21")


class BlockReader:
    """An iterator of the blocks of ``lines`` (see :func:`read_blocks`); ``units`` is
    ``"G20"`` once any block has selected inch, as :attr:`Program.units`."""

    def __init__(self, lines: Iterable[str], filename: str = "<stdin>", targets=frozenset()):
        self.filename = filename
        self._it = _Interpreter(filename, targets)
        self._gen = self._it.blocks(lines)

    def __iter__(self) -> Iterator[Block]:
        return self._gen

    def __next__(self) -> Block:
        return next(self._gen)

    @property
    def units(self) -> str:
        return "G20" if self._it.ever_g20 else "G21"


def read_blocks(lines: Iterable[str], filename: str = "<stdin>",
                targets=frozenset()) -> BlockReader:
    """The blocks of a program as it is read: ``lines`` is any iterable of its lines *with*
    their terminators (:func:`file_lines`, :func:`split_lines`, an open text file read with
    ``newline=""`` whose lines end in ``\\n``). Exactly the blocks of :func:`read_program`
    when ``targets`` are the program's jump targets (:func:`~nurbspost.gcode.flow.jump_targets`,
    :func:`~nurbspost.gcode.flow.file_jump_targets`: a reader that fits must know them)."""
    return BlockReader(lines, filename, targets)


class ItemReader(BlockReader):
    """An iterator of the blocks and :class:`~nurbspost.gcode.runs.MoveRun` objects of a
    program given as text chunks (see :func:`read_items`)."""

    def __init__(self, chunks: Iterable[str], filename: str = "<stdin>", targets=frozenset(),
                 curves: bool = False):
        from .runs import interpret_items

        self.filename = filename
        self._it = _Interpreter(filename, targets)
        self._gen = interpret_items(self._it, chunks, curves)


def read_items(chunks: Iterable[str], filename: str = "<stdin>",
               targets=frozenset(), curves: bool = False) -> ItemReader:
    """The program of the text ``chunks`` (:func:`file_chunks`; any split of the text after
    line ends, such as ``[text]``) as :class:`Block` objects and, for runs of plain G1 lines,
    :class:`~nurbspost.gcode.runs.MoveRun` objects (one per run: positions as an array, no
    Block per line); with ``curves``, the bodies of G06.2 curves as
    :class:`~nurbspost.gcode.curve_runs.CurveRun` objects (one per curve: its lines after the
    opening block, the curve; verify reads fitted programs so).
    :func:`nurbspost.gcode.runs.expand` turns them into exactly the blocks of
    :func:`read_blocks` (``targets``: as there)."""
    return ItemReader(chunks, filename, targets, curves)


def file_chunks(path, chunk: int = CHUNK_BYTES) -> Iterator[str]:
    """The text of a file (``"-"``: standard input) in pieces of about ``chunk`` bytes, each
    ending with a line end but the last, decoded UTF-8 with ``surrogateescape``; joined they
    are the text :func:`file_lines` splits. Raises :class:`InputError` if the file cannot be
    read."""
    for data in file_byte_chunks(path, chunk):
        yield data.decode("utf-8", errors="surrogateescape")


def file_lines(path, chunk: int = CHUNK_BYTES) -> Iterator[str]:
    """The lines of a file (``"-"``: standard input) with their terminators, decoded UTF-8
    with ``surrogateescape`` (any bytes round-trip), split after ``\\n`` as the reader splits
    (after ``\\r`` in a file without any ``\\n``), read ``chunk`` bytes at a time.
    Raises :class:`InputError` if the file cannot be read."""
    first = True
    for data in file_byte_chunks(path, chunk):
        text = data.decode("utf-8", errors="surrogateescape")
        if not text.endswith("\n"):           # the last piece, without a final line end
            if first:
                yield from split_lines(text)  # no \n at all: maybe classic Mac \r lines
            else:
                yield text
            return
        first = False
        lines = text.split("\n")
        lines.pop()                           # empty: the text ends in \n
        yield from [s + "\n" for s in lines]


def read_file(path) -> Program:
    """Read a program from a file path, or from standard input for ``"-"``."""
    if str(path) == "-":
        data = sys.stdin.buffer.read()
        return read_program(data.decode("utf-8", errors="surrogateescape"), "<stdin>")
    name = str(path)
    try:
        with open(path, encoding="utf-8", errors="surrogateescape", newline="") as fh:
            text = fh.read()
    except OSError as exc:
        raise InputError(name, None, f"cannot read: {exc.strerror or exc}") from None
    return read_program(text, name)
