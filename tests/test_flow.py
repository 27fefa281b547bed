"""Where the reader cannot follow the control (gcode/flow.py): calls, control flow, jump targets,
block delete and a start the program never states leave their lines as written, and the
fitted program does what the original does however the control runs it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nurbspost.gcode.flow import file_jump_targets, jump_targets
from nurbspost.gcode.interpreter import split_lines
from nurbspost.gcode.reader import read_blocks, read_items, read_program
from nurbspost.gcode.runs import expand
from nurbspost.pipeline.fit import fit_path
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.verify import verify_texts
from test_runs import _diff

TOL = 0.005


def _arc(n=60, r=20.0, a0=0.0, a1=math.pi / 2, cx=0.0, cy=0.0, fmt="G1 X{x:.3f} Y{y:.3f}",
         relative=False):
    a = np.linspace(a0, a1, n)
    p = np.c_[cx + r * np.cos(a), cy + r * np.sin(a)]
    if relative:
        d = np.diff(np.round(p, 3), axis=0)
        return [fmt.format(x=x, y=y) for x, y in d]
    return [fmt.format(x=x, y=y) for x, y in p[1:]]


def _fit(tmp_path, text, name="in.nc"):
    src = tmp_path / name
    src.write_text(text)
    out = tmp_path / ("out_" + name)
    fit_path(str(src), str(out), FitOptions(tol=TOL))
    return out.read_text()


def _first_curve_start(out):
    lines = out.splitlines()
    k = next(i for i, s in enumerate(lines) if s.startswith("G06.2"))
    return lines, k


def test_jump_targets_found_in_any_case_and_in_pieces(tmp_path):
    text = ("N10 G1 X1\nIF [#1 GT 2] GOTO 600\nm99 p20\nM98 P100 H30\ngo to 7\nM97P5\nM9\n"
            "(go home)\nM099 P8\nN40 G1 X2\n")
    assert sorted(jump_targets(text)) == [5, 7, 8, 20, 30, 600]
    f = tmp_path / "j.nc"
    f.write_text(text * 3)
    assert file_jump_targets(f) == jump_targets(text)
    assert jump_targets("G1 X1 Y2\nM9\nM30\n") == frozenset()


def test_two_d_program_never_stating_z_still_fits(tmp_path):
    # Z is never given (unanchored) but never moves: the curve leaves it out
    text = "G21 G90 G94\nG1 X20 Y0 F300\n" + "\n".join(_arc()) + "\nM30\n"
    out = _fit(tmp_path, text)
    assert "G06.2" in out and " Z" not in out


@pytest.mark.parametrize("head", ["G21 G91 G94 G17\nG1 F300\n",            # a G91 program
                                  "G21 G90 G94\nG1 X20 Y0 F300\nM98 P2000\nG91\n",
                                  "G21 G90 G94\nG1 X20 Y0 F300\no100 call\nG91\n"])
def test_incremental_moves_from_an_unknown_point_stay_g01(tmp_path, head):
    text = head + "\n".join(_arc(fmt="G1 X{x:.3f} Y{y:.3f}", relative=True)) + "\nM30\n"
    assert _fit(tmp_path, text) == text


@pytest.mark.parametrize("call", ["M98 P2000", "G65 P9010 A1.", "o<probe> call", "M99",
                                  "O2000", "T2 M06"])
def test_first_move_after_a_call_or_jump_stays(tmp_path, call):
    arc = _arc()
    text = ("G21 G90 G94\nG1 X20 Y0 Z-1 F300\n" + call + "\n" + arc[0] + "\n"
            + "\n".join(arc[1:]) + "\nM30\n")
    out = _fit(tmp_path, text)
    lines, k = _first_curve_start(out)
    i = lines.index(call)
    # the first move after the call stays, and the curve starts where it ended
    assert lines[i + 1] == arc[0] and k == i + 2
    x, y = (float(w[1:]) for w in arc[0].split()[1:3])
    assert f"X{x:g}" in lines[k].replace(".000", "") or f"X{x}" in lines[k]
    assert " Z" not in lines[k]            # Z unknown after the call, constant: not written


def test_a_jump_target_keeps_its_line_and_number(tmp_path):
    arc = _arc(120)
    body = [f"N{100 + 10 * i} {s}" for i, s in enumerate(arc)]
    text = ("G21 G90 G94\nG1 X20 Y0 F300\n" + "\n".join(body[:8]) + "\nGOTO 600\n"
            + "\n".join(body[8:]) + "\nM30\n")
    target = body[50]
    text = text.replace(body[50].split()[0] + " ", "N600 ", 1)
    out = _fit(tmp_path, text)
    assert "N600 " + target.split(" ", 1)[1] in out.splitlines()
    assert "G06.2" in out
    # the whole-program reader finds the target too
    prog = read_program(text, "t.nc")
    blk = next(b for b in prog.blocks if b.text.startswith("N600"))
    assert not blk.fittable


def _switch(text, on):
    """The program as the control runs it with the block-delete switch on or off."""
    out = []
    for s in split_lines(text):
        if s.lstrip().startswith("/"):
            if on:
                continue
            s = s.replace("/", "", 1)
        out.append(s)
    return "".join(out)


@pytest.mark.parametrize("deleted", [
    ["/G1 X{x:.3f} Y{y:.3f}"],                   # optional moves
    ["/G1 X{x:.3f} Y{y:.3f} F900"],              # ... with a feed: undecided until F again
    ["/G0 X{x:.3f} Y{y:.3f}"],                   # a rapid: the motion mode undecided
])
def test_block_delete_either_way_the_switch_is(tmp_path, deleted):
    arc = _arc(150)
    mid = _arc(150, fmt=deleted[0])[40:60]
    text = ("G21 G90 G94\nG1 X20 Y0 F300\n" + "\n".join(arc[:40]) + "\n" + "\n".join(mid)
            + "\n" + "\n".join(arc[60:100]) + "\nG1 F300\n" + "\n".join(arc[100:])
            + "\nM30\n")
    out = _fit(tmp_path, text)
    assert out.count("G06.2") >= 2 and len(out.splitlines()) < len(text.splitlines())
    for on in (False, True):
        v = verify_texts(_switch(text, on), _switch(out, on), TOL)
        assert v.ok, (on, v.max_deviation_mm)


def test_reader_paths_agree_with_targets_and_calls():
    arc = _arc(80)
    # a forward jump to N12: the lines it may skip (N10, N11) are a branch (flow.control_flow)
    text = ("N1 G21 G90 G94\nN2 G1 X20 Y0 F300\nIF [#1 EQ 1] GOTO 12\n"
            + "\n".join(f"N{10 + i} {s}" for i, s in enumerate(arc[:30]))
            + "\nM98 P12\n" + "\n".join(f"N{100 + i} {s}" for i, s in enumerate(arc[30:]))
            + "\nG91\nG1 X1 Y1\nX1\nG90\n/G1 X3 Y4\nX5 Y5\nX6 Y6\nM30\n")
    targets = jump_targets(text)
    assert targets == {12}
    ref = list(read_blocks(split_lines(text), "t.nc", targets))
    lines = split_lines(text)
    for size in (None, 5, 33):
        chunks = [text] if size is None else ["".join(lines[i:i + size])
                                              for i in range(0, len(lines), size)]
        got = list(expand(read_items(chunks, "t.nc", targets)))
        assert len(got) == len(ref)
        for a, b in zip(ref, got):
            assert _diff(a, b) is None, (a.line_no, _diff(a, b), a.text)
    fittable = {b.text.strip() for b in ref if b.fittable}
    assert "N10 " + arc[0] not in fittable          # the jump may skip it
    assert "N12 " + arc[2] not in fittable          # a target
    assert "N13 " + arc[3] in fittable              # the branch joined at N12
    assert "N100 " + arc[30] not in fittable        # the first move after the call
    assert "N101 " + arc[31] in fittable
    assert "G1 X1 Y1" in fittable          # G91 after absolute moves anchored X and Y again
    assert "X5 Y5" not in fittable and "X6 Y6" in fittable     # after the / block


# ---------------------------------------------------------------------------------------------
# controller-language lines (Sinumerik): passed through, read like commands
# ---------------------------------------------------------------------------------------------
SIEMENS_LINES = ['N20 T="EM6" D1', "N60 CYCLE832(0.005,_FINISH,1)", 'N110 MSG("FINISH")',
                 "N80 SOFT", "R1=5", "N5 DEF REAL R", "IF R1>5 GOTOF LBL1", "LBL1:",
                 'WORKPIECE(,"",,"BOX",0,0,-50,-80,0,0,100,100)', "TRANS X10", "RET"]


def test_language_line_unanchors_every_axis():
    # X=R1 moves X to a value the reader cannot know: the first move after it is not fitted
    # (it changes X, unanchored); fitting resumes once X and Y are stated absolutely
    text = ("G21 G90 G94\nG1 X20 Y0 Z0 F300\n" + "\n".join(_arc()) + "\n"
            "G1 X=R1\n" + "\n".join(_arc(a0=0.1)) + "\nM30\n")
    blocks = read_program(text).blocks
    k = next(i for i, b in enumerate(blocks) if b.text.startswith("G1 X=R1"))
    assert not blocks[k].fittable and not blocks[k + 1].fittable
    assert all(b.fittable for b in blocks[k + 2:-1])
    plain = read_program(text.replace("G1 X=R1", "G1 X5")).blocks
    assert plain[k + 1].fittable                 # the same move after a plain X word fits


def test_assigned_numbers_read_as_words():
    prog = read_program("G21 G90\nG1 X=10 Y=-2.5 F=1000\n")
    b = prog.blocks[1]
    assert list(b.end[:2]) == [10.0, -2.5] and b.state.feed == 1000.0


def test_language_line_feed_or_mode_left_undecided_until_stated(tmp_path):
    arc = "\n".join(_arc(fmt="X{x:.3f} Y{y:.3f}"))
    # F=R2: the feed is unknown; nothing is fitted until an F word states it
    text = "G21 G90 G94\nG1 X20 Y0 Z0 F300\nG1 F=R2\n" + arc + "\nM30\n"
    assert not any(b.fittable for b in read_program(text).blocks[3:])
    text2 = "G21 G90 G94\nG1 X20 Y0 Z0 F300\nG1 F=R2\nG1 X20 Y0 F400\n" + arc + "\nM30\n"
    assert sum(b.fittable for b in read_program(text2).blocks[4:]) > 30
    # G0 SUPA Z0: the motion mode is G0 afterwards (modal X Y lines are rapids)
    text3 = "G21 G90 G94\nG1 X20 Y0 Z0 F300\nG0 SUPA Z0\n" + arc + "\nM30\n"
    blocks = read_program(text3).blocks
    assert blocks[3].state.motion == "G0" and not any(b.fittable for b in blocks[3:])


def test_mcall_makes_moves_cycle_calls_until_bare_mcall(tmp_path):
    holes = "\n".join(f"X{x:.3f} Y{y:.3f}" for x, y in
                      (np.c_[20 * np.cos(np.linspace(0, 1.5, 60)),
                             20 * np.sin(np.linspace(0, 1.5, 60))]))
    text = ("G21 G90 G94\nG0 X20 Y0 Z5\nG1 F300\nMCALL CYCLE81(10,0,2,-5)\n" + holes
            + "\nMCALL\nG1 X20 Y0 Z0\n" + "\n".join(_arc()) + "\nM30\n")
    out = _fit(tmp_path, text)
    lines = out.splitlines()
    k = lines.index("MCALL")
    assert "G06.2" not in "\n".join(lines[:k])   # the drilling positions stay
    assert "G06.2" in "\n".join(lines[k:])       # after the bare MCALL the arc fits
    assert verify_texts(text, out, TOL).ok


def test_bare_l_number_is_a_sinumerik_call():
    text = ("G21 G90 G94\nG1 X20 Y0 Z0 F300\n" + "\n".join(_arc()) + "\n"
            "L100\n" + "\n".join(_arc(a0=0.1)) + "\nM30\n")
    blocks = read_program(text).blocks
    k = next(i for i, b in enumerate(blocks) if b.text.startswith("L100"))
    assert not blocks[k + 1].fittable
    plain = read_program(text.replace("L100", "(L100)")).blocks
    assert plain[k + 1].fittable


def test_malformed_lines_still_errors():
    from nurbspost.core.errors import InputError
    for bad in ("G1 X-\n", "G1 X1 #1\n", "G1 X1 @\n", "G1 X1.2.3\n"):
        with pytest.raises(InputError):
            read_program(bad)


@pytest.mark.parametrize("fmt", ["g06.2", "g5", "g5.2", "bspline"])
def test_classic_mac_line_endings_kept_in_every_format(tmp_path, fmt):
    # a CR-only file: every output line ends with the program's own '\r' (qa finding, session 5)
    text = "G21 G90 G94\rG1 X20 Y0 Z0 F300\r" + "\r".join(_arc()) + "\rM30\r"
    src = tmp_path / "mac.nc"
    src.write_bytes(text.encode())
    out = tmp_path / "out.nc"
    fit_path(str(src), str(out), FitOptions(tol=TOL, format=fmt))
    data = out.read_bytes().decode()
    assert "\n" not in data and data.endswith("M30\r")
    assert len(data.split("\r")) < len(text.split("\r"))     # something was fitted
    assert verify_texts(text, data, TOL).ok


MACRO_LINES = ["#101=5.", "#<depth> = -2", "G1 X#101 Y[#102*2]", "IF [#1 GT 2] GOTO 600",
               "WHILE [#1 LT 5] DO1", "END1",
               # qa s7-2: a signed variable or expression as an axis value
               "G1 Z-#101 F300.", "G1 X-[#1] Y+#2", "G1 X+#<_a>"]


@pytest.mark.parametrize("line", SIEMENS_LINES + MACRO_LINES)
def test_language_lines_pass_through_and_fitting_resumes(tmp_path, line):
    # a forward jump skips the lines up to its label (a branch, flow.control_flow): here none
    label = {"IF R1>5 GOTOF LBL1": "\nLBL1:", "IF [#1 GT 2] GOTO 600": "\nN600",
             "WHILE [#1 LT 5] DO1": "\nEND1"}.get(line, "")
    text = ("G21 G90 G94\nG0 X0 Y0 Z5\n" + line + label + "\nG1 X20 Y0 Z0 F300\n"
            + "\n".join(_arc()) + "\nM30\n")
    out = _fit(tmp_path, text)
    assert line in out.splitlines()
    assert out.count("G06.2") >= 1               # the arc after the line is fitted
    blocks = read_program(text).blocks
    assert not blocks[3 + bool(label)].fittable   # the first move after it starts unanchored
    assert verify_texts(text, out, TOL).ok


@pytest.mark.parametrize("line,restate", [
    ("G1 X20 Y0 F#1", "G1 X{x:.3f} Y{y:.3f} F300"), ("G1 X20 Y0 F[#1*2]", "G1 X{x:.3f} Y{y:.3f} F300"),
    ("F#<_f>", "G1 X{x:.3f} Y{y:.3f} F300"), ("G#1 X20 Y0", None), ("G[#1] X20 Y0", None)])
def test_feed_or_g_code_from_a_parameter_is_undecided(tmp_path, line, restate):
    """qa s7-4/s7-5: ``F#1`` sets a feed the reader does not know and ``G#1`` any mode: the
    long run after them is not fitted (it was, at the old feed / as G1 where the control
    runs G0) until a plain block states the feed; after ``G#1`` nothing is (every mode of
    MODES_OF_A_G_VALUE would have to be restated)."""
    arc = _arc(120)
    text = ("#1=1\nG21 G90 G94 G17\nG0 X20 Y0 Z5\nG1 Z0 F300\n" + line + "\n"
            + "\n".join(arc) + "\nM30\n")
    out = _fit(tmp_path, text)
    assert "G06.2" not in out and out == text
    if restate is not None:
        arc2 = _arc(120, a0=math.pi / 2, a1=math.pi)
        again = text.replace("M30\n", restate.format(x=-0.0, y=20.0) + "\n" + "\n".join(arc2)
                             + "\nM30\n")
        assert "G06.2" in _fit(tmp_path, again, "again.nc")


def test_iso_colon_program_number_is_a_program_start(tmp_path):
    """qa: ISO code writes the program number ``:1000`` for ``O1000``: read as a program start
    (axes unanchored), not an error; the chain after it is fitted once anchored."""
    text = ("%\n:1000 (PART)\nG21 G90 G94 G17\nG0 X20 Y0 Z5\nG1 X20 Y0 Z0 F300\n"
            + "\n".join(_arc()) + "\nM30\n%\n")
    out = _fit(tmp_path, text)
    assert out.splitlines()[:2] == ["%", ":1000 (PART)"]
    assert "G06.2" in out and verify_texts(text, out, TOL).ok
    assert read_program(text).blocks[1].text == ":1000 (PART)\n"


def _main_and_sub(body_head):
    return ("O2000\nG21 G90 G94 G17\nG0 X0 Y0 Z5\nM98 P2001\nG52 X40 Y0\nM98 P2001\nM30\n"
            "O2001 (SUB)\n" + body_head + "G1 X20 Y0 Z0 F300\n" + "\n".join(_arc())
            + "\nM99\n")


@pytest.mark.parametrize("on,off,fitted_after_off", [
    ("G51 X0 Y0 P3.", "G50", True), ("G16", "G15", True), ("G51 X0 Y0 I2. J1.", "G50", True),
    ("G66 P9000", "G67", False), ("G68 X0 Y0 R30.", None, True), ("G51.1 X0", None, True)])
def test_subprogram_called_under_a_transform_is_not_fitted(tmp_path, on, off, fitted_after_off):
    """qa s7-3: a body after M30 called under scaling / polar / a modal macro runs under it on
    the control, so it is fitted only from where it states that mode off itself; rotation and
    mirroring keep distances and leave the body fitted."""
    body = "G90 G0 X20 Y0\nG1 X20 Y0 Z0 F300\n" + "\n".join(_arc()) + "\n"
    main = f"O2000\nG21 G90 G94 G17\nG0 X0 Y0 Z5\n{on}\nM98 P2001\nG69 G50 G15 G50.1 G67\nM30\n"
    text = main + "O2001 (SUB)\n" + body + "M99\n"
    out = _fit(tmp_path, text)
    assert ("G06.2" in out) == (off is None)
    assert verify_texts(text, out, TOL).ok
    if off is not None:
        text2 = main + f"O2001 (SUB)\n{off}\n" + body + "M99\n"
        assert ("G06.2" in _fit(tmp_path, text2, "off.nc")) == fitted_after_off


def test_subprogram_after_m30_is_fitted_once_it_states_its_modes(tmp_path):
    text = _main_and_sub("G90 G0 X20 Y0\n")
    out = _fit(tmp_path, text)
    lines = out.splitlines()
    k = lines.index("O2001 (SUB)")
    assert "G06.2" in "\n".join(lines[k:]) and lines[:k] == text.splitlines()[:k]
    assert verify_texts(text, out, TOL).ok
    # the body does not state G90: the caller's distance mode is unknown, nothing is fitted
    bare = _main_and_sub("G0 X20 Y0\n")
    assert _fit(tmp_path, bare, "bare.nc") == bare
    # lines after M30 stay leniently read: a malformed one is kept, not an error
    odd = _main_and_sub("G90 G0 X20 Y0\nX1.2.3 ??\n")
    assert "X1.2.3 ??" in _fit(tmp_path, odd, "odd.nc")
