"""The fit and verify commands as a user runs them."""

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

from nurbspost.cli.main import cli
from nurbspost.gcode.reader import read_program
from nurbspost.gcode.verify import verify_programs

from conftest import g01_program


def run(args, input=None):
    return CliRunner().invoke(cli, args, input=input, catch_exceptions=False)


def test_fit_writes_nurbs_that_verify_independently(tmp_path, helix_program):
    src = tmp_path / "helix.nc"
    src.write_text(helix_program)
    out, rep = tmp_path / "out.nc", tmp_path / "r.json"
    r = run(["fit", str(src), "-o", str(out), "--tol", "0.005", "--report", str(rep), "-q"])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "G06.2 P4" in text and "e-" not in text
    report = json.loads(rep.read_text())
    for key in ("input_lines", "output_lines", "chains", "points_in", "nurbs_blocks",
                "control_points", "max_deviation_mm", "seconds", "regions"):
        assert key in report
    assert report["max_deviation_mm"] <= 0.005
    assert report["control_points"] < report["points_in"] / 3
    v = verify_programs(read_program(helix_program, "a"), read_program(text, "b"), 0.005)
    assert v.ok and v.max_point_deviation_mm <= 0.005
    r = run(["verify", str(src), str(out), "--json"])
    assert r.exit_code == 0 and json.loads(r.output)["ok"] is True
    r2 = run(["verify", str(src), str(out), "--json", "--jobs", "2"])
    assert r2.exit_code == 0 and r2.output == r.output      # the same figures on two cores


def test_pass_through_is_byte_exact(tmp_path, helix_program):
    # every line that is not a fitted G01 move comes out unchanged and in order
    weird = helix_program.replace("T1 M06", "T1 M06 (tool: 6mm ball ; coated)\n/M08\nM428 ; vendor code")
    out = run(["fit", "-", "-q"], input=weird).output
    orig_lines = weird.splitlines(keepends=True)
    out_lines = out.splitlines(keepends=True)
    kept = [ln for ln in orig_lines if not ln.startswith("N")]
    it = iter(out_lines)
    assert all(any(ln == o for o in it) for ln in kept)
    prog = read_program(weird, "w")
    assert "".join(b.text for b in prog.blocks) == weird


def test_crlf_and_inch_programs(tmp_path):
    s = np.linspace(0, np.pi, 300)
    pts = np.round(np.c_[50 * np.cos(s), 50 * np.sin(s), np.zeros_like(s)] / 25.4, 4) * 25.4
    text = g01_program(pts, units="G20", newline="\r\n")
    out = CliRunner().invoke(cli, ["fit", "-", "-q"], input=text.encode()).stdout_bytes.decode()
    assert "G06.2" in out
    assert all(ln.endswith("\r") for ln in out.split("\n")[:-1])
    nurbs_x = [w for ln in out.splitlines() if ln.startswith(("G06.2", "K")) for w in ln.split() if w[0] == "X"]
    assert nurbs_x and all(len(w.split(".")[1]) <= 4 for w in nurbs_x)
    v = verify_programs(read_program(text, "a"), read_program(out, "b"), 0.005)
    assert v.ok


def test_deterministic_output(helix_program):
    a = run(["fit", "-", "-q"], input=helix_program).output
    b = run(["fit", "-", "-q"], input=helix_program).output
    assert a == b


@pytest.mark.parametrize("bad,line", [("G01 X1.2.3 Y4\n", 8), ("G01 X-\n", 8), ("G01 X1 Y#\n", 8)])
def test_bad_input_one_line_error_and_no_output_file(tmp_path, bad, line):
    lines = g01_program(np.c_[np.arange(6.0), np.zeros(6), np.zeros(6)]).splitlines(keepends=True)
    lines.insert(line - 1, bad)
    src = tmp_path / "bad.nc"
    src.write_text("".join(lines))
    out = tmp_path / "out.nc"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q"])
    assert r.exit_code == 1
    msg = r.output.strip().splitlines()
    assert len(msg) == 1 and msg[0].startswith(f"Error: {src}:{line}:"), r.output
    assert "Traceback" not in r.output
    assert not out.exists() and not any(p.name.startswith(".nurbspost-") for p in tmp_path.iterdir())


def test_usage_error_exit_2(tmp_path, helix_program):
    r = CliRunner().invoke(cli, ["fit", "--tol", "-1", "x.nc"])
    assert r.exit_code == 2
    src = tmp_path / "h.nc"
    src.write_text(helix_program)
    r = CliRunner().invoke(cli, ["fit", "--tol", "0.00001", str(src)])
    assert r.exit_code == 2 and "--tol" in r.output


def test_tolerance_below_the_output_grid_keeps_g01(helix_program):
    # 0.1 um cannot be kept with coordinates rounded to 1 um: nothing is fitted, nothing is lost
    out = run(["fit", "-", "-q", "--tol", "0.0001"], input=helix_program).output
    assert "G06.2" not in out and out == helix_program


def test_verify_fails_on_lost_line_and_on_deviation(tmp_path, helix_program):
    src = tmp_path / "a.nc"
    src.write_text(helix_program)
    lost = tmp_path / "lost.nc"
    lost.write_text(helix_program.replace("S12000 M03\n", ""))
    r = CliRunner().invoke(cli, ["verify", str(src), str(lost)])
    assert r.exit_code == 1 and "missing" in r.output
    moved = tmp_path / "moved.nc"
    moved.write_text(helix_program.replace("N100 X", "N100 X1", 1))
    r = CliRunner().invoke(cli, ["verify", str(src), str(moved)])
    assert r.exit_code == 1


DXF_DATA = os.path.join(os.path.dirname(__file__), "data", "dxf")


@pytest.mark.parametrize("name", ["dxfparser__arcs-as-splines.dxf", "dxfparser__splines.dxf",
                                  "ezdxf__no_layouts.dxf"])
def test_dxf_to_g06_2_as_drawn_at_controller_precision(tmp_path, name):
    # the drawing's own splines (degree, control points, weights up to rounding), every word
    # at most 8 digits, coordinates at 3 decimals (a spline up to 5), and every point of the
    # drawn curve within tol/2 of the written one (dense samples against a 0.01 um polyline)
    import re

    from nurbspost.core.curve import NurbsCurve
    from nurbspost.core.distance import path_polylines, points_to_polylines
    from nurbspost.dxf.reader import read_dxf

    src = os.path.join(DXF_DATA, name)
    out = tmp_path / "out.nc"
    r = run(["fit", src, "-o", str(out), "-q", "--tol", "0.005"])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    for word in re.findall(r"[A-Z]([-+]?[0-9.]+)", text):
        assert len(word.replace("-", "").replace(".", "")) <= 8, word
    for coord in re.findall(r"[XYZIJ][-+]?[0-9]*\.([0-9]*)", text):
        assert len(coord) <= 5, coord
    want = [e for e in read_dxf(src).elements if isinstance(e, NurbsCurve)]
    got = [b.element for b in read_program(text, "out").blocks
           if isinstance(b.element, NurbsCurve)]
    assert len(got) == len(want) > 0
    for a, b in zip(want, got):
        assert a.degree == b.degree and a.n_control == b.n_control
        assert np.abs(a.control_points - b.control_points).max() <= 0.5e-3 * 1.001
        lo, hi = a.domain
        pts = a(np.linspace(lo, hi, 4001))
        assert points_to_polylines(pts, path_polylines([b], 1e-5)).max() <= 0.0025 + 1e-5


def test_dxf_input_prints_its_summary_unless_quiet(tmp_path):
    src = os.path.join(DXF_DATA, "dxfparser__splines.dxf")
    r = run(["fit", src, "-o", str(tmp_path / "o.nc")])
    assert r.exit_code == 0 and "2 curves" in r.output and "as drawn" in r.output, r.output
    assert run(["fit", src, "-o", str(tmp_path / "q.nc"), "-q"]).output == ""


def test_fitted_program_as_dxf_overlay(tmp_path, helix_program):
    from nurbspost.core.curve import NurbsCurve
    from nurbspost.dxf.reader import read_dxf

    src = tmp_path / "helix.nc"
    src.write_text(helix_program)
    run(["fit", str(src), "-o", str(tmp_path / "f.nc"), "-q"])
    r = run(["fit", str(src), "--format", "dxf", "-o", str(tmp_path / "f.dxf"), "-q"])
    assert r.exit_code == 0
    splines = [e for e in read_dxf(str(tmp_path / "f.dxf")).elements if isinstance(e, NurbsCurve)]
    curves = [b.element for b in read_program((tmp_path / "f.nc").read_text(), "f").blocks
              if isinstance(b.element, NurbsCurve)]
    assert len(splines) == len(curves) > 0
    for a, b in zip(curves, splines):
        assert np.abs(a.control_points - b.control_points).max() < 1e-9


def test_truncated_nurbs_program_is_an_error(tmp_path, helix_program):
    fitted = run(["fit", "-", "-q"], input=helix_program).output
    lines = fitted.splitlines(keepends=True)
    first_k_only = next(i for i, ln in enumerate(lines) if ln.startswith("K") and " X" not in ln)
    cut = tmp_path / "cut.nc"
    cut.write_text("".join(lines[:first_k_only + 1]))  # curve ends after one of its K-only blocks
    src = tmp_path / "a.nc"
    src.write_text(helix_program)
    r = CliRunner().invoke(cli, ["verify", str(src), str(cut)])
    assert r.exit_code == 1
    assert r.output.strip().splitlines()[-1].startswith(f"Error: {cut}:")


def test_garbled_file_one_line_error(tmp_path):
    src = tmp_path / "garbled.nc"
    src.write_bytes(b"G21 G90\nG01 X1 Y2 F100\n\x00\xff\xfe garbage \x01\nG01 X3\n")
    out = tmp_path / "o.nc"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out)])
    assert r.exit_code == 1 and f"{src}:3:" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_incremental_chain_gets_absolute_curve_and_mode_back():
    s = np.linspace(0, np.pi, 80)
    pts = np.round(np.c_[30 * np.cos(s), 30 * np.sin(s), np.zeros_like(s)], 3)
    d = np.diff(pts, axis=0)
    text = ("G21 G90 G94\nG0 X30 Y0 Z0\nG91\nG1 F500 X0 Y0.001\n"
            + "".join(f"X{a:.3f} Y{b:.3f}\n" for a, b, _ in d) + "X-5.\nG90\nM30\n")
    out = run(["fit", "-", "-q"], input=text).output
    lines = out.splitlines()
    i = lines.index("G90")
    assert lines[i + 1].startswith("G06.2")
    assert "G91 G01" in lines and "X-5." in lines
    v = verify_programs(read_program(text, "a"), read_program(out, "b"), 0.005)
    assert v.ok and v.max_point_deviation_mm <= 0.005


def test_axis_the_program_never_states_is_never_commanded():
    # a 2-D plasma-style program: no Z anywhere; a G06.2 Z0. would drive the torch to Z0
    s = np.linspace(0, np.pi, 120)
    pts = np.round(np.c_[50 * np.cos(s), 50 * np.sin(s)], 3)
    text = ("G21 G90\nG00 X50. Y0.\nM03\nG01 X50. Y0.001 F3000\n"
            + "".join(f"X{x:.3f} Y{y:.3f}\n" for x, y in pts[1:]) + "M05\nM30\n")
    out = run(["fit", "-", "-q"], input=text).output
    assert "G06.2" in out and "Z" not in out
    v = verify_programs(read_program(text, "a"), read_program(out, "b"), 0.005)
    assert v.ok


def test_curve_starts_exactly_where_a_finer_input_left_off():
    # a 4-decimal mm program: the first control point must be the reached position exactly
    s = np.linspace(0, np.pi, 200)
    pts = np.round(np.c_[50 * np.cos(s) + 0.00017, 50 * np.sin(s), 0.0001 + 0 * s], 4)
    text = g01_program(pts, decimals=4)
    out = run(["fit", "-", "-q"], input=text).output
    prog = read_program(out, "o")
    curves = [b for b in prog.blocks if b.motion == "G6.2" and b.element is not None]
    assert curves
    first_block = next(b for b in prog.blocks if b.text.startswith("G06.2"))
    assert np.array_equal(first_block.start[:3], prog.blocks[first_block.index].start[:3])
    assert np.array_equal(curves[0].element.control_points[0], first_block.start[:3])
    assert "X50.0002" in first_block.text  # 4 decimals, as the program writes them


def test_unwritable_output_is_a_one_line_error_and_files_get_normal_modes(tmp_path, helix_program):
    src = tmp_path / "h.nc"
    src.write_text(helix_program)
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(tmp_path / "no" / "x.nc"), "-q"])
    assert r.exit_code == 1 and r.output.startswith("Error: ") and "cannot write" in r.output
    out = tmp_path / "out.nc"
    assert CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q"]).exit_code == 0
    assert out.stat().st_mode & 0o777 == 0o666 & ~_umask()


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_progress_bar_ends_full_when_the_work_ends():
    import io

    import click

    from nurbspost.cli.options import _finished_at_100

    bar = click.progressbar(length=10, file=io.StringIO())
    with _finished_at_100(bar) as b:
        b.update(3)                    # lines that are not fitted never advance it
    assert bar.pos == 10
    bar = click.progressbar(length=10, file=io.StringIO())
    with pytest.raises(RuntimeError):
        with _finished_at_100(bar) as b:
            b.update(3)
            raise RuntimeError("stopped")
    assert bar.pos == 3                # an error leaves it where the work stopped


def test_a_byte_that_is_not_utf8_is_shown_as_its_byte(tmp_path):
    src = tmp_path / "b.nc"
    src.write_bytes(b"G21\nG1 X0 Y0 F100\nX1\xff Y1\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(tmp_path / "o.nc")])
    assert r.exit_code == 1
    assert "b.nc:3: unexpected character '\\xff' in 'X1\\xff'" in r.output
    assert "udc" not in r.output and not (tmp_path / "o.nc").exists()


def _rotary_program():
    lines = ["%", "G21 G90 G94", "G0 X0 Y0 Z5 A0"]
    for i in range(1, 120):
        t = 0.02 * i
        lines.append(f"G1 X{10 * np.cos(t):.3f} Y{10 * np.sin(t):.3f} Z1.000 A{2.0 * i:.3f} F900")
    return "\n".join(lines + ["M30", "%"]) + "\n"


@pytest.mark.parametrize("kind", ["stream", "rotary", "fallback", "whole"])
def test_unwritable_report_writes_nothing(tmp_path, helix_program, kind):
    """A --report that cannot be written fails before any output is renamed: fitted in place,
    the input stays as it was (exit 1 means nothing written), and no temporary file is left."""
    src = tmp_path / "in.nc"
    src.write_text(_rotary_program() if kind == "rotary" else helix_program)
    before = src.read_bytes()
    extra = {"fallback": ["--fallback-copy"], "whole": ["--format", "dxf", "-o", str(tmp_path / "o.dxf")]}
    args = ["fit", str(src), "-o", str(src), "-q", "--report", str(tmp_path / "no" / "r.json")]
    r = run(args + extra.get(kind, []))
    assert r.exit_code == 1 and "cannot write" in r.output, r.output
    assert src.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.nc"]
    # with a writable report the same command writes both
    r = run(args[:-1] + [str(tmp_path / "r.json")] + extra.get(kind, []))
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "r.json").read_text())["input_lines"] > 0


def test_analyze_reads_the_compared_program_before_scheduling(tmp_path, monkeypatch):
    """A missing or malformed --compare FITTED fails at once (exit 1), not after the
    original's whole schedule."""
    import nurbspost.cli.analyze as cli_analyze

    def no_schedule(*args, **kwargs):
        raise AssertionError("scheduled before the compared program was read")

    monkeypatch.setattr(cli_analyze, "analyze_program", no_schedule)
    src = tmp_path / "a.nc"
    src.write_text("G21 G90\nG0 X0 Y0\nG1 X1 F100\nM30\n")
    bad = tmp_path / "b.nc"
    bad.write_text("G21\nG1 X1..2\n")
    for other, msg in ((tmp_path / "missing.nc", "No such file"), (bad, "b.nc:2")):
        r = CliRunner().invoke(cli, ["analyze", str(src), "--compare", str(other)])
        assert r.exit_code == 1 and msg in r.output, r.output


def test_summary_says_why_regions_stayed_g01(tmp_path):
    """A fit that writes no curve says why on stderr: a 3-D chain under --format g5.2 (G5.2 is
    XY only) and short zig-zag regions no curve makes shorter."""
    from nurbspost.pipeline.report import kept_reason

    t = np.linspace(0, np.pi, 121)
    pts = np.c_[20 * np.cos(t), 20 * np.sin(t), 0.5 * t]
    src = tmp_path / "h.nc"
    src.write_text(g01_program(pts))
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(tmp_path / "o.ngc"),
                                 "--format", "g5.2"])
    assert r.exit_code == 0
    assert "0 curves" in r.output and "regions kept as G01:" in r.output
    assert "g5.2: Z motion" in r.output
    assert kept_reason({"kept_g01": True, "rule": "G01: 2 lines, the smallest curve takes 8"}) \
        == "more lines"
    assert kept_reason({"rule": "curve: 12 lines for 102"}) is None


def test_summary_names_tool_chains_kept_as_written(tmp_path):
    """A five-axis chain in G93 is kept (G06.2 is refused in G93): the summary says so."""
    lines = ["G21 G90 G94", "G0 X0 Y0 Z5 A0", "G93"]
    for i in range(1, 60):
        lines.append(f"G1 X{i * 0.5:.3f} Y{0.2 * np.sin(i / 5):.3f} Z0 A{i * 0.5:.3f} F{600 + i}")
    lines += ["G94", "M30"]
    src = tmp_path / "r.nc"
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(tmp_path / "o.nc")])
    assert r.exit_code == 0, r.output
    assert "tool chain kept as written" in r.output and "G93" in r.output


def test_output_to_a_fifo_or_symlink_keeps_the_node(tmp_path):
    """qa s8-13: `-o PATH` renamed a temporary file onto PATH, so a device (`-o /dev/null` as
    root), a FIFO or a symbolic link was replaced by a regular file. A FIFO (or device) is
    written in place once the text is complete; a link's target gets the output."""
    import stat
    import threading

    src = tmp_path / "in.nc"
    t = np.linspace(0, np.pi, 121)
    src.write_text(g01_program(np.c_[20 * np.cos(t), 20 * np.sin(t), np.zeros_like(t)]))
    want = run(["fit", str(src), "-q"]).output
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo).read()))
    reader.start()
    r = run(["fit", str(src), "-q", "-o", str(fifo)])
    reader.join(60)
    assert r.exit_code == 0, r.output
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and got == [want]
    target = tmp_path / "target.nc"
    target.write_text("old\n")
    link = tmp_path / "link.nc"
    link.symlink_to(target)
    assert run(["fit", str(src), "-q", "-o", str(link)]).exit_code == 0
    assert link.is_symlink() and target.read_text() == want
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)        # test_never_bigger writes there


@pytest.mark.parametrize("same", ["o.nc", "-"])
def test_report_and_output_on_the_same_file_is_a_usage_error(tmp_path, same):
    src = tmp_path / "in.nc"
    src.write_text("G21 G90\nG0 X0 Y0\nG1 X1 F100\nM30\n")
    path = same if same == "-" else str(tmp_path / same)
    r = run(["fit", str(src), "-o", path, "--report", path])
    assert r.exit_code == 2 and "same file" in r.output
    assert same == "-" or not os.path.exists(path)


def test_a_pipe_as_input_is_read_once(tmp_path):
    """qa s8-14: `fit <(cat prog.nc)` read the pipe twice (the jump-target scan, then the
    reader) and wrote an empty program with exit 0; `verify <(a) <(b)` said OK on nothing. A
    pipe or FIFO is copied first, as stdin is."""
    import threading

    t = np.linspace(0, np.pi, 121)
    text = g01_program(np.c_[20 * np.cos(t), 20 * np.sin(t), np.zeros_like(t)])
    src = tmp_path / "in.nc"
    src.write_text(text)
    want = run(["fit", str(src), "-q"]).output

    def fifo_of(name, content):
        path = tmp_path / name
        os.mkfifo(path)
        threading.Thread(target=lambda: path.write_text(content), daemon=True).start()
        return str(path)

    def nurbspost(*args):       # a subprocess with a time-out: a second open of a FIFO hangs
        import subprocess
        import sys

        code = f"from nurbspost.cli.main import main; main({list(args)!r})"
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=120)

    assert nurbspost("fit", fifo_of("a", text), "-q").stdout == want
    assert nurbspost("verify", fifo_of("b", text), fifo_of("c", want)).returncode == 0
    other = text.replace("X20.000", "X21.000")
    r = nurbspost("verify", fifo_of("d", other), fifo_of("e", want))
    assert r.returncode == 1, r.stdout + r.stderr
