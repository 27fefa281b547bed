"""Tests of the G-code reader (gcode/reader.py): one small program per construct, errors with
file:line, G06.2 read-back, chain extraction, and byte-exact round trips on the real corpus."""

from __future__ import annotations

import glob
import io
import math
import os
import sys
import time

import numpy as np
import pytest

from nurbspost.core.curve import NurbsCurve
from nurbspost.core.path import Arc, Line
from nurbspost.gcode.errors import InputError
from nurbspost.gcode.reader import (Block, Chain, ModalState, Program, Word, find_chains,
                                    read_file, read_program)

# the corpus lives in shared/ beside the project (GPL files: read, never copied)
CORPUS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "corpus")
CORPUS_FILES = sorted(f for ext in ("nc", "ngc", "gcode")
                      for f in glob.glob(os.path.join(CORPUS, f"*.{ext}")))


def rd(text: str) -> Program:
    return read_program(text, "t.nc")


def xyz(b: Block) -> list:
    return [float(v) for v in b.end[:3]]


def err(text: str) -> InputError:
    with pytest.raises(InputError) as ei:
        rd(text)
    return ei.value


# ---------------------------------------------------------------------------------------------
# words and basic syntax
# ---------------------------------------------------------------------------------------------
def test_words_and_n_numbers():
    p = rd("N10 G01 X1 Y2 F100\nN20 X2\n")
    b0, b1 = p.blocks
    assert [(w.letter, w.text, w.value) for w in b0.words] == [
        ("N", "10", 10.0), ("G", "01", 1.0), ("X", "1", 1.0), ("Y", "2", 2.0),
        ("F", "100", 100.0)]
    assert all(isinstance(w, Word) for w in b0.words)
    assert isinstance(b0.words, tuple)
    assert b0.motion == b1.motion == "G1"
    # the first move starts at the assumed origin (no axis anchored yet: gcode/flow.py)
    assert not b0.fittable and b1.fittable
    assert xyz(b1) == [2, 2, 0]
    assert (b0.index, b0.line_no, b1.index, b1.line_no) == (0, 1, 1, 2)


def test_word_is_frozen():
    w = rd("G1 X1\n").blocks[0].words[1]
    with pytest.raises(Exception):
        w.value = 3.0


def test_g01_and_g1_are_the_same():
    a, b = rd("G01 X1\nG1 X2\n").blocks
    assert a.motion == b.motion == "G1" and a.state.motion == "G1"
    c, d = rd("G00 X1\nG0 X2\n").blocks
    assert c.motion == d.motion == "G0"
    assert not c.fittable and isinstance(c.element, Line)


def test_compact_words_lower_case_and_spaces():
    p = rd("g1x1.5y-2z.5f200\nG1X-.25Y+3\nG1  X  16.339  Y -25.409  F 318\n")
    assert xyz(p.blocks[0]) == [1.5, -2.0, 0.5]
    assert xyz(p.blocks[1]) == [-0.25, 3.0, 0.5]
    assert xyz(p.blocks[2]) == [16.339, -25.409, 0.5]
    assert p.blocks[2].f_word == 318.0
    assert [w.text for w in p.blocks[2].words] == ["1", "16.339", "-25.409", "318"]
    assert p.blocks[0].words[0].letter == "G"


def test_modal_continuation():
    p = rd("G1 X1 F100\nX2\nY3\nZ-1\n")
    assert [b.motion for b in p.blocks] == ["G1"] * 4
    # a move that first gives an axis starts from an assumed position there (gcode/flow.py)
    assert [b.fittable for b in p.blocks] == [False, True, False, False]
    assert xyz(p.blocks[-1]) == [2, 3, -1]
    assert p.blocks[1].state.feed == 100.0 and p.blocks[1].f_word is None


def test_comments_both_kinds():
    p = rd("G1 X1 (first) (second) ; third ( not a paren comment )\n"
           "; whole line\n(one)\nG1 X2 ()\n")
    b = p.blocks
    assert b[0].comments == ("first", "second", "third ( not a paren comment )")
    assert b[0].motion == "G1" and xyz(b[0]) == [1, 0, 0]
    assert not b[0].fittable                       # a comment on the block
    assert b[1].comments == ("whole line",) and b[1].motion is None
    assert b[2].comments == ("one",) and b[2].words == ()
    assert b[3].comments == ("",) and not b[3].fittable
    p = rd("G1 X1 (a;b) Y2\n")
    assert p.blocks[0].comments == ("a;b",) and xyz(p.blocks[0]) == [1, 2, 0]


def test_percent_program_number_and_block_delete():
    p = rd("%\nO1000 (PART)\nG1 X1 F10\n/G1 X5\nG1 X6\nG1 X7\n%\n")
    b = p.blocks
    assert b[0].words == () and b[0].motion is None
    assert [(w.letter, w.value) for w in b[1].words] == [("O", 1000.0)]
    assert b[1].comments == ("PART",)
    # block delete: read and executed (switch off) but never fittable
    assert b[3].motion == "G1" and xyz(b[3]) == [5, 0, 0] and not b[3].fittable
    # the next move starts at X5 or X1 as the switch is: not fittable; the one after it is
    assert not b[4].fittable and list(b[4].start[:3]) == [5, 0, 0] and b[5].fittable
    assert b[6].words == ()


def test_blank_lines_and_line_endings_round_trip():
    text = "G1 X1\r\n\r\n  \nG1 X2\n\nG1 X3"          # mixed endings, no final newline
    p = rd(text)
    assert [b.text for b in p.blocks] == ["G1 X1\r\n", "\r\n", "  \n", "G1 X2\n", "\n", "G1 X3"]
    assert "".join(b.text for b in p.blocks) == text
    assert xyz(p.blocks[-1]) == [3, 0, 0]
    assert rd("").blocks == []
    assert [b.text for b in rd("\n").blocks] == ["\n"]


def test_classic_mac_cr_line_endings():
    text = "G1 X1 F10\rG1 X2\rG1 X3\r"
    p = rd(text)
    assert [b.text for b in p.blocks] == ["G1 X1 F10\r", "G1 X2\r", "G1 X3\r"]
    assert xyz(p.blocks[2]) == [3, 0, 0]


def test_dos_eof_marker_passed():
    p = rd("G1 X1 F10\r\n\x1a")
    assert p.blocks[-1].text == "\x1a" and p.blocks[-1].words == ()
    assert "unexpected" in str(err("G1 X1 \x1a\n"))


def test_read_file_missing(tmp_path):
    with pytest.raises(InputError) as ei:
        read_file(tmp_path / "nope.nc")
    assert str(ei.value).startswith(str(tmp_path / "nope.nc") + ": cannot read")


def test_unicode_bom_and_undecodable_bytes_round_trip(tmp_path):
    raw = b"\xef\xbb\xbfG1 X1 F10 (caf\xc3\xa9)\nG1 X2 (\xff\xfe bad bytes)\r\nG1 X3\n"
    f = tmp_path / "p.nc"
    f.write_bytes(raw)
    p = read_file(f)
    assert p.filename == str(f)
    assert "".join(b.text for b in p.blocks).encode("utf-8", "surrogateescape") == raw
    assert xyz(p.blocks[0]) == [1, 0, 0] and xyz(p.blocks[2]) == [3, 0, 0]


def test_read_file_stdin(monkeypatch):
    raw = b"G1 X1 F10\r\nG1 X2\r\n"

    class FakeStdin:
        buffer = io.BytesIO(raw)

    monkeypatch.setattr(sys, "stdin", FakeStdin())
    p = read_file("-")
    assert p.filename == "<stdin>"
    assert "".join(b.text for b in p.blocks).encode() == raw


# ---------------------------------------------------------------------------------------------
# units, distance modes, feeds
# ---------------------------------------------------------------------------------------------
def test_g20_inch_converted_to_mm():
    p = rd("G20\nG1 X1 Y-0.5 Z.1 A10 F10\nG21\nG1 X1\n")
    assert p.units == "G20"
    b = p.blocks[1]
    assert np.allclose(b.end, [25.4, -12.7, 2.54, 10.0, 0, 0])   # A stays in degrees
    assert b.f_word == pytest.approx(254.0) and b.state.feed == pytest.approx(254.0)
    assert b.state.units == "G20"
    assert xyz(p.blocks[3]) == pytest.approx([1.0, -12.7, 2.54])
    assert rd("G21\nG1 X1\n").units == "G21"
    assert rd("G1 X1\n").units == "G21"


def test_g20_arc_offsets_and_radius_converted():
    p = rd("G20 G1 X0 Y0 F10\nG2 X1 Y0 I.5 J0\nG3 X0 Y0 R.5\n")
    a = p.blocks[1].element
    assert np.allclose(a.center[:2], [12.7, 0.0]) and a.radius == pytest.approx(12.7)
    b = p.blocks[2].element
    assert np.allclose(b.center[:2], [12.7, 0.0])


def test_g91_incremental():
    p = rd("G1 X1 Y1 F100\nG91\nG1 X1\nX1 Y-2\nG90\nX0\n")
    assert [xyz(b) for b in p.blocks] == [[1, 1, 0], [1, 1, 0], [2, 1, 0], [3, -1, 0],
                                          [3, -1, 0], [0, -1, 0]]
    assert p.blocks[3].state.distance == "G91"
    # G91 blocks are plain G1 moves: fittable
    assert p.blocks[2].fittable and p.blocks[3].fittable


def test_g93_not_fittable_and_feed_modes():
    p = rd("G1 X1 F100\nG93\nG1 X2 F3\nG1 X3 F4\nG94 G1 X4 F200\nG1 X5\n")
    b = p.blocks
    assert b[2].state.feed_mode == "G93" and not b[2].fittable
    assert b[2].f_word == 3.0 and not b[3].fittable       # G93 F kept as written (1/min)
    assert b[4].state.feed_mode == "G94" and b[4].state.feed == 200.0
    assert b[5].fittable
    # a feed mode change without F leaves the feed undefined
    assert rd("G1 X1 F100\nG93\n").blocks[1].state.feed is None
    assert not rd("G95\nG1 X1 F.1\nG1 X2\n").blocks[2].fittable


def test_rotary_axes_not_fittable():
    p = rd("G1 X0 Y0 Z0 A0 F100\nG1 X1 A5\nG1 X2\nG1 X3 B1\nG1 X4 C-30\n")
    b = p.blocks
    assert not b[1].fittable and b[1].end[3] == 5.0
    assert isinstance(b[1].element, Line)
    assert b[2].fittable and b[2].end[3] == 5.0
    assert not b[3].fittable and not b[4].fittable
    assert b[4].end[5] == -30.0


def test_unknown_m_code_passed_through():
    text = "M428 ;TCP:xyzac\nG1 X1 F10\nM999 P3\nG1 X2 M8\n"
    p = rd(text)
    assert p.blocks[0].words[0].value == 428 and p.blocks[0].comments == ("TCP:xyzac",)
    assert p.blocks[0].motion is None and not p.blocks[0].fittable
    assert p.blocks[2].motion is None
    assert p.blocks[3].motion == "G1" and not p.blocks[3].fittable
    assert "".join(b.text for b in p.blocks) == text


def test_unknown_g_code_and_letters_passed_through():
    p = rd("G1 X1 F10\nG64 P0.01 q00.01\nG1 X2\nG17.1\nG1 X3 U4\nG500\nG1 X4\n")
    b = p.blocks
    assert b[1].motion is None and xyz(b[1]) == [1, 0, 0]
    assert b[2].fittable
    assert b[3].motion is None and xyz(b[3]) == [2, 0, 0]
    assert b[4].motion == "G1" and not b[4].fittable and xyz(b[4]) == [3, 0, 0]
    assert b[6].fittable


def test_e_words_not_fittable():
    p = rd("G1 X1 Y1 F1200\nG1 X2 Y2 E0.5\nG1 X3 Y3\nG92 E0\nG1 X4 Y4\n")
    b = p.blocks
    assert not b[1].fittable and b[1].motion == "G1" and isinstance(b[1].element, Line)
    assert b[2].fittable
    assert xyz(b[3]) == [3, 3, 0]                  # G92 E0 does not move XYZ
    assert b[4].fittable


def test_printer_flag_words_and_m_parameters():
    p = rd("G28 X Y\nG1 X1 Y1 Z1 F100\nM84 X Y E ; disable motors\n"
           "M117 Printing: 50% done (really)\nM862.3 P \"MK4\"\nG1 X2\n")
    b = p.blocks
    assert math.isnan(b[0].end[0]) and math.isnan(b[0].end[1]) and b[0].end[2] == 0
    assert [w.text for w in b[2].words] == ["84", "", "", ""]
    assert b[2].comments == ("disable motors",)
    assert xyz(b[2]) == [1, 1, 1]
    assert b[3].comments == ("Printing: 50% done (really)",)
    assert b[5].fittable
    # M201 X.. Y..: M-code parameters, not coordinates (the axes become unknown)
    p = rd("G1 X1 Y1 Z1 F10\nM201 X2500 Y2500\nG1 X2 Y2\nG1 X3 Y3\n")
    assert math.isnan(p.blocks[1].end[0]) and p.blocks[1].end[2] == 1
    assert p.blocks[1].motion is None
    assert not p.blocks[2].fittable and p.blocks[3].fittable


def test_klipper_extended_command_passed():
    p = rd("G1 X1 F10\nSET_FAN_SPEED FAN=part SPEED=0.5\nEXCLUDE_OBJECT_START NAME=a\nG1 X2\n"
           "G1 X3\n")
    assert p.blocks[1].words == () and p.blocks[1].motion is None
    # a command may move the head (a macro): the first move after it stays
    assert not p.blocks[3].fittable and p.blocks[4].fittable


def test_program_end_stops_interpretation():
    p = rd("G1 X1 F10\nM30\n\n( Output Ends Here )\nPost Process Timed at; 32 Min\nG1 X5\n")
    b = p.blocks
    assert b[3].comments == ("Output Ends Here",)
    assert b[4].words == () and b[4].motion is None
    assert b[5].motion is None and xyz(b[5]) == [1, 0, 0] and not b[5].fittable


def test_o_word_control_flow_passed():
    p = rd("G1 X1 F10\no100 sub\nG1 X2\no100 endsub\no<probe> call [1]\n")
    assert p.blocks[1].motion is None and p.blocks[2].motion == "G1"
    assert p.blocks[4].motion is None


# ---------------------------------------------------------------------------------------------
# arcs
# ---------------------------------------------------------------------------------------------
def test_g17_arc_ijk():
    p = rd("G1 X0 Y0 F100\nG2 X5 Y5 I5 J0\nG3 X10 Y0 I0 J-5\n")
    a = p.blocks[1].element
    assert isinstance(a, Arc) and a.plane == "G17" and a.clockwise
    assert np.allclose(a.center[:2], [5, 0]) and np.allclose(a.end, [5, 5, 0])
    assert a.sweep == pytest.approx(-math.pi / 2)
    b = p.blocks[2].element
    assert not b.clockwise and np.allclose(b.center[:2], [5, 0])
    assert b.sweep == pytest.approx(1.5 * math.pi)     # counter-clockwise the long way round
    assert p.blocks[1].motion == "G2" and not p.blocks[1].fittable
    assert xyz(p.blocks[2]) == [10, 0, 0]


def test_arc_modal_continuation_and_radius_forms():
    p = rd("G1 X0 Y0 F100\nG2 X5 Y5 R5\nX10 Y0 R5\nG3 X0 Y0 R-5\n")
    a1, a2, a3 = (p.blocks[i].element for i in (1, 2, 3))
    assert np.allclose(a1.center[:2], [5, 0])          # small clockwise arc
    assert a1.sweep == pytest.approx(-math.pi / 2)
    assert p.blocks[2].motion == "G2" and np.allclose(a2.center[:2], [5, 0])
    # R negative: the large arc (> 180 degrees) -- for a half circle both centres coincide
    assert abs(a3.sweep) == pytest.approx(math.pi)
    p = rd("G1 X0 Y0 F100\nG2 X5 Y5 R-5\n")
    big = p.blocks[1].element
    assert np.allclose(big.center[:2], [0, 5])
    assert big.sweep == pytest.approx(-1.5 * math.pi)
    p = rd("G1 X0 Y0 F100\nG3 X5 Y5 R5\n")
    assert np.allclose(p.blocks[1].element.center[:2], [0, 5])
    p = rd("G1 X0 Y0 F100\nG3 X5 Y5 R-5\n")
    assert np.allclose(p.blocks[1].element.center[:2], [5, 0])
    assert p.blocks[1].element.sweep == pytest.approx(1.5 * math.pi)


def test_g18_and_g19_arcs():
    # G18: ZX plane, offsets I (X) and K (Z)
    p = rd("G1 X0 Y0 Z0 F100\nG18 G2 X10 Z0 I5 K0\n")
    a = p.blocks[1].element
    assert a.plane == "G18" and np.allclose(a.center, [5, 0, 0])
    assert np.allclose(a.end, [10, 0, 0]) and p.blocks[1].state.plane == "G18"
    mid = a.at(0.5)
    assert mid[1] == pytest.approx(0) and abs(mid[2]) == pytest.approx(5)
    p = rd("G1 X0 Y0 Z0 F100\nG18 G3 X10 Z0 R5\n")
    assert np.allclose(p.blocks[1].element.center, [5, 0, 0])
    # G19: YZ plane, offsets J (Y) and K (Z); helical in X
    p = rd("G1 X0 Y0 Z0 F100\nG19 G3 Y0 Z10 X3 J0 K5\n")
    a = p.blocks[1].element
    assert a.plane == "G19" and np.allclose(a.center[1:], [0, 5])
    assert np.allclose(a.end, [3, 0, 10])
    assert abs(a.sweep) == pytest.approx(math.pi)
    p = rd("G1 X0 Y0 Z0 F100\nG19 G2 Y5 Z5 R5\n")
    assert np.allclose(p.blocks[1].element.center[1:], [5, 0]) or np.allclose(
        p.blocks[1].element.center[1:], [0, 5])


def test_full_circle_turns_helix_and_absolute_centres():
    p = rd("G1 X10 Y0 Z0 F100\nG3 X10 Y0 I-10 J0\nG3 X10 Y0 Z-3 I-10 J0 P3\n")
    full = p.blocks[1].element
    assert full.sweep == pytest.approx(2 * math.pi) and full.radius == pytest.approx(10)
    hel = p.blocks[2].element
    assert hel.turns == 2 and hel.sweep == pytest.approx(6 * math.pi)
    assert xyz(p.blocks[2]) == [10, 0, -3]
    assert hel.length() == pytest.approx(math.hypot(6 * math.pi * 10, 3))
    p = rd("G90.1\nG1 X10 Y10 F100\nG2 X20 Y10 I15 J10\n")
    assert np.allclose(p.blocks[2].element.center[:2], [15, 10])
    assert p.blocks[2].state.arc_distance == "G90.1"
    assert rd("G1 X0\n").blocks[0].state.arc_distance == "G91.1"
    # G2 with only I J: a full circle at the current point
    p = rd("G1 X5 Y0 F100\nG2 I-5 J0\n")
    assert p.blocks[1].motion == "G2" and p.blocks[1].element.sweep == pytest.approx(-2 * math.pi)


def test_arc_errors():
    assert "2" in str(err("G1 X0 Y0 F1\nG2 X10 Y0\n")).split(":")[1]
    assert "differs" in str(err("G1 X0 Y0 F1\nG2 X10 Y0 I1 J0\n"))
    assert "too small" in str(err("G1 X0 Y0 F1\nG2 X10 Y0 R2\n"))
    assert "full circle" in str(err("G1 X0 Y0 F1\nG2 X0 Y0 R2\n"))
    assert "P" in str(err("G1 X0 Y0 F1\nG2 X0 Y0 I1 P1.5\n"))
    assert "both" in str(err("G1 X0 Y0 F1\nG2 X2 Y0 I1 R1\n"))
    # a radius slightly too small from rounding is accepted as a half circle
    p = rd("G1 X0 Y0 F1\nG2 X10.001 Y0 R5\n")
    assert p.blocks[1].element.radius == pytest.approx(5.0005, abs=1e-3)


# ---------------------------------------------------------------------------------------------
# frames: G92, G28, G53, G54, tool length, cycles
# ---------------------------------------------------------------------------------------------
def test_g92_shift_and_cancel():
    p = rd("G1 X10 Y10 F100\nG92 X0 Y0\nG1 X1\nG1 X2\nG92.1\nG1 X20\n")
    b = p.blocks
    assert xyz(b[1]) == [0, 0, 0] and b[1].motion is None and not b[1].fittable
    assert list(b[2].start[:3]) == [0, 0, 0] and xyz(b[2]) == [1, 0, 0]
    assert b[3].fittable
    assert xyz(b[4]) == [12, 10, 0]                # back in the unshifted frame
    assert xyz(b[5]) == [20, 10, 0]
    p = rd("G1 X10 F1\nG92 X0\nG92.2\nG1 X1\nG92.3\nG1 X2\n")
    assert xyz(p.blocks[2]) == [10, 0, 0] and xyz(p.blocks[4]) == [-9, 0, 0]
    p = rd("G1 X10 F1\nG52 X4\nG1 X1\nG52 X0\n")
    assert xyz(p.blocks[1]) == [6, 0, 0] and xyz(p.blocks[3]) == [5, 0, 0]


def test_g28_g30_g53_g54_unknown_positions():
    p = rd("G1 X1 Y2 Z3 F100\nG28 G91 Z0\nG90\nG1 X2 Y3\nG1 Z5\nG1 X3 Y4\n")
    b = p.blocks
    assert math.isnan(b[1].end[2]) and xyz(b[1])[:2] == [1, 2]
    assert b[3].element is None and not b[3].fittable and b[3].motion == "G1"
    assert b[4].element is None and xyz(b[4]) == [2, 3, 5]
    assert b[5].fittable
    p = rd("G1 X1 Y2 Z3 F100\nG28\nG1 X1 Y1 Z1\nG1 X2\n")
    assert np.isnan(p.blocks[1].end).all() and p.blocks[3].fittable
    p = rd("G1 X1 Y2 Z3 F100\nG53 G0 Z0\nG1 Z1\n")
    assert math.isnan(p.blocks[1].end[2]) and p.blocks[1].motion == "G0"
    p = rd("G54\nG1 X1 Y1 Z1 F100\nG55\nG1 X2 Y2 Z2\nG1 X3\n")
    assert xyz(p.blocks[1]) == [1, 1, 1]           # G54 is the default system
    assert np.isnan(p.blocks[2].end).all() and p.blocks[2].state.coord_system == "G55"
    assert not p.blocks[3].fittable and p.blocks[4].fittable
    p = rd("G1 X1 Y1 Z1 F100\nG43 H1 Z10\nG1 X2\nG49\n")
    assert xyz(p.blocks[1]) == [1, 1, 10] and p.blocks[1].element is None
    assert p.blocks[2].fittable and math.isnan(p.blocks[3].end[2])


def test_g10_and_transforms():
    p = rd("G1 X1 Y1 Z1 F10\nG10 L20 P0 X5\nG1 Y2\nG10 L2 P1 Y0\nG10 L2 P2 X0\nG1 X3 Y3\n")
    b = p.blocks
    assert xyz(b[1]) == [5, 1, 1] and b[1].motion is None
    assert b[2].fittable and list(b[2].start[:3]) == [5, 1, 1]
    assert math.isnan(b[3].end[1])                 # P1 = G54 is the active system
    assert xyz(b[4])[0] == 5                       # P2 = G55 is not active
    # polar coordinates: positions unknown when switching, moves not fittable while active
    p = rd("G1 X1 Y1 Z1 F10\nG16\nG1 X10 Y45\nG1 X10 Y90\nG15\nG1 X1 Y1 Z1\nG1 X2\n")
    assert math.isnan(p.blocks[1].end[0])
    assert not p.blocks[3].fittable and p.blocks[3].element is None
    assert p.blocks[6].fittable
    p = rd("G1 X1 Y1 Z1 F10\nG68 X0 Y0 R30\nG1 X2\nG1 X3\nG69\nG1 X4\n")
    assert xyz(p.blocks[1]) == [1, 1, 1]           # X Y of G68 are the centre, not a move
    assert not p.blocks[3].fittable and p.blocks[5].fittable
    assert xyz(rd("G1 X1 Y1 F1\nG51 X0 Y0 P2\n").blocks[1]) == [1, 1, 0]


def test_canned_cycles():
    p = rd("G0 X0 Y0 Z10\nG99 G81 X1 Y1 Z-5 R2 F100\nX2 Y2\nG80\nX5\nG98 G83 X3 Y3 Z-5 R2 Q1\n"
           "G80 G0 Z10\n")
    b = p.blocks
    assert b[1].motion == "G81" and b[1].element is None and not b[1].fittable
    assert xyz(b[1]) == [1, 1, 2]                  # G99: back at R
    assert b[2].motion == "G81" and xyz(b[2]) == [2, 2, 2]
    assert b[3].state.motion == "G0"               # G80: the previous G0 mode again
    assert b[4].motion == "G0" and xyz(b[4]) == [5, 2, 2]
    assert xyz(b[5]) == [3, 3, 2]                  # G98: initial level max(2, 2)
    assert b[6].motion == "G0" and xyz(b[6]) == [3, 3, 10]
    p = rd("G0 X0 Y0 Z10\nG98 G81 X1 Y1 Z-5 R2 F100\nG91 X1\n")
    assert xyz(p.blocks[1]) == [1, 1, 10]
    assert math.isnan(p.blocks[2].end[0])          # incremental cycles: conservative


def test_dwell_and_cutter_compensation():
    p = rd("G1 X1 F100\nG4 P0.5\nG1 X2\nG41 D1 G1 X3\nG1 X4\nG40 G1 X5\nG1 X6\n")
    b = p.blocks
    assert b[1].motion is None and xyz(b[1]) == [1, 0, 0]
    assert b[2].fittable
    assert b[3].state.cutter_comp == "G41" and not b[4].fittable
    assert b[6].fittable


def test_fanuc_dwell_x_is_a_time_not_a_move():
    """qa s7-1: ``G04 X0.5`` (Fanuc / Haas: dwell 0.5 s) does not move X, in G90 or G91; another
    axis word in a dwell block makes that axis unknown instead of guessing."""
    for dist in ("G90", "G91"):
        p = rd(f"{dist} G1 X1 Y1 F100\nG04 X0.5\nG1 X2\n")
        b = p.blocks
        assert b[1].motion is None
        assert xyz(b[1]) == [1, 1, 0]
        assert xyz(b[2]) == ([2, 1, 0] if dist == "G90" else [3, 1, 0])
    b = rd("G1 X1 Y1 Z1 F100\nG4 X1 Z5\nG1 X2 Y2\n").blocks
    assert xyz(b[1])[:2] == [1, 1] and math.isnan(xyz(b[1])[2])


def _block_fields(b):
    el = b.element
    el = None if el is None else (type(el).__name__, np.asarray(getattr(el, "control_points", getattr(el, "p0", 0))).tobytes(),
                                  np.asarray(getattr(el, "knots", 0)).tobytes())
    return (b.index, b.line_no, b.text, tuple((w.letter, w.text, w.value) for w in b.words),
            b.comments, repr(b.state), tuple(b.start), tuple(b.end), b.motion, el, b.fittable,
            b.f_word)


@pytest.mark.parametrize("units", ["G21", "G20"])
def test_plain_g06_2_opening_fast_path_is_the_general_path(monkeypatch, units):
    """Every fitted curve's opening block ``G06.2 P4 K0. X.. F..`` skips the general path
    (interpreter.FAST_OPENINGS): the same blocks, curves, states and errors as through it."""
    from nurbspost.gcode import interpreter

    text = (f"{units} G90 G94\nG0 X1 Y2 Z3\nG1 X1 Y2 Z0 F100\n"
            "N10 G06.2 P4 K0. X1. Y2. Z0. F250.\nK0. X2. Y3.\nK0. X3. Y3. R2.\nK0. X4. Y2.\n"
            "K0.5 X5. Y2.\nK1.\nK1.\nK1.\nK1.\nG1 X6\nG06.2 K0 X6 Y2 Z0\nK0 X7 Y3\nK0 X8 Y3\n"
            "K0 X9 Y2\nK1\nK1\nK1\nK1\nG6.2 P3 K0. X9 Y2 Z0 F300\nK0 X11 Y4\nK0 X12 Y2\n"
            "K1\nK1\nK1\nM30\n")
    taken = []
    opening = interpreter._Interpreter._curve_opening
    monkeypatch.setattr(interpreter._Interpreter, "_curve_opening",
                        lambda self, *a: taken.append(a[1]) or opening(self, *a))
    fast = [_block_fields(b) for b in rd(text).blocks]
    assert taken == [4, 14, 22]                 # the three openings took the fast path
    monkeypatch.setattr(interpreter, "FAST_OPENINGS", False)
    assert [_block_fields(b) for b in rd(text).blocks] == fast
    assert taken == [4, 14, 22]
    for bad in ("G06.2 P4 X1 Y2 Z0\n", "G06.2 P1.5 K0 X1 Y2 Z0\n", "G91\nG06.2 P4 K0 X1\n"):
        errs = []
        for flag in (True, False):
            monkeypatch.setattr(interpreter, "FAST_OPENINGS", flag)
            with pytest.raises(InputError) as exc:
                rd("G21 G90 G94\nG0 X1 Y2 Z0\nG1 X1 F100\n" + bad + "K1\nM30\n")
            errs.append(str(exc.value))
        assert errs[0] == errs[1]


# ---------------------------------------------------------------------------------------------
# fittable and chains
# ---------------------------------------------------------------------------------------------
def test_zero_length_move_is_fittable_and_a_chain_runs_through_it():
    # a repeated point carries no geometry: it must not cut the chain (core.fit_chain fits
    # the distinct points)
    p = rd("G0 X0 Y0\nG1 X1 F100\nG1 X1\nG1 X2\nX3 Y1\nX4\n")
    assert p.blocks[2].motion == "G1" and p.blocks[2].fittable
    assert p.blocks[3].fittable
    (c,) = find_chains(p)
    assert (c.first, c.last) == (1, 5) and c.points.shape == (6, 3)
    assert np.all(c.points[1] == c.points[2])


def test_chain_points_and_feed():
    p = rd("G0 X0 Y0 Z1\nG1 Z0 F50\nG1 X1 F100\nX2 Y1\nX3 Y1\nX4 Y0\nG0 Z5\n")
    ch = find_chains(p)
    assert len(ch) == 1
    c = ch[0]
    assert isinstance(c, Chain) and (c.first, c.last, c.feed) == (2, 5, 100.0)
    assert c.points.shape == (5, 3)
    assert np.allclose(c.points, [[0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0], [4, 0, 0]])
    assert np.all(np.any(np.diff(c.points, axis=0) != 0, axis=1))
    assert find_chains(p, min_points=6) == []
    assert len(find_chains(p, min_points=2)) == 2    # the Z plunge at F50 is a chain of 2


def test_chain_split_at_feed_change_comment_m_code():
    text = ("G1 X.5 Y0 F100\nX1\nX2\nX3\n"       # chain A: blocks 0-3
            "X4 F200\nX5\nX6\n"                  # feed change: chain B starts at block 4
            "X7 F200\nX8\n"                      # same feed repeated: no split
            "(comment)\nX9\nX10\nX11\n"          # comment line ends B; chain C
            "M8\nX12\nX13\nX14\n"                # M code ends C; chain D
            "X15 (tail)\nX16\nX17\nX18\n"        # a comment on a move: not fittable
            "\nX19\nX20\nX21\n")                 # blank line
    p = rd(text)
    got = [(c.first, c.last, c.feed) for c in find_chains(p, min_points=2)]
    # block 0 moves from the assumed origin (nothing stated before it): it starts no chain
    assert got == [(1, 3, 100.0), (4, 8, 200.0), (10, 12, 200.0), (14, 16, 200.0),
                   (18, 20, 200.0), (22, 24, 200.0)]
    c = find_chains(p)[0]
    assert c.points[0].tolist() == [0.5, 0, 0]    # end of block 0, a stated position
    assert c.points[1].tolist() == [1, 0, 0]


def test_chain_feed_none_and_g20_chain_in_mm():
    p = rd("G20\nG1 X0 Y0\nX1\nX2\nX3\n")
    c = find_chains(p)[0]
    assert c.feed is None
    assert np.allclose(c.points[:, 0], [0, 25.4, 50.8, 76.2])


def test_state_copy_per_block_and_read_only_positions():
    p = rd("G1 X1 F100\nG91\nG1 X1\n")
    states = [b.state for b in p.blocks]
    assert len({id(s) for s in states}) == 3
    assert states[0].distance == "G90" and states[2].distance == "G91"
    assert isinstance(states[0], ModalState) and states[0].position.shape == (6,)
    with pytest.raises(ValueError):
        p.blocks[0].end[0] = 5.0
    assert p.blocks[2].start is p.blocks[1].end
    assert ModalState().position.tolist() == [0.0] * 6


# ---------------------------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad, line", [
    ("G1 X1\nX1.2.3\n", 2),
    ("G1 X1\nG1 X-\n", 2),
    ("\n\nG\n", 3),
    ("G1 X1 Y\n", 1),
    ("G1 X1\nG1 X2 @\n", 2),
    ("G1 X1 #1\n", 1),
    ("G1 X1 [2]\n", 1),
    ("G1 X1 Y#\n", 1),
    ("G1 X1 (open\n", 1),
    ("G1 X1 )\n", 1),
    ("G1 X1\nG1 X1 X2\n", 2),
    ("G1 F1 F2\n", 1),
    ("G0 G1 X1\n", 1),
    ("G90 G91\n", 1),
    ("G1 X1 F-5\n", 1),
    ("G1 X" + "9" * 400 + "\n", 1),
    ("X" + "9" * 400 + "\n", 1),
    ("G1 X1\nG1 X1 Y" + "9" * 400 + " Z1\n", 2),
    ("G1 X1\r\nG1 X1.2.3\r\n", 2),
])
def test_malformed_input_errors(bad, line):
    e = err(bad)
    assert e.line == line and e.filename == "t.nc"
    assert str(e).startswith(f"t.nc:{line}: ")
    assert "\n" not in str(e)


def test_error_messages_name_the_problem():
    assert "X1.2.3" in str(err("G1 X1.2.3\n"))
    assert "without a number" in str(err("G1 X-\n"))
    assert "unexpected '#'" in str(err("G1 X1 #1\n"))


# ---------------------------------------------------------------------------------------------
# G06.2
# ---------------------------------------------------------------------------------------------
NURBS = """G21 G90
G1 X0 Y0 Z0 F500
G06.2 P4 K0. X0. Y0. Z0. F600.
K0. X1. Y2. Z0.
(a comment inside the curve)
K0. X3. Y3. Z1. R0.5
K0. X4. Y1.
K0.5 X5. Y0. Z0.
K1.
K1.
K1.
K1.
G01
G1 X6
"""


def test_g06_2_read_back():
    p = rd(NURBS)
    b = p.blocks
    curve_blocks = b[2:12]
    assert [x.motion for x in curve_blocks] == ["G6.2", "G6.2", None] + ["G6.2"] * 7
    assert all(x.element is None for x in curve_blocks[:-1])
    c = b[11].element
    assert isinstance(c, NurbsCurve) and c.degree == 3
    assert c.knots.tolist() == [0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    assert c.control_points.tolist() == [[0, 0, 0], [1, 2, 0], [3, 3, 1], [4, 1, 1], [5, 0, 0]]
    assert c.weights.tolist() == [1, 1, 0.5, 1, 1]
    assert b[2].f_word == 600.0 and b[2].state.feed == 600.0
    assert b[11].start.tolist()[:3] == [0, 0, 0] and xyz(b[11]) == [5, 0, 0]
    assert b[11].state.motion == "G6.2"
    assert not any(x.fittable for x in b[2:13])
    assert b[12].state.motion == "G1" and b[12].motion is None
    assert b[13].fittable and list(b[13].start[:3]) == [5, 0, 0]
    assert np.allclose(c.end, [5, 0, 0])


def test_g06_2_inch_default_order_and_writer_round_trip():
    p = rd("G20\nG06.2 K0 X0 Y0 Z0\nK0 X1 Y0 Z0\nK0 X1 Y1 Z0\nK0 X0 Y1 Z0\n"
           "K1\nK1\nK1\nK1\n")
    c = p.blocks[-1].element
    assert c.degree == 3 and np.allclose(c.control_points[2], [25.4, 25.4, 0])
    from nurbspost.gcode.fanuc import g06_2_blocks

    rng = np.random.default_rng(1)
    pts = np.round(rng.uniform(-50, 50, (7, 3)), 3)
    knots = [0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1]
    w = [1, 1, 0.5, 1, 2, 1, 1]
    curve = NurbsCurve(3, knots, pts, w)
    text = (f"G1 X{pts[0][0]} Y{pts[0][1]} Z{pts[0][2]} F100\n"
            + "\n".join(g06_2_blocks(curve, feed_mm_min=100.0)) + "\nG01\n")
    got = rd(text).blocks[-2].element
    assert np.allclose(got.control_points, pts) and np.allclose(got.knots, knots)
    assert np.allclose(got.weights, w)


@pytest.mark.parametrize("body, line, what", [
    ("G06.2 P4 K0 X0 Y0 Z0\nK0 X1\nK0.5 X2\nK0.2 X3\nK1\nK1\nK1\nK1\n", 4, "non-decreasing"),
    ("G06.2 P4 K0 X0 Y0 Z0\nK0 X1\nK1\nK1\nK1\nK1\n", 6, "at least 4"),
    ("G06.2 P4 K0 X0 Y0 Z0\nX1 Y1\n", 2, "without a knot"),
    ("G06.2 P4 X0 Y0 Z0\n", 1, "without a knot"),
    ("G06.2 P4 K0 X0 Y0 Z0 R0\n", 1, "weight"),
    ("G06.2 P4 K0 X0 Y0 Z0\nK0 X1 R-1\n", 2, "weight"),
    ("G06.2 P1.5 K0 X0 Y0 Z0\n", 1, "order"),
    ("G91 G06.2 P4 K0 X0 Y0 Z0\n", 1, "G91"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK0 X1\nK1\nK1\nX5\n", 5, "outside"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK0 X1\nK1\nK1\nK1\n", 5, "outside"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK0 X1\nK1\nG1 X5\n", 4, "inside"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK0 X1\nK1\nK0 X3\n", 4, "after the closing"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK0 X1 M8\n", 2, "M8"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK0 X1 U5\n", 2, "U inside"),     # A B C are read (five-axis)
    ("G06.2 P2 K0 X0 Y0 Z0 U5\n", 1, "U"),
    ("G06.2 P3 K0 X0 Y0 Z0\nK0 X1\nK0 X2\nK1\n", 4, "unterminated"),
    ("G06.2 P2 K0 X0 Y0 Z0\nK1 X1\nK1\nK0.5\n", 4, "non-decreasing"),
])
def test_g06_2_errors(body, line, what):
    e = err(body)
    assert e.line == line, str(e)
    assert what in str(e)


def test_g06_2_then_new_motion_is_fine():
    p = rd("G06.2 P2 K0 X0 Y0 Z0\nK0 X1\nK1\nK1\nG0 X5\nG06.2 P2 K0 X5 Y0 Z0\nK0 X6\nK1\nK1\n"
           "G1 X7 F10\n")
    assert isinstance(p.blocks[3].element, NurbsCurve)
    assert isinstance(p.blocks[8].element, NurbsCurve)
    assert xyz(p.blocks[9]) == [7, 0, 0]


# ---------------------------------------------------------------------------------------------
# real corpus
# ---------------------------------------------------------------------------------------------
@pytest.mark.skipif(not CORPUS_FILES, reason="corpus not available")
@pytest.mark.parametrize("path", CORPUS_FILES, ids=os.path.basename)
def test_corpus_round_trip(path):
    raw = open(path, "rb").read()
    t0 = time.perf_counter()
    p = read_file(path)
    dt = time.perf_counter() - t0
    n = len(p.blocks)
    print(f"\n{os.path.basename(path)}: {n} lines in {dt:.3f} s ({n / dt / 1000:.0f}k lines/s)")
    assert "".join(b.text for b in p.blocks).encode("utf-8", "surrogateescape") == raw
    assert n == raw.count(b"\n") + (0 if raw.endswith(b"\n") else 1)
    chains = find_chains(p)
    for c in chains:
        # a chain's points are its first block's start and every block's end (zero-length
        # moves repeat a point)
        assert c.points.shape == (c.last - c.first + 2, 3)
        assert np.array_equal(c.points[1:], [p.blocks[i].end[:3] for i in range(c.first, c.last + 1)])
        assert all(p.blocks[i].fittable for i in range(c.first, c.last + 1))


def _flower_mold(p):
    assert p.units == "G20"
    assert sum(b.fittable for b in p.blocks) > 16000
    c = max(find_chains(p), key=lambda c: c.last - c.first)
    assert c.feed == pytest.approx(20 * 25.4)


def _meander(p):
    arcs = [b for b in p.blocks if b.motion in ("G2", "G3")]
    assert len(arcs) == 329 and all(isinstance(b.element, Arc) for b in arcs)


def _impeller(p):
    assert not any(b.fittable for b in p.blocks)          # G93 and rotary axes


def _benchy(p):
    assert not any(b.fittable for b in p.blocks if any(w.letter == "E" for w in b.words))


_CORPUS_CHECKS = {"camotics__flower_mold.nc": _flower_mold, "linuxcnc__51MeanderAve.ngc": _meander,
                  "linuxcnc__impeller-7bl-xyzac.ngc": _impeller,
                  "gcodepreview__benchy.gcode": _benchy}


@pytest.mark.parametrize("name", sorted(_CORPUS_CHECKS))
def test_corpus_content(name):
    """One test per known corpus file: skipped (visibly) when that file is absent, never
    passing without checking."""
    path = os.path.join(CORPUS, name)
    if not os.path.exists(path):
        pytest.skip(f"corpus file {name} not available")
    _CORPUS_CHECKS[name](read_file(path))


# ---------------------------------------------------------------------------------------------
# the fast path agrees with the general path
# ---------------------------------------------------------------------------------------------
def _vec(a) -> tuple:
    return tuple(x if x == x else "nan" for x in a.tolist())


def _summary(b: Block):
    el = b.element
    geo = None
    if el is not None:
        geo = (type(el).__name__, _vec(el.start), _vec(el.end))
        if isinstance(el, Arc):
            geo += (_vec(el.center), el.plane, el.clockwise, el.turns)
    s = b.state
    return (b.index, b.line_no, b.text, b.words, b.comments, b.motion, b.fittable, b.f_word,
            _vec(b.start), _vec(b.end), geo,
            (s.units, s.distance, s.arc_distance, s.plane, s.motion, s.feed_mode, s.feed,
             s.cutter_comp, s.tool_length, s.coord_system, _vec(s.position)))


class _AlwaysCareful:
    """Stands in for the fast tokenizer: every non-blank line takes the careful path."""

    @staticmethod
    def findall(raw):
        return ["\x00"] if raw.strip() else []


SYNTHETIC = (NURBS + "G20\nG1 X1 Y1 F10\nX2 (c)\nG91 X1\nG90 G0 Z1\nG2 X3 Y1 I.5 J0\nX2 Y1 R.5\n"
             "G1 X1 A3\nG93 G1 X2 F1\nG94 F20\nG1 X3\nM3 S100\nG28\nG1 X1 Y1 Z1\nG92 X0\n"
             "G1 X1\nG81 X1 Y1 Z-1 R.1\nX2\nG80\nX3\n/G1 X4\n"
             "G21 G1 X0 Y0 Z0 F100\nG2 X5 Y5 R5\nG3 X0 Y0 R-5\nG1 X5 Y0\nG2 I-5 J0\n"
             "G91 G2 X10 Y0 I5 J0\nG90 G1 X5 Y0 Z0\nG18 G3 X0 Z5 I-5 K0 Y2\nG19 G1 X0 Y0 Z0\n"
             "G2 Y3 Z3 R3\nG17 G1 X2 Y2 Z0\nG90.1 G2 X0 Y0 I0 J2 P2\n"
             "G91.1 G3 X1 Y1 I.5 J.5 F30 (arc)\nX0 Y0 I-.5 J-.5\nM30\nG1 X9\n")


@pytest.mark.parametrize("path", ["<synthetic>"] + CORPUS_FILES, ids=os.path.basename)
def test_fast_path_equals_careful_path(path, monkeypatch):
    from nurbspost.gcode import interpreter

    if path == "<synthetic>":
        text = SYNTHETIC
    else:                     # head and tail of each file keep the test quick
        with open(path, encoding="utf-8", errors="surrogateescape", newline="") as fh:
            lines = fh.read().split("\n")
        text = "\n".join(lines[:8000] + lines[-2000:]) if len(lines) > 10000 else "\n".join(lines)
    fast = read_program(text, "f")
    monkeypatch.setattr(interpreter, "_FAST_TOKEN", _AlwaysCareful)
    careful = read_program(text, "f")
    assert len(fast.blocks) == len(careful.blocks)
    for a, b in zip(fast.blocks, careful.blocks):
        assert _summary(a) == _summary(b)
    assert fast.units == careful.units


# ---------------------------------------------------------------------------------------------
# robustness: arbitrary G-code-like text either reads (and round-trips) or raises InputError
# ---------------------------------------------------------------------------------------------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_PIECES = ["G0", "G1", "G01", "G2", "G3", "G4", "G17", "G18", "G19", "G20", "G21", "G28",
           "G53", "G54", "G55", "G80", "G81", "G83", "G90", "G91", "G90.1", "G91.1", "G92",
           "G92.1", "G93", "G94", "G95", "G98", "G99", "G41", "G40", "G43", "G49", "G16", "G15",
           "G68", "G69", "G6.2", "G06.2", "G10", "G38.2", "G64", "G999", "M3", "M8", "M30",
           "M117", "M84", "X1", "X-2.5", "Y.5", "Z3", "Z-1", "A10", "C-5", "I1", "J-1", "K0",
           "K1", "K.5", "R2", "R-2", "R.5", "P2", "P4", "P1.5", "L2", "L20", "H1", "F100",
           "F-1", "E.5", "S1000", "T1", "N10", "Q1", "(c)", "; c", "%", "/", "X", "X1.2.3",
           "#1", "@", " ", "\t", "\r", "(", ")", "x2", "o100", "sub"]


@settings(max_examples=400, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(st.sampled_from(_PIECES), max_size=6), max_size=25))
def test_arbitrary_programs_read_or_raise_input_error(lines):
    text = "\n".join(" ".join(words) for words in lines)
    try:
        p = read_program(text, "h.nc")
    except InputError as e:
        nl = "\n" if "\n" in text or "\r" not in text else "\r"
        assert 1 <= e.line <= text.count(nl) + 1
        assert "\n" not in str(e)
        return
    assert "".join(b.text for b in p.blocks) == text
    for c in find_chains(p, min_points=2):
        assert np.all(np.isfinite(c.points))
        assert np.all(np.any(np.diff(c.points, axis=0) != 0, axis=1))
    for b in p.blocks:
        b.words  # noqa: B018 - the lazy words must build
        if b.element is not None:
            assert np.all(np.isfinite(b.element.start)) and np.all(np.isfinite(b.element.end))


def test_axis_words_before_any_motion_mode_are_a_rapid():
    # G43 H1 Z50. before any G0/G1 (common in posts): Fanuc powers up in G00
    p = rd("G21 G90\nG43 H1 Z50.\nX1 Y0\nG1 X2 F100\nX3 Y1\nX4 Y3\nX5 Y6\n")
    assert p.blocks[1].motion == "G0" and p.blocks[1].end[2] == 50.0
    assert p.blocks[2].motion == "G0" and not p.blocks[2].fittable
    assert [(c.first, c.last) for c in find_chains(p)] == [(3, 6)]


def test_bare_semicolon_end_of_block_is_no_comment():
    p = rd("G21 G90;\nG0 X0 Y0 Z0;\nG1 X1 Y1 F100;\nX2 Y1.5;\nX3 Y1.8;\nX4 Y1.9 ; note\n")
    assert [b.comments for b in p.blocks[:5]] == [()] * 5 and p.blocks[5].comments == ("note",)
    assert [(c.first, c.last) for c in find_chains(p, min_points=2)] == [(2, 4)]


def test_heidenhain_plain_text_is_named_in_the_error():
    with pytest.raises(InputError, match=r"t\.nc:1: a Heidenhain plain-text"):
        rd("0 BEGIN PGM QA MM\n1 BLK FORM 0.1 Z X+0 Y+0 Z-20\n2 L X+10 Y+5 R0 FMAX\n"
           "3 END PGM QA MM\n")
