"""Other controls' words the reader must follow or refuse to fit across: Sinumerik inch/metric
G70/G700, frames that scale (SCALE/ASCALE) and modal motion words (CT, CIP, ...), Fanuc/Haas
corner words (,R / ,C). qa's session 8 findings s8-1..s8-3."""

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli
from nurbspost.gcode.modal import units_alias
from nurbspost.gcode.reader import read_program


def _arc_lines(n=80, r=20.0, scale=1.0, decimals=3):
    t = np.linspace(0, np.pi / 2, n + 1)[1:]
    return [f"X{scale * r * np.cos(a):.{decimals}f} Y{scale * r * np.sin(a):.{decimals}f}"
            for a in t]


def _program(before, after_lines=(), units="G71"):
    head = ["; sinumerik", f"N10 {units} G90 G17 G54", "N40 G0 X20 Y0 Z1", "N50 G1 Z0 F500"]
    return "\n".join(head[:2] + list(before) + head[2:] + _arc_lines() + list(after_lines)
                     + ["G0 Z5", "M30"]) + "\n"


def _fit(tmp_path, text, *args):
    src = tmp_path / "p.mpf"
    src.write_text(text)
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", *args])
    assert r.exit_code == 0, r.output
    return r.output


@pytest.mark.parametrize("code, units", [("G70", "G20"), ("G700", "G20"), ("G71", "G21"),
                                         ("G710", "G21"), ("G20", "G20")])
def test_sinumerik_units_codes_set_the_units(code, units):
    prog = read_program(f"G21 G90\n{code}\nG1 X1. F10.\n", "u.mpf")
    blk = prog.blocks[-1]
    assert blk.state.units == units
    assert blk.end[0] == pytest.approx(25.4 if units == "G20" else 1.0)


def test_lathe_cycles_g70_g71_are_not_units():
    """``G70 P10 Q20`` (finishing cycle) and ``G71 U1. R.5`` (roughing) keep their codes."""
    assert units_alias("G70", {"P": 10.0, "Q": 20.0}) == "G70"
    assert units_alias("G71", {"U": 1.0, "R": 0.5}) == "G71"
    prog = read_program("G21 G90\nG70 P10 Q20\nG1 X1. F10.\n", "l.nc")
    assert prog.blocks[-1].state.units == "G21"


def test_g70_program_is_fitted_in_inch(tmp_path):
    """An arc written in inch under G70 is measured in inch: the fitted curve's points are
    those of the inch arc (4 decimals), within tol at the machine."""
    text = "\n".join(["G70 G90 G17", "G0 X0.7874 Y0 Z0.04", "G1 Z0 F20."]
                     + _arc_lines(r=0.7874, decimals=4) + ["G0 Z0.2", "M30"]) + "\n"
    out = _fit(tmp_path, text)
    assert "G06.2" in out
    first = next(line for line in out.splitlines() if line.startswith("G06.2"))
    assert "X0.7874" in first           # written in the program's inch, 4 decimals


@pytest.mark.parametrize("frame", ["SCALE X3 Y3", "ASCALE X2 Y2", "TRANSMIT", "DIAMON"])
def test_scaling_frames_stop_the_fit(tmp_path, frame):
    text = _program([frame])
    assert "G06.2" not in _fit(tmp_path, text)
    # without the frame the same chain is fitted
    assert "G06.2" in _fit(tmp_path, _program([]))


@pytest.mark.parametrize("frame, reset", [("SCALE X3 Y3", "SCALE"), ("SCALE X3 Y3", "TRANS"),
                                          ("TRANSMIT", "TRAFOOF"), ("DIAMON", "DIAMOF")])
def test_a_reset_frame_fits_again(tmp_path, frame, reset):
    assert "G06.2" in _fit(tmp_path, _program([frame, reset]))


@pytest.mark.parametrize("frame", ["TRANS X10", "ROT RPL=30", "AMIRROR X0"])
def test_rigid_frames_do_not_stop_the_fit(tmp_path, frame):
    assert "G06.2" in _fit(tmp_path, _program([frame]))


@pytest.mark.parametrize("word", ["CT", "CIP", "ASPLINE", "CSPLINE", "POLY"])
def test_sinumerik_modal_motion_words_are_not_fitted(tmp_path, word):
    """``CT X.. Y..`` then plain ``X.. Y..`` lines are tangent circles on the control: the
    lines after the word stay as written, and G1 restates linear moves."""
    lines = _arc_lines()
    text = "\n".join(["G71 G90 G17", "G0 X20 Y0 Z1", "G1 Z0 F500", f"{word} {lines[0]}"]
                     + lines[1:] + ["G0 Z5", "M30"]) + "\n"
    out = _fit(tmp_path, text)
    assert "G06.2" not in out
    assert out == text
    prog = read_program(text, "w.mpf")
    assert not any(b.fittable for b in prog.blocks[4:])
    again = read_program(text.replace(f"{word} ", "G1 "), "w.mpf")
    assert sum(b.fittable for b in again.blocks[4:]) == len(lines) - 1


def _corner_program(word):
    t = np.linspace(0, np.pi / 2, 61)
    a = [f"X{20 * np.cos(x):.3f} Y{20 * np.sin(x):.3f}" for x in t[1:]]
    b = [f"X{-5 - 15 * np.sin(x):.3f} Y{20 - 15 + 15 * np.cos(x):.3f}" for x in t[1:]]
    lines = (["G21 G90 G17", "G0 X20. Y0. Z1.", "G1 Z0. F500."] + a[:-1]
             + [f"X-0.1 Y20. {word}", "X-5. Y20."] + b + ["G0 Z5.", "M30"])
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("word", [",R2.", ",C1.", ", R 0.5"])
def test_corner_words_keep_the_corner_and_the_next_move(tmp_path, word):
    """``X.. Y.. ,R2.`` rounds the corner at its end on the control: that line and the next
    move stay as written (no curve touches them); the arcs before and after are fitted."""
    text = _corner_program(word)
    prog = read_program(text, "c.nc")
    corner = next(b for b in prog.blocks if "," in b.text)
    after = prog.blocks[corner.index + 1]
    assert not corner.fittable and not after.fittable
    assert tuple(corner.end[:2]) == (-0.1, 20.0)
    assert prog.blocks[after.index + 1].fittable
    out = _fit(tmp_path, text).splitlines()
    assert out.count("G01") >= 1 and sum(line.startswith("G06.2") for line in out) == 2
    i = out.index(f"X-0.1 Y20. {word}")
    assert out[i + 1] == "X-5. Y20."


def test_corner_angle_word_is_not_followed():
    """``,A45.`` gives the end point by an angle: the reader does not follow it (the line is
    kept as controller language, every axis unanchored after it)."""
    prog = read_program("G21 G90\nG1 X0 Y0 F100\nX10. ,A45.\nX20. Y10.\n", "a.nc")
    assert prog.blocks[2].element is None
    assert not prog.blocks[3].fittable


@pytest.mark.parametrize("line, z", [("G1 Z - 0 . 5 F300", -0.5), ("G 1 Z -0 . 5 F300", -0.5),
                                     ("G1 X 0 . 1 5 Z-1 F300", -1.0)])
def test_blanks_inside_numbers_are_read(line, z):
    """LinuxCNC and Fanuc ignore blanks inside a word (qa s8-4); a line with them is read as
    without them (and kept as written)."""
    prog = read_program(f"G21 G90\nG0 X0 Y0 Z1\n{line}\n", "s.ngc")
    blk = prog.blocks[-1]
    assert blk.end[2] == pytest.approx(z)
    assert blk.text == line + "\n"
    if "X" in line:
        assert blk.end[0] == pytest.approx(0.15)


def test_blanks_do_not_hide_a_real_error():
    from nurbspost.core.errors import InputError
    with pytest.raises(InputError, match="s.ngc:2"):
        read_program("G21\nG1 X1..2\n", "s.ngc")


def test_grbl_dollar_commands_pass_through_and_unanchor(tmp_path):
    """``$H`` (homing), ``$X``, ``$J=..`` (qa s8-5) are kept as written; the moves right after
    ``$H`` are not fitted until the axes are stated again."""
    text = ("$H\n$X\nG21 G90\nG0 X20 Y0 Z1\nG1 Z0 F500\n" + "\n".join(_arc_lines()) +
            "\n$J=G91 X10 F100\nG0 Z5\nM30\n")
    out = _fit(tmp_path, text)
    assert out.splitlines()[:2] == ["$H", "$X"]
    assert "$J=G91 X10 F100" in out.splitlines()
    assert "G06.2" in out
    prog = read_program("G21 G90\nG0 X0 Y0 Z1\n$H\nG91 G1 X1 F100\nX1\n", "d.nc")
    assert not any(b.fittable for b in prog.blocks)


@pytest.mark.parametrize("statement", ["N12 G64 SOFT", "G61 FFWON", "G1 G64 SOFT",
                                       "N5 G90 G17 G64 SOFT"])
def test_statement_lines_with_path_codes_do_not_stop_the_fit(tmp_path, statement):
    """qa s8-6: ``N12 G64 SOFT`` (an NX/hyperMILL Sinumerik header) left the path mode
    undecided, and nothing of the program was fitted."""
    assert "G06.2" in _fit(tmp_path, _program([statement]))


def test_statement_line_units_are_applied_but_not_under_control_flow():
    prog = read_program("G21 G90\nG700 SOFT\nG1 X1 F10\n", "u.mpf")
    assert prog.blocks[-1].state.units == "G20"
    assert prog.blocks[-1].end[0] == pytest.approx(25.4)
    from nurbspost.gcode.interpreter import _Interpreter
    it = _Interpreter("c.mpf")
    blocks = list(it.blocks(["G21 G90\n", "IF R1==1 G91\n", "G1 X1 F10\n"]))
    assert "distance" in it.undecided and not blocks[-1].fittable


# --- branches and loops (qa s8-9) ------------------------------------------------------------
_BRANCHES = {
    "linuxcnc": ("o100 if [#1 EQ 1]", "o100 endif"),
    "sinumerik": ("IF R1==1", "ENDIF"),
    "fanuc_goto": ("IF [#1 EQ 0] GOTO 100", "N100"),
    "sinumerik_goto": ("IF R1==0 GOTOF LBL1", "LBL1:"),
    "fanuc_while": ("WHILE [#1 LT 2] DO1", "END1"),
    "linuxcnc_while": ("o101 while [#1 LT 2]", "o101 endwhile"),
    "linuxcnc_do": ("o102 do", "o102 while [#1 LT 2]"),
}


def _branch_program(open_line, close_line, inside, after=""):
    return "\n".join(["G21 G17 G90 G94", "#1=0", "G0 X20 Y0 Z1", "G1 Z0 F500", open_line, inside,
                      close_line] + ([after] if after else []) + _arc_lines() + ["G0 Z5", "M30"]) + "\n"


@pytest.mark.parametrize("kind", sorted(_BRANCHES))
@pytest.mark.parametrize("inside", ["F3000", "G91"])
def test_a_mode_set_in_a_branch_is_undecided_after_it(tmp_path, kind, inside):
    """qa s8-9: ``F3000`` or ``G91`` inside an IF (or a loop, or between a GOTO and its
    target) may not run: the chain after the join was fitted at F3000 / in G90 where the control
    runs F500 / G91. Nothing is fitted until a plain block states the mode again."""
    text = _branch_program(*_BRANCHES[kind], inside)
    assert "G06.2" not in _fit(tmp_path, text)
    restate = "G1 F500" if inside == "F3000" else "G90"
    assert "G06.2" in _fit(tmp_path, _branch_program(*_BRANCHES[kind], inside, restate))


@pytest.mark.parametrize("kind", sorted(_BRANCHES))
def test_nothing_inside_a_branch_is_fitted_and_the_join_resumes(tmp_path, kind):
    open_line, close_line = _BRANCHES[kind]
    body = _arc_lines()
    text = "\n".join(["G21 G17 G90 G94", "#1=0", "G0 X20 Y0 Z1", "G1 Z0 F500", open_line]
                     + body + [close_line, "G0 Z5", "M30"]) + "\n"
    prog = read_program(text, "b.nc")
    assert not any(b.fittable for b in prog.blocks[5:5 + len(body)])
    assert _fit(tmp_path, text) == text
    # the same lines without the structure are fitted
    plain = text.replace(open_line + "\n", "").replace(close_line + "\n", "")
    assert "G06.2" in _fit(tmp_path, plain)


def test_a_loop_closed_by_a_jump_back_is_a_branch():
    """``N100`` .. ``IF [#1 LT 2] GOTO 100``: the body between the target and the jump back
    runs again with the modes it left (Sinumerik ``LOOP1:`` .. ``GOTOB LOOP1`` alike)."""
    for target, jump in (("N100", "IF [#1 LT 2] GOTO 100"), ("LOOP1:", "IF R1<2 GOTOB LOOP1")):
        text = "\n".join(["G21 G17 G90 G94", "G0 X20 Y0 Z1", "G1 Z0 F500", target]
                         + _arc_lines() + ["F3000", jump] + _arc_lines() + ["M30"]) + "\n"
        blocks = read_program(text, "l.nc").blocks
        body = [b for b in blocks[4:4 + 80]]
        assert not any(b.fittable for b in body)
        # after the loop F3000 is undecided (it ran, or not): the second arc is not fitted
        assert not any(b.fittable for b in blocks[4 + 82:])


@pytest.mark.parametrize("prefix", ["G90 G1", "G17 G01", "G1 G94", "G1 G40", "G21 G1", "G54 G1"])
def test_lines_that_restate_modes_in_force_are_fitted(tmp_path, prefix):
    """qa s8: posts that write ``G90``/``G17`` on every block had no chain fitted. A block whose
    extra G words repeat the modes in force is as simple as a plain G1."""
    lines = ["G21 G17 G90 G94 G40 G54", "G0 X20 Y0 Z1", "G1 Z0 F500"]
    lines += [f"{prefix} {xy}" for xy in _arc_lines()] + ["G0 Z5", "M30"]
    text = "\n".join(lines) + "\n"
    out = _fit(tmp_path, text)
    assert "G06.2" in out
    r = CliRunner().invoke(cli, ["verify", str(tmp_path / "p.mpf"), "-"], input=out)
    assert r.exit_code == 0, r.output


@pytest.mark.parametrize("prefix, head", [("G91 G1", "G90"), ("G18 G1", "G17"),
                                          ("G1 G93", "G94"), ("G20 G1", "G21")])
def test_lines_that_change_a_mode_are_not_simple(prefix, head):
    from nurbspost.gcode.rules import restates_only
    from nurbspost.gcode.tokens import _careful_tokens

    prog = read_program(f"G21 G17 G90 G94\nG0 X0 Y0 Z0\n{head}\n", "m.nc")
    tk = _careful_tokens(f"{prefix} X1 Y1", 4, "m.nc")
    assert not restates_only(tk, tk.gcodes, prog.blocks[-1].state)
    assert restates_only(_careful_tokens("G90 G1 X1 Y1 F10 N5", 4, "m.nc"),
                         ["G90", "G1"], prog.blocks[-1].state)


def test_a_section_repeat_opens_no_branch():
    """Sinumerik ``REPEAT LBL1 P=2`` runs lines already read again (no UNTIL follows): the
    program after it is read as before, not as an endless branch; a bare ``REPEAT`` opens a
    loop that ``UNTIL`` closes."""
    from nurbspost.gcode.interpreter import _Interpreter

    for lines, open_after in ((["REPEAT LBL1 P=2"], False), (["REPEAT"], True),
                              (["REPEAT", "UNTIL R1>2"], False)):
        it = _Interpreter("r.mpf")
        list(it.blocks(["G21 G90\n"] + [f"{s}\n" for s in lines] + ["G1 X1 F10\n"]))
        assert bool(it.branches) == open_after, lines
