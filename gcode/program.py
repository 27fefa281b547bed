"""Assembling the output program: original blocks, with fitted chains replaced by NURBS."""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import re

import numpy as np

from .fanuc import g06_2_blocks, units_scale

_COORD = re.compile(r"[XYZxyz]\s*[+-]?\d*\.(\d+)")
MAX_EXTRA_DECIMALS = 2


def coordinate_decimals(program, chain) -> int:
    """Decimals for the chain's curve coordinates (:func:`coordinate_decimals_of` of the block
    before the chain and all its blocks)."""
    lo = max(0, chain.first - 1)
    return coordinate_decimals_of([b.text for b in program.blocks[lo:chain.last + 1]],
                                  program.blocks[chain.first].state.units)


_MORE = {}


def coordinate_decimals_of(texts, units: str) -> int:
    """Decimals for a chain's curve coordinates: the controller's (3 mm, 4 inch), or more
    (up to two more) where the program itself writes more in the chain (``texts``: the block
    before the chain and the chain's blocks, or a window of them), so that a curve's first
    control point is exactly the position the block before it reached, at the chain's start
    or after a block kept inside it (controls such as Mitsubishi's reject a NURBS start that
    does not match it; Fanuc's alarm PS5117)."""
    _, dec = units_scale(units)
    more = _MORE.get(dec)
    if more is None:
        more = _MORE[dec] = re.compile(r"[XYZxyz]\s*[+-]?\d*\.\d{%d}" % (dec + 1))
    text = "\n".join(texts)
    if more.search(text) is None:       # one scan; the rest only where more decimals occur
        return dec
    seen = [len(m) for m in _COORD.findall(text)]
    return min(max([dec] + seen), dec + MAX_EXTRA_DECIMALS)


def newline_of(program) -> str:
    """The program's line ending (that of its first terminated line; ``\\n`` by default)."""
    for b in program.blocks:
        if b.text.endswith("\r\n"):
            return "\r\n"
        if b.text.endswith("\n"):
            return "\n"
        if b.text.endswith("\r"):     # classic Mac lines (the reader splits after \r)
            return "\r"
    return "\n"


def output_lines(program, fits: Iterable, *, knot_decimals: int = 4, writer=None, nl=None,
                 stated=None) -> Iterator[str]:
    """Yield the output text, block by block.

    ``fits`` holds ``(chain, chain_fit)`` pairs in program order. Blocks outside fitted chains
    and the blocks of pieces kept as G01 are yielded byte for byte. Each fitted piece becomes a
    G06.2 curve; since G06.2 is modal (group 01) the line after a curve restates ``G01`` before
    anything else is read. Curves are absolute: in a G91 chain a ``G90`` line precedes the
    curves and the restating line ``G91 G01`` puts incremental mode back. A chain with
    rotary axes (``chain.axes``, e.g. ``"XYZAC"``) writes them in the curve blocks; a G93
    chain fitted in G94 (``chain.g93``) has ``G94`` before its curves and ``G93 G01`` after. Axes constant along
    a piece are left out of the curve blocks, so an axis the program never states (Z of a
    2-D plasma program) is never commanded.

    ``writer`` (a :class:`nurbspost.gcode.dialects.CurveWriter`) writes the curves in another
    dialect (LinuxCNC G5/G5.2, Sinumerik BSPLINE) instead of G06.2: its path-control context
    lines (``G64 P..``) go before the move into each chain that has a curve (the last motion
    block before the chain, or the chain's first block), and it is told when a G01 line comes
    between. After such a chain the program's own path-control mode is stated again
    (:meth:`~nurbspost.gcode.dialects.CurveWriter.restore_lines`), so that the moves after it
    are blended as the program set them.

    ``nl`` and ``stated`` (the line end and the path-control statement in force at its start)
    are given when ``program`` is a part of a program (:mod:`nurbspost.pipeline.rotary_stream`).
    """
    nl = nl or newline_of(program)
    blocks = program.blocks
    nxt = 0
    # stated: the program's own path-control statement so far (dialects)
    scanned = 0
    for chain, fit in fits:
        state = blocks[chain.first].state
        if writer is not None:
            stated = _last_path_statement(blocks[scanned:chain.first], writer.fmt, stated)
            scanned = chain.first
        restore = []
        if writer is not None and any(p.curve is not None for p in fit.pieces):
            restore = writer.restore_lines(stated)
            # the path-control context goes before the move INTO the chain: a controller
            # blends a corner by the mode in force when the move ending there was read
            lead = next((i for i in range(chain.first - 1, nxt - 1, -1)
                         if blocks[i].motion is not None), chain.first)
            while lead > nxt and inside_curve(blocks[lead - 1]):
                lead -= 1           # never between the blocks of a multi-block curve
            for b in blocks[nxt:lead]:
                yield b.text
            for line in writer.context_lines(state.units):
                yield line + nl
            nxt = lead
        for b in blocks[nxt:chain.first]:
            yield b.text
        yield from chain_lines(blocks[chain.first:chain.last + 1], chain.points, chain.feed, fit,
                               nl=nl, decimals=coordinate_decimals(program, chain),
                               knot_decimals=knot_decimals, writer=writer,
                               axes=getattr(chain, "axes", "XYZ"),
                               g93=getattr(chain, "g93", False),
                               rotary_decimals=getattr(chain, "rotary_decimals", 3))
        for line in restore:
            yield line + nl
        nxt = chain.last + 1
    for b in blocks[nxt:]:
        yield b.text


_PATH_HINT = re.compile(r"[Gg]\s*0*6[014]")
_MULTI_BLOCK = frozenset({"G6.2", "G5.2", "BSPLINE"})


def inside_curve(block) -> bool:
    """Whether ``block`` is inside a multi-block curve (G06.2, G5.2 .. G5.3, Sinumerik
    BSPLINE) that a later block closes: no line may be written between it and the next."""
    return block.state.motion in _MULTI_BLOCK and block.element is None


def _last_path_statement(blocks, fmt: str, stated: str | None) -> str | None:
    """The last path-control statement (:func:`nurbspost.gcode.dialects.path_statement`) among
    ``blocks``, else ``stated``; only lines that can hold one are tokenized."""
    from .dialects import path_statement

    for b in blocks:
        if _PATH_HINT.search(b.text):
            stated = path_statement(b.words, fmt) or stated
    return stated


def chain_lines(blocks, points, feed, fit, *, nl: str, decimals: int, knot_decimals: int = 4,
                writer=None, axes: str = "XYZ", g93: bool = False,
                rotary_decimals: int = 3) -> Iterator[str]:
    """The output text of one fitted chain (see :func:`output_lines`; a ``writer``'s context
    lines come before the chain, from the caller): ``blocks`` are the chain's blocks
    (``blocks[j]`` moves from ``points[j]`` to ``points[j + 1]``), ``fit`` its ``ChainFit``,
    ``nl`` the program's line ending, ``decimals`` the curve coordinates', ``axes`` the
    chain's (rotary ones after XYZ, written with ``rotary_decimals``), ``g93`` a G93 chain
    written in G94."""
    state = blocks[0].state
    incremental = state.distance == "G91"
    restate = ("G91 G01" if incremental else "G93 G01" if g93 else "G01") + nl
    in_nurbs_mode = False
    if writer is not None:
        writer.other_move()
    for piece in fit.pieces:
        if piece.curve is None:
            if in_nurbs_mode:
                yield restate
                if writer is not None:
                    yield from (line + nl for line in writer.after_curve_lines())
                in_nurbs_mode = False
            if writer is not None:
                writer.other_move()
            for b in blocks[piece.start:piece.end]:
                yield b.text
        else:
            # axes that do not move along the piece are not written (G06.2 keeps them)
            span = np.ptp(points[piece.start:piece.end + 1], axis=0)
            constant = "".join(a for a, d in zip(axes, span) if d == 0)
            if writer is None:
                lines = g06_2_blocks(piece.curve, units=state.units, feed_mm_min=feed,
                                     knot_decimals=knot_decimals, omit=constant,
                                     decimals=decimals, axes=axes[:piece.curve.ndim],
                                     rotary_decimals=rotary_decimals)
            else:
                lines = writer.curve_lines(piece, units=state.units, decimals=decimals,
                                           feed_mm_min=feed, omit=constant,
                                           knot_decimals=knot_decimals, axes=axes,
                                           rotary_decimals=rotary_decimals)
            if incremental and not in_nurbs_mode:
                yield "G90" + nl
            if g93 and not in_nurbs_mode:
                yield "G94" + nl
            for line in lines:
                yield line + nl
            in_nurbs_mode = True
    if in_nurbs_mode:
        yield restate
        if writer is not None:
            yield from (line + nl for line in writer.after_curve_lines())
