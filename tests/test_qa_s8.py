"""QA regression tests (session 8): bugs found by the independent checker (qa) and fixed by
their owners. Each test checks the written bytes and exit codes itself."""

import re

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli


def _fit(tmp_path, lines, *args, name="p.nc"):
    src = tmp_path / name
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", *args])
    return r


def _noisy_sine(scale=1.0, decimals=3):
    """801 points of a sine with 2 um noise (times ``scale``): a fit that uses the tolerance."""
    rng = np.random.default_rng(8)
    x = np.linspace(0, 40, 801)
    y = 3 * np.sin(x / 4) + 0.002 * rng.standard_normal(x.size)
    return [f"X{a * scale:.{decimals}f} Y{b * scale:.{decimals}f}" for a, b in zip(x, y)][1:]


@pytest.mark.parametrize("units", ["G70", "G700"])
def test_a_sinumerik_inch_program_is_fitted_in_inch(tmp_path, units):
    """10:28 qa FINDING s8-1: Sinumerik ``G70`` / ``G700`` (inch) was ignored: the chain after
    it was fitted as mm (tol 0.005 in program units = 0.127 mm at the machine) and written at
    3 decimals. The program fitted under G70/G700 is the one fitted under G20, byte for byte
    apart from that line."""
    pts = _noisy_sine(1 / 25.4, 4)
    head = ["; sinumerik", "N10 G90 G17 G54", "N20 T=\"BALL6\"", "N30 M6"]
    tail = ["N40 G0 X0 Y0 Z.1", "N50 G1 Z0 F20"] + pts + ["G0 Z.2", "M30"]
    a = _fit(tmp_path, head + [units] + tail, name="a.mpf")
    b = _fit(tmp_path, head + ["G20"] + tail, name="b.mpf")
    assert a.exit_code == 0 and b.exit_code == 0, (a.output, b.output)
    assert any(s.startswith("G06.2") for s in b.output.splitlines())
    assert a.output.replace(f"\n{units}\n", "\nG20\n", 1) == b.output


@pytest.mark.parametrize("frame", ["ASCALE X3 Y3", "SCALE X3 Y3"])
def test_a_sinumerik_scale_frame_stops_the_fit(tmp_path, frame):
    """10:28 qa FINDING s8-2: ``ASCALE X3 Y3`` / ``SCALE X3 Y3`` (a programmable frame that
    scales the path) was ignored: the curve, 4.96 um off in program space, was 14.9 um off at
    the machine. Under the frame the chain stays as written; without it, it is fitted."""
    pts = _noisy_sine()
    head = ["; sinumerik", "N10 G71 G90 G17 G54", "N35 CYCLE832(0.005,_FINISH,1)"]
    tail = ["N40 G0 X0 Y0 Z1", "N50 G1 Z0 F500"] + pts + ["G0 Z5", "M30"]
    lines = head + [frame] + tail
    r = _fit(tmp_path, lines, name="s.mpf")
    assert r.exit_code == 0, r.output
    assert r.output.splitlines() == lines
    plain = _fit(tmp_path, head + tail, name="t.mpf")
    assert any(s.startswith("G06.2") for s in plain.output.splitlines())


def _quarter(n=60, r=20.0):
    t = np.linspace(0, np.pi / 2, n)
    return [f"X{r * np.cos(a):.3f} Y{r * np.sin(a):.3f}" for a in t[1:]]


def _half_after(n=60, r=20.0):
    t = np.linspace(np.pi / 2, np.pi, n)
    return [f"X{r * np.cos(a):.3f} Y{r * np.sin(a):.3f}" for a in t[1:] if r * np.cos(a) < -5.01]


@pytest.mark.parametrize("word", [",R2.", ",C1."])
def test_a_fanuc_corner_word_is_kept_not_refused(tmp_path, word):
    """10:28 qa FINDING s8-3: ``X-0.1 Y20.0 ,R2.`` (Fanuc/Haas corner rounding, ``,C``
    chamfer) was refused with "unexpected character ','" and exit 1: nothing fitted. The line
    and the move after it (the control rounds the corner between them) stay as written, in
    order, and the chains before and after are fitted."""
    corner = [f"X-0.1 Y20.0 {word}", "X-5. Y20."]
    lines = (["%", "O1000", "G21 G90 G17 G54", "G0 X20. Y0. Z1.", "G1 Z0. F500."] + _quarter()
             + corner + _half_after() + ["G0 Z5", "M30"])
    r = _fit(tmp_path, lines)
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    i = got.index(corner[0])
    assert got[i + 1] == corner[1]
    assert sum(s.startswith("G06.2") for s in got) >= 2
    assert got[i - 1] in ("G01", lines[lines.index(corner[0]) - 1])


@pytest.mark.parametrize("plunge", ["G1 Z - 0 . 5 F 3 0 0", "G 1 Z -0 . 5 F300"])
def test_a_signed_number_with_blanks_is_read(tmp_path, plunge):
    """10:36 qa FINDING s8-4: ``G1 Z - 0 . 5 F300`` and ``G 1 Z -0 . 5`` (blanks are allowed
    anywhere outside comments; LinuxCNC 2.9 runs both as a feed to Z-0.5) were refused with
    exit 1. The line is kept and the arc after it is fitted."""
    t = np.linspace(0, np.pi, 400)
    arc = [f"X{30 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" for a in t]
    lines = ["G21 G90 G94 G17", "G0 X30 Y0 Z1", plunge] + arc + ["G0 Z5", "M2"]
    r = _fit(tmp_path, lines, name="s.ngc")
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    assert got[:3] == lines[:3]
    assert sum(s.startswith("G06.2") for s in got) >= 1 and len(got) < len(lines) // 4


def test_a_grbl_dollar_line_is_kept(tmp_path):
    """10:36 qa FINDING s8-5: a grbl system line ``$H`` (homing) was refused with
    "unexpected character '$'" and exit 1. It is kept as written; the chain after the anchoring
    rapid is fitted."""
    t = np.linspace(0, np.pi, 400)
    arc = [f"X{30 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" for a in t]
    lines = ["$H", "G21 G90 G94 G17", "G0 X30 Y0 Z1", "G1 Z-0.5 F300"] + arc + ["G0 Z5", "M2"]
    r = _fit(tmp_path, lines, name="g.nc")
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    assert got[:4] == lines[:4]
    assert sum(s.startswith("G06.2") for s in got) >= 1


@pytest.mark.parametrize("statement", ["N12 G64 SOFT", "N12 G64 FFWON", "N12 G61 SOFT"])
def test_a_sinumerik_path_statement_does_not_stop_all_fitting(tmp_path, statement):
    """10:36 qa FINDING s8-6: a Sinumerik header line ``N12 G64 SOFT`` left the path mode
    undecided to the end of the program (no plain ``G64`` follows in NX/hyperMILL posts): 920
    lines in, 920 out, nothing fitted, no message. The chain after it is fitted as after a
    plain ``N12 SOFT``."""
    t = np.linspace(0, 2 * np.pi, 400)
    ring = [f"N{100 + i * 2} X{30 + 8 * np.cos(a):.3f} Y{20 + 8 * np.sin(a):.3f}"
            for i, a in enumerate(t)]
    lines = (["; NX / SINUMERIK 840D", "N10 G40 G17 G710 G94 G90 G60 G601 FNORM", statement,
              "N14 T=\"BALL6\" M6", "N16 D1", "N18 CYCLE832(0.005,_FINISH,1)",
              "N20 G0 G54 X38. Y20. Z15.", "N22 G1 Z0. F2400."] + ring[1:] + ["N99 M30"])
    r = _fit(tmp_path, lines, name="n.mpf")
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    assert got[:8] == lines[:8]
    assert sum(s.startswith("G06.2") for s in got) >= 1 and len(got) < len(lines) // 4


@pytest.mark.parametrize("mode", ["CT X-20 Y0", "ASPLINE X-1 Y19.97"])
def test_a_sinumerik_modal_motion_word_is_not_fitted_as_g1(tmp_path, mode):
    """10:28 qa FINDING s8-2 (minor): ``CT`` (tangential circle) and ``ASPLINE`` are modal
    motion words: the ``X.. Y..`` lines after them are arcs / spline points on the control, and
    were read and fitted as G1. They stay as written until a ``G1`` (the chain before is
    fitted)."""
    after = _half_after()
    lines = (["; sinumerik", "N10 G71 G90 G17 G54", "N40 G0 X20 Y0 Z1", "N50 G1 Z0 F500"]
             + _quarter() + [mode] + after + ["G0 Z5", "M30"])
    r = _fit(tmp_path, lines, name="c.mpf")
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    i = got.index(mode)
    assert got[i:] == lines[lines.index(mode):]
    assert any(s.startswith("G06.2") for s in got[:i])


def test_a_g52_curve_does_not_stop_the_cutting_run(tmp_path):
    """10:44 qa FINDING s8-7: ``analyze`` ended the cutting run (an exact stop, rest to rest) at
    every G5.2 curve: the curve's point blocks have no element of their own. A G5.2 program
    of a smooth chain had 13 runs where its original has 1, and was timed 1.077x the original.
    The fitted G5.2 program of one continuous chain is one cutting run, as its original and its
    G5 program are."""
    import json
    t = np.linspace(0, 2 * np.pi, 1601)
    pts = np.c_[25 * np.cos(t) * (1 + 0.1 * np.cos(5 * t)), 18 * np.sin(t) * (1 + 0.1 * np.cos(5 * t))]
    lines = (["G21 G90 G94 G17", f"G0 X{pts[0][0]:.3f} Y{pts[0][1]:.3f} Z1", "G1 Z-0.5 F200",
              "F600"] + [f"X{a:.3f} Y{b:.3f}" for a, b in pts[1:]] + ["G0 Z5", "M2"])
    src = tmp_path / "o.ngc"
    src.write_text("\n".join(lines) + "\n")
    runs = {}
    for fmt in ("g5", "g5.2"):
        out = tmp_path / f"f.{fmt}.ngc"
        r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "--format", fmt, "-q"])
        assert r.exit_code == 0, r.output
        assert ("\nG5.2 " if fmt == "g5.2" else "\nG5 ") in out.read_text()    # curves written
        r = CliRunner().invoke(cli, ["analyze", str(src), "--compare", str(out), "--json"])
        assert r.exit_code == 0, r.output
        got = json.loads(r.output)
        runs[fmt] = (got["original"]["cutting_runs"], got["fitted"]["cutting_runs"])
    assert runs["g5"][0] == runs["g5"][1] == runs["g5.2"][1]


def test_a_helical_arc_is_drawn_in_the_dxf_output(tmp_path):
    """11:14 qa FINDING s8-10: ``fit --format dxf`` of any program with a helical arc (a G2
    with a Z move: CAM ramps and lead-ins) died with "internal error ... helical arc has no
    exact NURBS/DXF form", exit 1. The helix is in the drawing: every vertex of the entity
    drawn for it lies on the helix (radius 5 about X5 Y0, Z linear in the angle) and its ends
    are the arc's ends."""
    ezdxf = pytest.importorskip("ezdxf")
    lines = ["G21 G90 G17", "G0 X0 Y0 Z1", "G1 Z0 F100", "G2 X0 Y0 Z-1 I5 J0", "G1 X1", "M30"]
    out = tmp_path / "h.dxf"
    r = _fit(tmp_path, lines, "--format", "dxf", "-o", str(out), name="h.nc")
    assert r.exit_code == 0, r.output
    doc = ezdxf.readfile(str(out))
    pts = []
    for e in doc.modelspace():
        if e.dxftype() == "POLYLINE":
            pts += [tuple(p) for p in e.points()]
        elif e.dxftype() == "SPLINE":
            pts += [tuple(p) for p in e.construction_tool().flattening(0.0001)]
    P = np.array([p for p in pts if p[2] < 1e-9], float)       # the helix goes from Z0 to Z-1
    assert len(P) > 20
    radius = np.hypot(P[:, 0] - 5, P[:, 1])
    assert np.abs(radius - 5).max() < 0.005
    turn = np.unwrap(np.arctan2(P[:, 1], P[:, 0] - 5))       # clockwise from angle pi
    z_expected = -(np.abs(turn - turn[0])) / (2 * np.pi)
    assert np.abs(P[:, 2] - z_expected).max() < 0.005
    assert np.allclose(P[0], (0, 0, 0), atol=1e-6) and np.allclose(P[-1], (0, 0, -1), atol=1e-6)


def _chain_pts(n=120):
    t = np.linspace(0, np.pi / 2, n)
    return [f"X{20 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" for a in t]


@pytest.mark.parametrize("case", ["lc_if_feed", "sie_if_feed", "fan_goto_feed", "lc_while_feed",
                                  "lc_if_g90", "fan_goto_g90"])
def test_a_mode_set_in_a_branch_is_undecided_after_the_join(tmp_path, case):
    """11:11 qa FINDING s8-9: a feed or mode set inside a branch was taken as executed after the
    branch joined: after ``o100 if [#1 EQ 1]`` / ``F3000`` / ``o100 endif`` (#1=0) the curves
    were written F3000 where LinuxCNC runs F500; a ``G90`` inside a branch of a G91 program made
    the chain after the join absolute (LinuxCNC runs it in G91: 2 m away). After a join whose
    paths may differ in the feed or a mode, no curve is written on the strength of the branch:
    every curve after it states a feed the control is surely at, and none is in the other mode."""
    pts = _chain_pts()
    progs = {
        "lc_if_feed": ["G21 G17 G90", "#1=0", "G0 X20 Y0 Z1", "G1 Z0 F500", "o100 if [#1 EQ 1]",
                       "F3000", "o100 endif"] + pts[1:] + ["M2"],
        "sie_if_feed": ["; sinumerik", "N10 G71 G17 G54 G90", "R1=0", "G0 X20 Y0 Z1", "G1 Z0 F500",
                        "IF R1==1", "F3000", "ENDIF"] + pts[1:] + ["M30"],
        "fan_goto_feed": ["%", "O1", "G21 G17 G90", "#1=0", "G0 X20. Y0. Z1.", "G1 Z0. F500.",
                          "IF [#1 EQ 0] GOTO 100", "F3000.", "N100"] + pts[1:] + ["M30", "%"],
        "lc_while_feed": ["G21 G17 G90 G94 F500", "#1=0", "o100 while [#1 LT 2]", "G0 X20 Y0 Z1",
                          "G1 Z0"] + pts[1:] + ["F3000", "#1=[#1+1]", "o100 endwhile", "G0 Z5", "M2"],
        "lc_if_g90": ["G21 G17 G91", "#1=0", "G0 Z1", "o100 if [#1 EQ 1]", "G90", "o100 endif",
                      "G1 " + pts[0] + " F500"] + pts[1:] + ["M2"],
        "fan_goto_g90": ["%", "O1", "G21 G17 G91", "#1=0", "G0 Z1.", "IF [#1 EQ 0] GOTO 100", "G90",
                         "N100", "G1 " + pts[0] + " F500."] + pts[1:] + ["M30", "%"],
    }
    lines = progs[case]
    r = _fit(tmp_path, lines, name="b.ngc")
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    join = {"lc_if_feed": "o100 endif", "sie_if_feed": "ENDIF", "fan_goto_feed": "N100",
            "lc_while_feed": "o100 while [#1 LT 2]", "lc_if_g90": "o100 endif",
            "fan_goto_g90": "N100"}[case]
    after = got[got.index(join):]
    curves = [s for s in after if s.startswith("G06.2")]
    if case.endswith("feed"):       # either path's feed may be in force: a curve states none
        assert not any(re.search(r"F[0-9.]", s) for s in curves), curves
    else:                           # the chain's geometry depends on the mode: no curve
        assert curves == [], curves


@pytest.mark.parametrize("pre", ["G90 G1 ", "G1 G94 ", "G17 G01 ", "G1 G40 "])
def test_a_restated_modal_word_does_not_stop_the_fit(tmp_path, pre):
    """11:42 qa note (missed benefit): a chain whose every line restates a mode already in force
    (``G90 G1 X.. Y..``, ``G17 G01 X..``, ``G1 G40 X..``) was never fitted (305 lines in, 305
    out). It is fitted as the same chain without the restated word is, to the same bytes."""
    t = np.linspace(0, np.pi, 300)
    pts = [f"X{30 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" for a in t]
    head = ["G21 G90 G94 G17", "G0 X30 Y0 Z1", "G1 Z0 F300"]
    a = _fit(tmp_path, head + [pre + p for p in pts] + ["G0 Z5", "M2"], name="a.nc")
    b = _fit(tmp_path, head + ["G1 " + p for p in pts] + ["G0 Z5", "M2"], name="b.nc")
    assert a.exit_code == 0 and b.exit_code == 0
    assert any(s.startswith("G06.2") for s in b.output.splitlines())
    assert a.output == b.output


def _flanks(n=16, terse=False):
    """60 curved flanks of ``n`` points between corners (a zig-zag of half-ellipses)."""
    lines = ["G21 G90 G94", "G0 X0 Y0 Z1", "G1 Z0 F500"]
    x0 = 0.0
    for k in range(60):
        t = np.linspace(0, np.pi, n + 1)[1:]
        xs, ys = x0 + (1 - np.cos(t)), (1 if k % 2 == 0 else -1) * 1.5 * np.sin(t)
        for a, b in zip(xs, ys):
            s = f"X{a:.3f} Y{b:.3f}"
            lines.append(re.sub(r"(?<![0-9])0\.", ".", s.replace(" ", "").lower()) if terse else s)
        x0 += 1.0
    return lines + ["G0 Z5", "M2"]


@pytest.mark.parametrize("fmt", ["g06.2", "g5", "g5.2", "bspline"])
@pytest.mark.parametrize("terse", [False, True])
def test_a_fitted_program_is_never_bigger_in_bytes(tmp_path, fmt, terse):
    """11:21 qa FINDING s8-12: the never-bigger rule counted lines only: 60 flanks of 16 points
    written as G5 went 965 -> 425 lines but 14767 -> 15224 bytes (+3.1 %); in the terse hobby
    style (``x.076y.574``) the G06.2 program grew 2.6 % and the G5 one 12.9 %. By default the
    output has no more lines and no more bytes than the input."""
    lines = _flanks(16, terse)
    src = tmp_path / "f.nc"
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / f"f.{fmt}"
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", "--format", fmt, "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert len(out.read_bytes()) <= len(src.read_bytes())
    assert len(out.read_text().splitlines()) <= len(lines)


def test_a_fifo_output_is_written_into_not_replaced(tmp_path):
    """11:22 qa FINDING s8-13: ``fit -o PATH`` wrote a temporary file and renamed it onto PATH,
    so a FIFO (or a device: ``-o /dev/null`` as root turned /dev/null into a regular file, and
    tests/test_never_bigger.py did that on every run) was replaced by a regular file and its
    reader got nothing. The reader of a FIFO gets the program's bytes and the FIFO stays a FIFO."""
    import os
    import stat
    import threading
    src = tmp_path / "p.nc"
    t = np.linspace(0, np.pi, 300)
    src.write_text("\n".join(["G21 G90 G94 G17", "G0 X30 Y0 Z1", "G1 Z0 F300"]
                             + [f"X{30 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" for a in t]
                             + ["G0 Z5", "M2"]) + "\n")
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()), daemon=True)
    reader.start()
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", "-o", str(fifo)])
    if reader.is_alive():               # nothing opened the FIFO for writing: unblock the reader
        with open(fifo, "wb"):
            pass
    reader.join(10)
    assert r.exit_code == 0, r.output
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    plain = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert got and got[0].decode() == plain.output
    assert "G06.2" in plain.output


def test_a_symlinked_output_writes_the_target(tmp_path):
    """11:22 qa FINDING s8-13: ``-o link.nc`` (a symlink) replaced the link by a regular file and
    left its target with the old bytes. The link stays a link and the target gets the program."""
    import os
    src = tmp_path / "p.nc"
    src.write_text("G21 G90\nG0 X0 Y0\nG1 X1 F100\nM2\n")
    target = tmp_path / "target.nc"
    target.write_text("old\n")
    link = tmp_path / "link.nc"
    os.symlink(target, link)
    r = CliRunner().invoke(cli, ["fit", str(src), "-q", "-o", str(link)])
    assert r.exit_code == 0, r.output
    assert os.path.islink(link)
    assert target.read_text() == src.read_text()


def test_a_step_over_turned_into_a_rapid_fails_verify(tmp_path):
    """11:19 qa FINDING s8-11: one cutting move turned into a rapid passed ``verify``: the fitted
    program with the ``G01`` restated after a curve written ``G00`` runs the step-over between
    two passes as a rapid; both its ends are cutting points of the passes, so every point
    matched. verify fails it (exit 1) and passes the program as fitted."""
    t = np.linspace(0, 40, 401)
    lines = ["G21 G90 G94 G17", "G0 X0 Y0 Z1", "G1 Z0 F1500"]
    lines += [f"X{a:.3f} Y{2 * np.sin(a / 4):.3f}" for a in t[1:]]
    step = f"Y{5 + 2 * np.sin(10):.3f}"                         # the step-over, cut at F1500
    lines += [step] + [f"X{a:.3f} Y{5 + 2 * np.sin(a / 4):.3f}" for a in t[::-1][1:]]
    lines += ["G0 Z5", "M30"]
    src = tmp_path / "o.nc"
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert r.exit_code == 0, r.output
    got = r.output.splitlines()
    i = got.index(step)
    assert got[i - 1] == "G01" and got[i + 1].startswith("G06.2")
    fitted = tmp_path / "f.nc"
    fitted.write_text("\n".join(got) + "\n")
    assert CliRunner().invoke(cli, ["verify", str(src), str(fitted)]).exit_code == 0
    got[i - 1] = "G00"
    tampered = tmp_path / "t.nc"
    tampered.write_text("\n".join(got) + "\n")
    v = CliRunner().invoke(cli, ["verify", str(src), str(tampered)])
    assert v.exit_code == 1, v.output


def test_a_fifo_input_is_read_once(tmp_path):
    """11:54 qa FINDING s8-14: an input that is a pipe (``fit <(cat p.nc)``) was read as empty
    ("0 -> 0 lines", exit 0, no program), a named FIFO made fit hang (opened twice), and
    ``verify`` of two such inputs said OK for two different programs. A FIFO input gives the
    file's bytes; verify of a FIFO against a different program fails."""
    import os
    import subprocess
    import sys
    import threading
    t = np.linspace(0, np.pi, 300)
    prog = "\n".join(["G21 G90 G94 G17", "G0 X30 Y0 Z1", "G1 Z0 F300"]
                     + [f"X{30 * np.cos(a):.3f} Y{20 * np.sin(a):.3f}" for a in t]
                     + ["G0 Z5", "M2"]) + "\n"
    other = prog.replace("Y", "Y1")
    src = tmp_path / "p.nc"
    src.write_text(prog)
    run = [sys.executable, "-c", "from nurbspost.cli.main import cli; cli()"]

    def feed(path, text):
        th = threading.Thread(target=lambda: open(path, "w").write(text), daemon=True)
        th.start()
        return th

    fifo = tmp_path / "in.fifo"
    os.mkfifo(fifo)
    feed(fifo, prog)
    r = subprocess.run(run + ["fit", str(fifo), "-q"], capture_output=True, text=True, timeout=120)
    plain = CliRunner().invoke(cli, ["fit", str(src), "-q"])
    assert r.returncode == 0, r.stderr
    assert "G06.2" in plain.output and r.stdout == plain.output
    fifo2 = tmp_path / "in2.fifo"
    os.mkfifo(fifo2)
    feed(fifo, prog)
    feed(fifo2, other)
    v = subprocess.run(run + ["verify", str(fifo), str(fifo2)], capture_output=True, text=True,
                       timeout=120)
    assert v.returncode == 1, v.stdout + v.stderr
