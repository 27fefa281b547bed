"""The streaming reader: read_blocks(file_lines(...)) gives exactly read_program's blocks, and
stream_items cuts the stream into the chains of find_chains, in windows of bounded size."""

import os

import numpy as np
import pytest

from nurbspost.gcode.chains import ChainRun
from nurbspost.gcode.reader import (file_lines, find_chains, read_blocks, read_program,
                                    stream_items)

from test_reader import CORPUS_FILES, SYNTHETIC


def _key(b):
    return (b.line_no, b.text, b.motion, b.fittable, b.f_word, b.state.position.tobytes(),
            b.state.feed, b.state.units, b.state.distance, b.words, b.comments)


TEXTS = {
    "synthetic": SYNTHETIC,
    "crlf": SYNTHETIC.replace("\n", "\r\n"),
    "mac": "G21\rG1 X1 Y0 F100\rX2 Y1\rX3 Y3\rX4 Y6\rM30\r",
    "unterminated": "G1 X1 F10\nX2 Y1\nX3 Y3\nX4 Y7",
    "bytes": "G1 X1 F10 (caf\udce9)\nX2 Y1\n",
}


@pytest.mark.parametrize("name", sorted(TEXTS))
@pytest.mark.parametrize("chunk", [7, 1 << 20])
def test_file_lines_read_blocks_equal_read_program(name, chunk, tmp_path):
    text = TEXTS[name]
    path = tmp_path / "p.nc"
    data = text.encode("utf-8", errors="surrogateescape")
    path.write_bytes(data)
    lines = list(file_lines(path, chunk=chunk))
    assert "".join(lines).encode("utf-8", errors="surrogateescape") == data
    whole = read_program(text, "p")
    reader = read_blocks(lines, "p")
    streamed = list(reader)
    assert [_key(b) for b in streamed] == [_key(b) for b in whole.blocks]
    assert reader.units == whole.units


def _runs_to_chains(items):
    """(first index, last index, points) of each chain, joining the runs of one chain."""
    out, cur = [], None
    for it in items:
        if isinstance(it, ChainRun):
            if it.first:
                cur = [it.blocks[0].index, None, [it.points()]]
            else:
                cur[2].append(it.points()[1:])
            if it.last:
                cur[1] = it.blocks[-1].index
                out.append((cur[0], cur[1], np.vstack(cur[2])))
    return out


@pytest.mark.parametrize("window", [1, 3, 1000])
def test_stream_items_are_find_chains(window):
    text = SYNTHETIC + "".join(f"G1 X{i * 0.1:.3f} Y{(i % 7) * 0.01:.3f} F300\n" for i in range(50))
    prog = read_program(text, "p")
    items = list(stream_items(iter(prog.blocks), window=window))
    got = _runs_to_chains(items)
    want = [(c.first, c.last, c.points) for c in find_chains(prog)]
    assert [(a, b) for a, b, _ in got] == [(a, b) for a, b, _ in want]
    for (_, _, p), (_, _, q) in zip(got, want):
        assert np.array_equal(p, q)
    # every block comes out exactly once, in order
    flat = []
    for it in items:
        flat += [b.index for b in it.blocks] if isinstance(it, ChainRun) else [it.index]
    assert flat == list(range(len(prog.blocks)))
    if window > 1:
        assert all(len(it.blocks) <= window for it in items if isinstance(it, ChainRun))


@pytest.mark.skipif(not CORPUS_FILES, reason="corpus not available")
@pytest.mark.parametrize("path", CORPUS_FILES, ids=os.path.basename)
def test_corpus_streams_like_whole(path):
    with open(path, "rb") as fh:
        data = fh.read()
    whole = read_program(data.decode("utf-8", errors="surrogateescape"), path)
    streamed = list(read_blocks(file_lines(path, chunk=1 << 16), path))
    assert len(streamed) == len(whole.blocks)
    assert all(_key(a) == _key(b) for a, b in zip(streamed, whole.blocks))


def _zigzag_program(n=400):
    """One long chain: a smooth wave with a real corner every 60 points."""
    lines = ["G21 G90 G94", "G00 X0 Y0 Z0", "G01 X0 Y0 F600"]
    for i in range(1, n):
        x = 0.05 * i
        y = 2.0 * abs(np.sin(x / 0.95)) + 0.2 * np.sin(x)
        lines.append(f"X{x:.3f} Y{y:.3f}")
    return "\n".join(lines + ["M30"]) + "\n"


def test_windowed_chain_is_checked_and_whole_chain_unchanged():
    from nurbspost.gcode.verify import verify_programs
    from nurbspost.pipeline.fit import fit_program
    from nurbspost.pipeline.options import FitOptions
    from nurbspost.pipeline.stream import fit_blocks

    text = _zigzag_program()
    prog = read_program(text, "z.nc")
    opts = FitOptions(tol=0.005)
    whole = fit_program(prog, opts)
    # a window larger than the chain: exactly the whole-chain fit
    out = []
    fit_blocks(iter(prog.blocks), "z.nc", opts, out.append, window=10_000)
    assert "".join(out) == whole.text
    # windows of 100 blocks: the chain is cut at corner joins; still within tol and the band,
    # every line kept, every point fitted once
    out = []
    res = fit_blocks(iter(prog.blocks), "z.nc", opts, out.append, window=100)
    fitted = read_program("".join(out), "w.nc")
    v = verify_programs(prog, fitted, 0.005)
    assert v.ok, v
    assert res.points_in == whole.report["points_in"] and res.nurbs_curves >= 3
    assert sum(1 for r in res.regions if r["join"] == "start") == 1    # seams are corners


def test_a_curve_after_a_block_with_more_decimals_starts_where_it_ends():
    """Decimals are taken from the whole chain (each window's blocks), not only its start: a
    curve that starts after a block kept inside the chain, written with 6 decimals, starts at
    that block's position to the cap of 2 more decimals (qa s6-3: it was rounded to 3, 0.4 um
    off, a start a Fanuc rejects)."""
    import re

    from nurbspost.gcode.verify import verify_programs
    from nurbspost.pipeline.fit import fit_program, fit_program_whole
    from nurbspost.pipeline.options import FitOptions
    from nurbspost.pipeline.stream import fit_blocks

    lines = ["G21 G90 G94", "G0 X0. Y0. Z1.", "G1 Z0. F300"]
    for i in range(1, 401):
        x = 0.05 * i
        z = 0.3 * np.sin(x / 3.0)
        if i == 200:   # a corner (the path turns to Y), written with 6 decimals
            lines.append(f"G1 X{x:.6f} Y0.400000 Z{z + 0.0004:.6f}")
        elif i > 200:
            lines.append(f"G1 X{x:.3f} Y{0.4 + 0.05 * (i - 200):.3f} Z{z:.3f}")
        else:
            lines.append(f"G1 X{x:.3f} Y0.000 Z{z:.3f}" + (" F2000" if i == 1 else ""))
    text = "\n".join(lines + ["M30"]) + "\n"
    prog = read_program(text, "d.nc")
    opts = FitOptions(tol=0.005)
    out = fit_program(prog, opts).text
    assert out == fit_program_whole(read_program(text, "d.nc"), opts).text
    windowed = []
    fit_blocks(iter(read_program(text, "d.nc").blocks), "d.nc", opts, windowed.append, window=150)
    for got in (out, "".join(windowed)):
        assert verify_programs(prog, read_program(got, "o.nc"), 0.005).ok
        out_lines = got.splitlines()
        k = out_lines.index(lines[3 + 199])              # the 6-decimal block, kept
        start = out_lines[k + 1]
        assert start.startswith("G06.2"), start
        words = dict(re.findall(r"([XYZ])([-0-9.]+)", start))
        block = dict(re.findall(r"([XYZ])([-0-9.]+)", lines[3 + 199]))
        for a in "XYZ":
            if a in words:
                assert abs(float(words[a]) - float(block[a])) <= 0.5e-5, (a, start)
