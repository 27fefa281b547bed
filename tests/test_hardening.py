"""Hardening regressions (issue 13): inputs that once raised a traceback, took quadratic time
or were refused, each reduced to the smallest case that showed it."""

from __future__ import annotations

import subprocess
import sys

import pytest

from nurbspost.gcode import reader as gr
from nurbspost.gcode.errors import InputError
from nurbspost.gcode.reader import read_program


# ---------------------------------------------------------------------------------------------
# tokenizer: linear time on any line
# ---------------------------------------------------------------------------------------------
# Lines that make a backtracking tokenizer rescan: every family here is read in linear time.
PATHOLOGICAL = {
    "unclosed parens": lambda n: "(" * n,
    "unclosed comment after words": lambda n: "G1 X1 (" + "a(" * n,
    "letters and blanks": lambda n: "X" + " " * n,
    "words without numbers": lambda n: "X1 " + "a" * n,
    "parens after M": lambda n: "M3 (" + "(" * n,
    "close parens": lambda n: ")" * n,
    "signs": lambda n: "X" + "+-" * n,
    "dots": lambda n: "X" + "." * n,
}


@pytest.mark.parametrize("name", sorted(PATHOLOGICAL))
def test_tokens_never_rescan_the_line(name):
    """Each character of a line belongs to at most one token attempt that reaches past it.

    The quadratic case was a '(' comment token that, unclosed, scanned to the end of the line
    and failed, once per '(' (n tokens of one character, each after a scan of the rest of the
    line). The rule now: a comment token runs to its ')' or to the end of the line, so every
    token that starts at a '(' ends at a ')' or at the end of the line, and tokens never
    overlap a scan that failed. Checked on the token spans, not on a clock."""
    line = PATHOLOGICAL[name](2000)
    for regex in (gr._FAST_TOKEN, gr._TOKEN):      # the fast and the careful tokenizer
        spans = [m.span() for m in regex.finditer(line)]
        for a, b in spans:
            if line[a] == "(":
                assert line[b - 1] == ")" or b == len(line), (a, b)
        # no token starts inside the part of the line a '(' token could scan
        for a in (a for a, _ in spans if line[a] == "("):
            nxt = line.find(")", a)
            stop = len(line) if nxt < 0 else nxt + 1
            assert not any(a < s < stop for s, _ in spans), a


def test_unclosed_comment_is_one_token():
    assert gr._FAST_TOKEN.findall("(" * 1000) == ["(" * 1000]
    assert gr._FAST_TOKEN.findall("G1 X1 (a") == ["G1", "X1", "(a"]
    assert gr._FAST_TOKEN.findall("G1 (a) X2") == ["G1", "(a)", "X2"]


@pytest.mark.parametrize("line, msg", [
    ("(" * 80_000, "unclosed comment '('"),
    ("G1 X1 (abc", "unclosed comment '('"),
    ("G1 X1 (a) (b", "unclosed comment '('"),
])
def test_unclosed_comment_error(line, msg):
    with pytest.raises(InputError) as e:
        read_program("G21\n" + line + "\n", "t.nc")
    assert str(e.value) == f"t.nc:2: {msg}"


def test_unclosed_comment_after_m_code_stays_lenient():
    # printer-style M lines: the rest of the line after a stray character is opaque, as before
    prog = read_program("G21\nM3 S100 (spindle\nG1 X1 F100\n", "t.nc")
    assert len(prog.blocks) == 3


@pytest.mark.parametrize("line", ["X1 " + "a" * 100_000, "1" * 100_000, "X" + "." * 100_000,
                                  "G1 X" + "9" * 100_000, "/" * 100_000])
def test_error_on_a_long_line_quotes_a_short_excerpt(line):
    with pytest.raises(InputError) as e:
        read_program("G21\n" + line + "\n", "t.nc")
    text = str(e.value)
    assert text.startswith("t.nc:2: ")
    assert "\n" not in text and len(text) < 140, text


_ONE_MEGABYTE = r"""
import sys
from nurbspost.gcode.reader import read_program
from nurbspost.gcode.errors import InputError
for line in ("(" * 1_000_000, "G1 X1 (" + "a(" * 500_000, "M3 (" + "(" * 1_000_000):
    try:
        read_program("G21\n" + line + "\nM30\n", "big.nc")
    except InputError as e:
        print(e)
    else:
        print("read")
"""


def test_megabyte_lines_are_read():
    """Three 1 MB lines that took minutes (quadratic) are read in a subprocess; the bound is
    only there so that a regression fails instead of hanging the suite (linear: ~0.1 s)."""
    out = subprocess.run([sys.executable, "-c", _ONE_MEGABYTE], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["big.nc:2: unclosed comment '('"] * 2 + ["read"]


# ---------------------------------------------------------------------------------------------
# chains that double back: a reversal is a corner
# ---------------------------------------------------------------------------------------------
import numpy as np                                                       # noqa: E402
from click.testing import CliRunner                                      # noqa: E402

from nurbspost.cli.main import cli                                       # noqa: E402
from nurbspost.core.segment import split_regions                         # noqa: E402
from nurbspost.gcode.verify import verify_programs                       # noqa: E402
from nurbspost.pipeline import stream as pstream                        # noqa: E402
from nurbspost.pipeline.fit import fit_program                           # noqa: E402
from nurbspost.pipeline.options import FitOptions                        # noqa: E402

REVERSALS = {
    # the two programs of issue 13 (A -> B -> A, a full reversal)
    "there and partly back": ["X0.05 Y0", "X0.1 Y0", "X0.15 Y0", "X0.1 Y0", "X0.05 Y0"],
    "full reversal": ["X0.05 Y0", "X0.1 Y0", "X0.05 Y0", "X0 Y0"],
    # zig-zag facing on one line, longer passes
    "zig-zag": [f"X{x:.3f} Y0" for x in np.r_[np.linspace(1, 10, 10), np.linspace(9, 0, 10),
                                              np.linspace(1, 10, 10)]],
    # back and forth along a curve (a finishing pass and its return)
    "arc and back": [f"X{10 * np.cos(t):.3f} Y{10 * np.sin(t):.3f}"
                     for t in np.r_[np.linspace(0.1, 1.5, 15), np.linspace(1.4, 0, 15)]],
}


def _program(moves, units="G21"):
    return "\n".join([f"{units} G90 G94", "G00 X0 Y0 Z0", "G01 " + moves[0] + " F100",
                      *moves[1:], "M30"]) + "\n"


@pytest.mark.parametrize("name", sorted(REVERSALS))
@pytest.mark.parametrize("tol", [0.03, 0.005])
def test_reversals_fit_and_verify(name, tol):
    text = _program(REVERSALS[name])
    prog = read_program(text, "rev.nc")
    result = fit_program(prog, FitOptions(tol=tol))
    check = verify_programs(prog, read_program(result.text, "out.nc"), tol)
    assert check.ok, check
    # every piece ends or starts at each turning point: no curve runs through a reversal
    for chain, fit in result.fits:
        p = chain.points
        d = np.diff(p, axis=0)
        turns = 1 + np.flatnonzero(np.einsum("ij,ij->i", d[:-1], d[1:]) < 0)
        for piece in fit.pieces:
            assert not any(piece.start < t < piece.end for t in turns), (piece, turns)


def test_reversal_is_a_corner_at_any_step():
    # steps far below the tolerance: eq. (3) alone calls every vertex smooth
    pts = [[0, 0], [0.05, 0], [0.1, 0], [0.15, 0], [0.1, 0], [0.05, 0]]
    assert split_regions(pts, 0.03).bounds.tolist() == [[0, 3], [3, 5]]
    # a near reversal too (179 degrees), and a 91 degree turn; 89 degrees is eq. (3)'s business
    for deg, cut in ((179, True), (91, True), (89, False)):
        a = np.radians(180 - deg)
        pts = [[0, 0], [0.05, 0], [0.1, 0], [0.1 - 0.05 * np.cos(a), 0.05 * np.sin(a)],
               [0.1 - 0.1 * np.cos(a), 0.1 * np.sin(a)]]
        assert (len(split_regions(pts, 0.03)) == 2) == cut, deg


def _walk(seed, inch, n=80):
    """A random walk on the rounding grid (steps of 1 to 3 units of the last decimal)."""
    rng = np.random.default_rng(seed)
    step, dec = (0.0001, 4) if inch else (0.001, 3)
    q = np.zeros(2, int)
    moves = []
    while len(moves) < n:
        d = rng.integers(-3, 4, 2)
        if d.any():
            q = q + d
            moves.append(f"X{q[0] * step:.{dec}f} Y{q[1] * step:.{dec}f}")
    return _program(moves, "G20" if inch else "G21")


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("inch, tol", [(True, 0.0033), (False, 0.003), (False, 0.03)])
def test_random_walk_on_the_grid_is_never_refused(seed, inch, tol):
    prog = read_program(_walk(seed, inch), "walk.nc")
    result = fit_program(prog, FitOptions(tol=tol))
    assert verify_programs(prog, read_program(result.text, "out.nc"), tol).ok


# ---------------------------------------------------------------------------------------------
# the self-check: a failing piece stays G01; what cannot be fixed so is refused, leaving nothing
# ---------------------------------------------------------------------------------------------
def _arc_program():
    t = np.linspace(0, np.pi, 80)
    return _program([f"X{20 * np.cos(s):.3f} Y{20 * np.sin(s):.3f}" for s in t])


def _shifted(curve, dy):
    from nurbspost.core.curve import NurbsCurve
    cp = np.array(curve.control_points, dtype=float)
    cp[1:-1, 1] += dy                  # the ends stay: the path stays continuous
    return NurbsCurve(curve.degree, curve.knots, cp, curve.weights)


@pytest.fixture
def bad_fitter(monkeypatch):
    """fit_chain whose every curve is pushed 5 tol sideways after it was fitted."""
    real = pstream.fit_chain

    def fit_chain(points, tol, **kw):
        from nurbspost.core.fit import ChainFit, FitPiece
        fit = real(points, tol, **kw)
        return ChainFit(tuple(FitPiece(p.start, p.end, _shifted(p.curve, 5 * tol)
                                       if p.curve is not None else None, p.max_error, p.join,
                                       p.stats) for p in fit.pieces))

    monkeypatch.setattr(pstream, "fit_chain", fit_chain)


def test_piece_failing_the_self_check_stays_g01(bad_fitter):
    text = _arc_program()
    prog = read_program(text, "arc.nc")
    result = fit_program(prog, FitOptions(tol=0.005))
    assert result.text == text                 # every piece fell back: the input, byte for byte
    kept = [r for r in result.report["regions"] if r.get("kept_g01") == "self-check"]
    assert kept and all(r["self_check_um"] > 20 for r in kept)


def test_piece_fallback_only_for_the_failing_piece(monkeypatch):
    real = pstream.fit_chain
    calls = []

    def fit_chain(points, tol, **kw):     # spoil the curve of the second chain only
        from nurbspost.core.fit import ChainFit, FitPiece
        fit = real(points, tol, **kw)
        calls.append(1)
        if len(calls) != 2:
            return fit
        return ChainFit(tuple(FitPiece(p.start, p.end, _shifted(p.curve, 5 * tol)
                                       if p.curve is not None else None, p.max_error, p.join,
                                       p.stats) for p in fit.pieces))

    monkeypatch.setattr(pstream, "fit_chain", fit_chain)
    t = np.linspace(0, np.pi, 80)
    arc = [f"X{20 * np.cos(s):.3f} Y{20 * np.sin(s):.3f}" for s in t]
    arc2 = [f"X{10 * np.cos(s):.3f} Y{10 * np.sin(s):.3f}" for s in t]    # another place
    text = "\n".join(["G21 G90 G94", "G00 X20 Y0 Z0", "G01 " + arc[0] + " F100", *arc[1:],
                      "G00 Z5", "G00 X10 Y0", "G01 Z0 F200", *arc2[1:], "M30"]) + "\n"
    prog = read_program(text, "two.nc")
    result = fit_program(prog, FitOptions(tol=0.005))
    assert verify_programs(prog, read_program(result.text, "o.nc"), 0.005).ok
    chains = [[p.curve is not None for p in fit.pieces] for _, fit in result.fits]
    assert any(chains[0]) and not any(chains[1])


def test_refusal_leaves_no_output_and_no_temp_file(tmp_path, monkeypatch):
    """When the check fails in a way no fallback fixes (here: the written curve is cut short,
    so the output cannot be read back), fit exits 1 with one line naming the input, and leaves
    neither the output nor a temporary file."""
    src = tmp_path / "arc.nc"
    src.write_text(_arc_program())
    real = pstream.chain_lines

    def truncated(*args, **kw):
        lines = list(real(*args, **kw))
        last_knot = max(i for i, t in enumerate(lines) if t.startswith("K"))
        return iter(lines[:last_knot] + lines[last_knot + 1:])

    monkeypatch.setattr(pstream, "chain_lines", truncated)
    out = tmp_path / "out.nc"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q"])
    assert r.exit_code == 1
    msg = r.output.strip().splitlines()
    assert len(msg) == 1 and "self-check" in msg[0] and str(src) in msg[0], r.output
    assert "Traceback" not in r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arc.nc"]


def test_refusal_when_a_line_is_lost(tmp_path, monkeypatch):
    """A kept G01 line missing from a chain's output is refused ("lost"), with or without
    curves in the chain."""
    src = tmp_path / "arc.nc"
    text = _arc_program()
    src.write_text(text)
    victim = text.splitlines()[20] + "\n"       # a G01 block inside the chain
    real_fit = pstream.fit_chain

    def half_kept(points, tol, **kw):         # the first half stays G01, the rest is a curve
        from nurbspost.core.fit import ChainFit, FitPiece
        m = len(points) // 2
        rest = real_fit(points[m:], tol, **kw).pieces
        return ChainFit((FitPiece(0, m, None, 0.0, "start", {"kept_g01": True}),)
                        + tuple(FitPiece(p.start + m, p.end + m, p.curve, p.max_error, "corner",
                                         p.stats) for p in rest))

    real = pstream.chain_lines

    def lossy(*args, **kw):
        return (line for line in real(*args, **kw) if line != victim)

    monkeypatch.setattr(pstream, "fit_chain", half_kept)
    monkeypatch.setattr(pstream, "chain_lines", lossy)
    out = tmp_path / "out.nc"
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(out), "-q"])
    assert r.exit_code == 1 and "lost" in r.output, r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arc.nc"]


# ---------------------------------------------------------------------------------------------
# DXF: broken drawings are one-line file:line errors in fit and discretize
# ---------------------------------------------------------------------------------------------
def _dxf_text(add):
    import io
    import ezdxf
    doc = ezdxf.new("R2000")
    add(doc.modelspace())
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue()


def _set_value(text, entity, code, value):
    """``text`` with the first ``code`` value after the ``0 / entity`` line set to ``value``;
    also returns the 1-based line of that value."""
    lines = text.split("\n")
    i = next(k for k in range(0, len(lines) - 1) if lines[k].strip() == "0"
             and lines[k + 1].strip() == entity)
    j = next(k for k in range(i + 2, len(lines), 2) if lines[k].strip() == str(code))
    lines[j + 1] = value
    return "\n".join(lines), j + 2


def _broken_drawings():
    ellipse = _dxf_text(lambda m: m.add_ellipse((0, 0), major_axis=(3, 0, 0), ratio=0.5))
    lines = ellipse.split("\n")
    i = lines.index("AcDbEllipse")
    j = next(k for k in range(i + 1, len(lines), 2) if lines[k].strip() == "11")
    for k in (j, j + 2, j + 4):
        lines[k + 1] = "0.0"                                   # major axis (0, 0, 0)
    zero_axis = "\n".join(lines)
    poly = _dxf_text(lambda m: m.add_polyline2d([(0, 0), (1, 0), (1, 1)]))
    poly_inf, poly_line = _set_value(poly, "POLYLINE", 70, "inf")
    line_nan, nan_line = _set_value(_dxf_text(lambda m: m.add_line((0, 0), (1, 1))),
                                    "LINE", 11, "nan")
    arc = _dxf_text(lambda m: m.add_arc((0, 0), 1, 0, 90))
    return {
        "truncated section": ("0\nSECTION", 2, "file ends after SECTION (truncated?)"),
        "polyline flag inf": (poly_inf, poly_line, "group code 70"),
        "coordinate nan": (line_nan, nan_line, "group code 11"),
        "truncated entities": (arc[:arc.rfind("\n", 0, arc.index("ENDSEC", arc.index("ENTITIES"))
                                              - 1) + 1], None, "has no ENDSEC"),
        "bad handle": (arc.replace("\n  5\n", "\n  5\nxyz\n  999\n", 1), None,
                       "not hexadecimal"),
        "zero major axis": (zero_axis, None, "no curves in drawing (skipped: 1 ELLIPSE"),
        "no EOF": (arc[:arc.rindex("EOF")].rstrip().rsplit("\n", 1)[0] + "\n", None,
                   "file ends without '0 EOF'"),
        "polyline without SEQEND": (poly.replace("SEQEND", "LINE", 1), None,
                                    "VERTEX or SEQEND expected"),
        "header code twice": (arc.replace("$ACADVER\n  1\n", "$ACADVER\n  1\nAC1015\n  1\n", 1),
                              None, "header variable $ACADVER: group code 1 twice"),
    }


@pytest.mark.parametrize("name", sorted(_broken_drawings()))
@pytest.mark.parametrize("command", ["fit", "discretize"])
def test_broken_dxf_is_a_one_line_error(tmp_path, name, command):
    text, line, needle = _broken_drawings()[name]
    src = tmp_path / "bad.dxf"
    src.write_text(text)
    args = [command, str(src), "-o", str(tmp_path / "out.nc")]
    if command == "discretize":
        args += ["--chord", "0.01"]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 1, (r.output, r.exception)
    msg = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(msg) == 1 and needle in msg[0], r.output
    where = f"{src}:{line}: " if line is not None else f"{src}:"
    assert msg[0].startswith("Error: " + where), msg[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.dxf"]


def test_dxf_entity_errors_name_the_entity_line(tmp_path):
    from nurbspost.dxf.reader import read_dxf
    text = _dxf_text(lambda m: m.add_arc((0, 0), 1, 0, 90, dxfattribs={"extrusion": (0, 1, 1)}))
    lines = text.split("\n")
    i = lines.index("ARC")
    j = next(k for k in range(i + 1, len(lines), 2) if lines[k].strip() == "210")
    for k in (j, j + 2, j + 4):
        lines[k + 1] = "0.0"                                   # extrusion (0, 0, 0)
    src = tmp_path / "z.dxf"
    src.write_text("\n".join(lines))
    with pytest.raises(InputError) as e:
        read_dxf(src)
    assert e.value.line == i + 1 and "zero extrusion" in str(e.value)


# ---------------------------------------------------------------------------------------------
# the top-level guard of the console script
# ---------------------------------------------------------------------------------------------
def test_guard_turns_a_bug_into_one_line(tmp_path, monkeypatch, capsys):
    from nurbspost.cli import main as climain
    from nurbspost.gcode import interpreter

    def broken(fv, feed_mode, scale, filename, line_no):
        raise ZeroDivisionError("float division")

    monkeypatch.setattr(interpreter, "feed_value", broken)
    monkeypatch.delenv(climain.DEBUG_ENV, raising=False)
    src = tmp_path / "in.nc"
    src.write_text("G21 G90\nG0 X0 Y0\nG1 X1 F100\nX2\nM30\n")
    out = tmp_path / "out.nc"
    with pytest.raises(SystemExit) as e:
        climain.main(["fit", str(src), "-o", str(out), "-q"])
    assert e.value.code == 1
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    # the input position: the file and the line the reader was at (the F word is on line 3)
    assert f"internal error in {src}:3: ZeroDivisionError: float division" in lines[0]
    assert "please report it" in lines[0] and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.nc"]


def test_guard_lets_the_exception_out_when_debugging(tmp_path, monkeypatch):
    from nurbspost.cli import main as climain
    from nurbspost.pipeline import stream as pf     # where the pipeline calls fit_chain

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(pf, "fit_chain", broken)
    src = tmp_path / "in.nc"
    src.write_text(_arc_program())
    monkeypatch.setenv(climain.DEBUG_ENV, "1")
    with pytest.raises(RuntimeError, match="boom"):
        climain.main(["fit", str(src), "-o", str(tmp_path / "o.nc"), "-q"])
    # and click's test runner (how the suite calls the commands) sees it too, without the env
    monkeypatch.delenv(climain.DEBUG_ENV)
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(tmp_path / "o.nc"), "-q"])
    assert isinstance(r.exception, RuntimeError)


def test_guard_keeps_usage_errors_and_library_errors(tmp_path, capsys):
    from nurbspost.cli import main as climain
    with pytest.raises(SystemExit) as e:
        climain.main(["fit", "--tol", "-1", "x.nc"])
    assert e.value.code == 2
    bad = tmp_path / "bad.nc"
    bad.write_text("G21\nG1 X1 (oops\n")
    with pytest.raises(SystemExit) as e:
        climain.main(["fit", str(bad), "-q"])
    assert e.value.code == 1
    assert capsys.readouterr().err.strip().endswith(f"{bad}:2: unclosed comment '('")


def test_console_script_guard_end_to_end(tmp_path):
    """The installed entry point, in a subprocess: a bug injected through sitecustomize-free
    means (a module run with -c) prints one line and exits 1."""
    src = tmp_path / "in.nc"
    src.write_text(_arc_program())
    code = ("import sys; import nurbspost.pipeline.stream as pf\n"
            "def boom(*a, **k): raise KeyError('x')\n"
            "pf.fit_chain = boom\n"
            "from nurbspost.cli.main import main\n"
            f"main(['fit', {str(src)!r}, '-o', {str(tmp_path / 'o.nc')!r}, '-q'])\n")
    env = {k: v for k, v in __import__("os").environ.items() if k != "NURBSPOST_DEBUG"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=120)
    assert r.returncode == 1
    assert len(r.stderr.strip().splitlines()) == 1 and "internal error" in r.stderr, r.stderr
    assert not (tmp_path / "o.nc").exists()


# ---------------------------------------------------------------------------------------------
# blind spots of the suite (issue 13, item 5)
# ---------------------------------------------------------------------------------------------
# An asymmetric rational cubic: one Bezier segment, so the point at t has the closed form
# sum(B_i(t) w_i P_i) / sum(B_i(t) w_i) with the Bernstein polynomials B_i (computed here,
# independently of the library). Reversing the weights moves the point at t = 0.3 by ~1.6 mm.
_RATIONAL_P = np.array([[0.0, 0.0, 0.0], [10.0, 20.0, 0.0], [30.0, 25.0, 0.0], [40.0, 0.0, 0.0]])
_RATIONAL_W = np.array([1.0, 4.0, 0.5, 1.0])


def _bezier_point(t, p, w):
    from math import comb
    n = len(p) - 1
    b = np.array([comb(n, i) * t ** i * (1 - t) ** (n - i) for i in range(n + 1)])
    return (b * w) @ p / (b * w).sum()


def _rational_dxf(path):
    import ezdxf
    doc = ezdxf.new("R2000")
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_rational_spline(_RATIONAL_P.tolist(), _RATIONAL_W.tolist(), degree=3)
    doc.saveas(path)


def test_asymmetric_rational_dxf_spline_point(tmp_path):
    from nurbspost.dxf.reader import read_dxf
    path = tmp_path / "r.dxf"
    _rational_dxf(path)
    (curve,) = read_dxf(path).elements
    a, b = curve.domain
    for t in (0.1, 0.3, 0.5, 0.8):
        expected = _bezier_point(t, _RATIONAL_P, _RATIONAL_W)
        assert np.allclose(curve(a + t * (b - a))[:3], expected, atol=1e-9), t
    # the check can fail: the reversed weights give another point
    wrong = _bezier_point(0.3, _RATIONAL_P, _RATIONAL_W[::-1])
    assert np.linalg.norm(wrong - _bezier_point(0.3, _RATIONAL_P, _RATIONAL_W)) > 1.0


def test_asymmetric_rational_dxf_spline_through_fit(tmp_path):
    """fit X.dxf writes the spline as drawn (G06.2 with its weights): the program read back
    passes through the independently computed points."""
    path = tmp_path / "r.dxf"
    _rational_dxf(path)
    out = tmp_path / "r.nc"
    r = CliRunner().invoke(cli, ["fit", str(path), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    prog = read_program(out.read_text(), "r.nc")
    curves = [b.element for b in prog.blocks if b.motion == "G6.2" and b.element is not None]
    assert len(curves) == 1
    c = curves[0]
    expected = np.array([_bezier_point(t, _RATIONAL_P, _RATIONAL_W) for t in np.linspace(0, 1, 21)])
    from nurbspost.core.distance import path_polylines, points_to_polylines
    d = points_to_polylines(expected, path_polylines([c], 1e-5))
    assert d.max() < 2e-3      # written at 3 decimals: control points rounded to 0.5 um


# G20 + G91 and G91 arcs: coordinates computed by hand, not by a second reading
def _ends(text):
    prog = read_program(text, "t.nc")
    return [(b.line_no, np.round(np.asarray(b.end[:3]), 6).tolist()) for b in prog.blocks
            if b.motion in ("G1", "G2", "G3")]


def test_inch_incremental_coordinates():
    text = "G20 G91 G94\nG1 X1 Y0.5 F10\nX-0.25 Z-0.1\nY2\nM30\n"
    assert _ends(text) == [
        (2, [25.4, 12.7, 0.0]),
        (3, [19.05, 12.7, -2.54]),
        (4, [19.05, 12.7 + 50.8, -2.54]),
    ]


def test_incremental_after_absolute_and_units_switch():
    text = "G21 G90\nG0 X10 Y10\nG91 G1 X5 F100\nG20\nX1\nG90 G21\nG1 X0\nM30\n"
    assert _ends(text) == [(3, [15.0, 10.0, 0.0]), (5, [40.4, 10.0, 0.0]), (7, [0.0, 10.0, 0.0])]


def test_incremental_arcs():
    # G91 G3 from (10, 0): end 10 mm back and 10 up, centre I-10 J0 (incremental, the
    # default G91.1): a quarter circle of radius 10 about the origin, counter-clockwise
    prog = read_program("G21 G90\nG0 X10 Y0\nG91 G3 X-10 Y10 I-10 J0 F100\nG2 X10 Y10 R10\nM30\n",
                        "a.nc")
    arcs = [b for b in prog.blocks if b.motion in ("G2", "G3")]
    a, b = arcs
    assert np.allclose(a.end[:3], [0, 10, 0]) and np.allclose(a.element.center[:2], [0, 0])
    assert np.isclose(a.element.sweep, np.pi / 2)
    assert np.allclose(a.element.at(0.5)[:2], [10 * np.cos(np.pi / 4), 10 * np.sin(np.pi / 4)])
    # then G2 X10 Y10 R10 (incremental end): from (0, 10) to (10, 20), clockwise, centre (10, 10)
    assert np.allclose(b.end[:3], [10, 20, 0]) and np.allclose(b.element.center[:2], [10, 10])
    assert np.isclose(b.element.sweep, -np.pi / 2)
    assert np.allclose(b.element.at(0.5)[:2], [10 - 10 * np.cos(np.pi / 4),
                                                10 + 10 * np.sin(np.pi / 4)])
    # inch and incremental arc: everything scaled by 25.4
    prog = read_program("G20 G90\nG0 X1 Y0\nG91 G3 X-1 Y1 I-1 J0 F10\nM30\n", "i.nc")
    (arc,) = [b for b in prog.blocks if b.motion == "G3"]
    assert np.allclose(arc.end[:3], [0, 25.4, 0]) and np.allclose(arc.element.center[:2], [0, 0])
    assert np.isclose(arc.element.radius, 25.4)


def test_chain_with_absurd_coordinates_stays_g01(tmp_path):
    """verify's s8 note: a chain through X1e300 (a typo'd CAM number) crashed the fitter in the
    corner test (nan turning angle). A chain with a coordinate beyond 2^36 mm stays G01."""
    import numpy as np
    from click.testing import CliRunner

    from nurbspost.cli.main import cli
    from nurbspost.core.fit import fit_chain

    t = np.linspace(0, np.pi, 120)
    pts = np.c_[10 * np.cos(t), 10 * np.sin(t), np.zeros_like(t)]
    far = np.vstack([pts, [[1e300, 0.0, 0.0]], pts[::-1]])
    fit = fit_chain(far, 0.005)
    assert len(fit.pieces) == 1 and fit.pieces[0].curve is None
    assert "beyond" in fit.pieces[0].stats["rule"]
    assert len(fit_chain(pts, 0.005).curves) == 1          # the same arc alone is fitted
    lines = ["G21 G90 G17", "G0 X10 Y0 Z5", "G1 Z-1 F500"]
    lines += [f"X{p[0]:.3f} Y{p[1]:.3f}" for p in pts] + ["X1" + "0" * 300 + " Y0"]
    lines += [f"X{p[0]:.3f} Y{p[1]:.3f}" for p in pts[::-1]] + ["G0 Z5", "M30"]
    src = tmp_path / "far.nc"
    src.write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(cli, ["fit", str(src), "-o", str(tmp_path / "o.nc"), "-q"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "o.nc").read_text() == src.read_text()


def test_sigterm_removes_the_temporary_output(tmp_path):
    """qa s8: SIGTERM (a CAM hook's time-out) during `fit -o OUT` left the temporary file beside
    OUT; it now ends the command as Ctrl-C does: nothing written, nothing left."""
    import glob
    import os
    import signal
    import time

    src = tmp_path / "in.nc"
    src.write_text(_arc_program())
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    code = ("import time; import nurbspost.pipeline.stream as pf\n"
            "def slow(*a, **k): time.sleep(60)\n"
            "pf.fit_chain = slow\n"
            "from nurbspost.cli.main import main\n"
            f"main(['fit', {str(src)!r}, '-o', {str(out_dir / 'o.nc')!r}, '-q', '--jobs', '1'])\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not os.listdir(out_dir) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert os.listdir(out_dir), "the temporary output never appeared"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert os.listdir(out_dir) == [], (os.listdir(out_dir), err)
    assert not glob.glob(str(out_dir / ".nurbspost*"))
