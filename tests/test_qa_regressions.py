"""QA regression tests (sessions 3 and 4): bugs found by the independent checker (qa) and fixed by
their owners. Each test reads the written text itself (no nurbspost reader), so a bug shared
by writer and reader cannot hide."""

import re
from pathlib import Path

import numpy as np
import pytest

from scipy.interpolate import BSpline

from nurbspost.pipeline.hooks import fit_text
from nurbspost.pipeline.io import read_text

CORPUS = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpus"
WORD = re.compile(r"([A-Z])([-+]?(?:\d+\.?\d*|\.\d+))")


def _program_with_own_g64():
    lines = ["G21 G90 G17 G94", "G64 P0.01 Q0.01", "G0 X20. Y0. Z0."]
    for t in np.linspace(0, np.pi, 300)[1:]:
        lines.append(f"X{20 * np.cos(t):.3f} Y{20 * np.sin(t):.3f}")
    lines[3] = "G1 " + lines[3] + " F2000."
    lines.append("G2 X20. Y0. I20. J0.")            # an arc the fit leaves alone
    for t in np.linspace(0, np.pi, 300)[1:]:
        lines.append(f"G1 X{20 * np.cos(t):.3f} Y{-20 * np.sin(t):.3f}" if t < 0.011 else
                     f"X{20 * np.cos(t):.3f} Y{-20 * np.sin(t):.3f}")
    return "\n".join(lines + ["M30", ""])


@pytest.mark.parametrize("fmt", ["g5", "g5.2"])
def test_lcnc_formats_restore_the_programs_g64(fmt):
    """23:03 qa -> fit/lead: g5/g5.2 wrote 'G64 P.. Q..' before each chain and never restated
    the program's own G64, so every unfitted move after the first curve ran with another blend
    tolerance. After each chain with curves the program's own mode is stated again, so the
    program's tail (M30 here) runs under the mode the program set. (The move INTO a chain, the
    G2 arc here, runs under the chain's tighter mode by design: LinuxCNC blends a corner by
    the mode in force when the move ending there was read.)"""
    text = _program_with_own_g64()
    out, report = fit_text(text, tol=0.005, format=fmt)
    assert report["nurbs_curves"] >= 2
    mode, restores, last_mode_before_m30 = None, 0, None
    for line in out.splitlines():
        if line.startswith("G64"):
            mode = re.sub(r"\s+", " ", line.upper())
            restores += mode.startswith("G64 P0.01")
        elif line.startswith("M30"):
            last_mode_before_m30 = mode
    assert last_mode_before_m30 is not None and last_mode_before_m30.startswith("G64 P0.01")
    assert restores >= 1 + 2      # the program's own line, then once after each of the 2 chains


def test_g52_never_bigger_on_51meander():
    """23:28 qa -> fit: --format g5.2 grew linuxcnc__51MeanderAve.ngc 901 -> 916 lines
    (uniform-knot refits and G64 lines were not counted against the G01 lines)."""
    path = CORPUS / "linuxcnc__51MeanderAve.ngc"
    if not path.exists():
        pytest.skip("corpus absent")
    text = read_text(str(path))
    out, report = fit_text(text, tol=0.005, format="g5.2", name=path.name)
    n_in, n_out = len(text.splitlines()), len(out.splitlines())
    assert n_out <= n_in and report["output_lines"] == n_out
    assert report["nurbs_curves"] >= 1


def _semicircle_with_repeats():
    """R20 semicircle, 0.5 deg steps; the first G1 repeats the G0 position and every 7th
    point is written twice (zero-length G01 moves, as CAM systems write them)."""
    lines = ["G21 G90 G17 G94", "G0 X0. Y0. Z0.", "G1 X0. Y0. F2000."]
    pts = [(0.0, 0.0)]
    for i, t in enumerate(np.linspace(0, np.pi, 361)[1:]):
        p = (round(20 - 20 * np.cos(t), 3), round(20 * np.sin(t), 3))
        lines.append(f"X{p[0]:.3f} Y{p[1]:.3f}")
        pts.append(p)
        if i % 7 == 0:
            lines.append(lines[-1])
    return "\n".join(lines + ["M30", ""]), np.array(pts)


def _lcnc_g52_path(text):
    """Points of the path of a LinuxCNC program (G0/G1 lines and G5.2 ... G5.3 NURBS on
    LinuxCNC's uniform clamped knots, the current position as first control point), dense."""
    pos = np.zeros(2)
    out = [pos.copy()]
    cps = None
    order = 4
    for raw in text.splitlines():
        code = re.sub(r"\([^)]*\)", "", raw).split(";")[0].upper()
        d = {k: float(v) for k, v in WORD.findall(code.replace(" ", ""))}
        if cps is not None:
            if "G" in d and abs(d["G"] - 5.3) < 1e-9:
                n = len(cps) - 1
                knots = [0.0 if i < order else float(min(i - order + 1, n - order + 2))
                         for i in range(n + order + 1)]
                c = BSpline(np.array(knots), np.array(cps), order - 1)
                u = np.linspace(0, knots[-1], 20000)
                out.extend(c(u))
                pos = np.array(cps[-1])
                cps = None
            else:
                cps.append([d.get("X", cps[-1][0]), d.get("Y", cps[-1][1])])
                assert d.get("P", 1.0) == 1.0
            continue
        if "G" in d and abs(d["G"] - 5.2) < 1e-9:
            order = int(d.get("L", 4))
            cps = [list(pos), [d.get("X", pos[0]), d.get("Y", pos[1])]]
            continue
        if "X" in d or "Y" in d:
            pos = np.array([d.get("X", pos[0]), d.get("Y", pos[1])])
            out.append(pos.copy())
    return np.array(out)


def _max_point_distance(points, path):
    a, b = path[:-1], path[1:]
    ab = b - a
    l2 = np.maximum((ab * ab).sum(1), 1e-30)
    worst = 0.0
    for p in points:
        t = np.clip(((p - a) * ab).sum(1) / l2, 0, 1)
        worst = max(worst, np.linalg.norm(a + t[:, None] * ab - p, axis=1).min())
    return worst


def test_g52_fits_a_chain_with_repeated_points():
    """22:49 qa -> fit: --format g5.2 raised 'points[0] and points[1] coincide' (exit 1,
    internal error) on any chain with a zero-length G01; g06.2/g5/bspline fitted it
    (fixed in 1cd36d7)."""
    text, pts = _semicircle_with_repeats()
    out, report = fit_text(text, tol=0.005, format="g5.2")
    assert report["status"] == "fitted"
    assert out.count("G5.2") >= 1, "the smooth semicircle is written as G5.2"
    assert len(out.splitlines()) < len(text.splitlines()) / 3
    path = _lcnc_g52_path(out)
    # 20000 samples per curve: chord sagitta of the sampling well under 0.1 um at R20
    assert _max_point_distance(pts, path) <= 0.005 + 1e-4


def _raster_pass(seed=0, n=2000):
    """One reversed XZ raster pass, 0.05 mm steps, 1 um rounding noise (as CAM writes)."""
    rng = np.random.default_rng(seed)
    x = np.linspace(100, 0, n)
    z = 2 * np.sin(x / 9) * np.cos(0.1) + rng.integers(-1, 2, n) * 0.001
    lines = ["G21 G90 G17 G94", "G0 X100. Y0.7 Z5.", f"G1 X{x[0]:.3f} Y0.700 Z{z[0]:.3f} F3000"]
    lines += [f"X{a:.3f} Z{b:.3f}" for a, b in zip(x[1:], z[1:])]
    return "\n".join(lines + ["M30", ""])


def _g062_start_mismatches(out):
    """(curves, curves whose first control point is not the position reached)."""
    pos, n, bad = {}, 0, 0
    for line in out.splitlines():
        d = {k: float(v) for k, v in WORD.findall(line.replace(" ", ""))}
        if line.startswith("G06.2"):
            n += 1
            bad += any(abs(d[a] - pos.get(a, 0.0)) > 1e-9 for a in "XYZ" if a in d)
        for a in "XYZ":
            if a in d:
                pos[a] = d[a]
    return n, bad


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_curve_starts_where_the_tool_is(seed):
    """qa 23:28: a curve's end control points were up to 1 um off the input point (G06.2 first
    control point != position: Fanuc alarm PS5117; a jump between consecutive curves): the
    small dense KKT solve of knot removal lost the interpolated ends to rounding."""
    out, report = fit_text(_raster_pass(seed), tol=0.005)
    n, bad = _g062_start_mismatches(out)
    assert n >= 1 and report["nurbs_curves"] == n
    assert bad == 0


# ---- session 4: what the program cannot see (qa FINDINGS 1, 2, 4, 3) -------------------------

def _arc_lines(n0, n1, r=20.0, steps=200, prefix="G1 "):
    return [f"{prefix}X{r * np.cos(i / steps * np.pi / 2):.3f} Y{r * np.sin(i / steps * np.pi / 2):.3f}"
            for i in range(n0, n1)]


def _incremental_semicircle(n=120, r=10.0):
    pts = np.round([(r * np.cos(i / n * np.pi), r * np.sin(i / n * np.pi)) for i in range(n + 1)], 3)
    return [f"X{d[0]:.3f} Y{d[1]:.3f}" for d in np.diff(pts, axis=0)]


def _run_xyz(text, start=(0.0, 0.0, 0.0), block_delete=False, call_moves=(0.0, 0.0, 0.0)):
    """Simulate the XYZ end points of a program (G90/G91, G0/G1, G06.2 with K blocks, M98
    calls that move the tool by ``call_moves``, '/' lines skipped when ``block_delete``).
    Returns (end position, [(line, first control point, position) of every G06.2])."""
    pos = np.array(start, float)
    inc = False
    in_curve = False
    starts = []
    for raw in text.splitlines():
        line = raw.strip()
        if block_delete and line.startswith("/"):
            continue
        code = re.sub(r"\([^)]*\)", "", line).upper().lstrip("/")
        words = WORD.findall(code.replace(" ", ""))
        d = {k: float(v) for k, v in words}
        gs = [float(v) for k, v in words if k == "G"]
        if in_curve and words and words[0][0] == "K" and not gs:
            for i, a in enumerate("XYZ"):
                if a in d:
                    pos[i] = d[a]
            continue
        in_curve = False
        if 90.0 in gs:
            inc = False
        if 91.0 in gs:
            inc = True
        if "M" in d and d["M"] == 98:
            pos = pos + np.asarray(call_moves, float)
            continue
        if any(abs(g - 6.2) < 1e-9 for g in gs):
            cp = pos.copy()
            for i, a in enumerate("XYZ"):
                if a in d:
                    cp[i] = d[a]
            starts.append((raw, cp, pos.copy()))
            in_curve = True
            continue
        for i, a in enumerate("XYZ"):
            if a in d:
                pos[i] = pos[i] + d[a] if inc else d[a]
    return pos, starts


def _assert_same_motion(text, out, **scenario):
    end_in, _ = _run_xyz(text, **scenario)
    end_out, starts = _run_xyz(out, **scenario)
    for raw, cp, pos in starts:
        assert np.allclose(cp, pos, atol=1e-6), f"{scenario}: {raw!r} starts at {cp}, the tool is at {pos}"
    assert np.allclose(end_in, end_out, atol=2e-3), f"{scenario}: ends at {end_out}, the input at {end_in}"


def test_a_curve_after_block_deleted_moves_starts_where_the_tool_is():
    """01:09 qa FINDING 1: after '/G1 ...' lines the next curve started at the /-line's end,
    right only with the block-delete switch off (on: Fanuc PS5117 or a jump)."""
    text = "\n".join(["G21 G90 G94", "G0 X20. Y0. Z1.", "G1 Z0 F300"] + _arc_lines(1, 60)
                     + ["/" + s for s in _arc_lines(60, 70)] + _arc_lines(70, 200, prefix="") + ["M30", ""])
    out, report = fit_text(text, tol=0.005)
    assert report["nurbs_curves"] >= 2 and out.count("G06.2") == report["nurbs_curves"]
    for block_delete in (False, True):
        _assert_same_motion(text, out, block_delete=block_delete)


def test_a_g91_chain_from_an_unknown_start_is_not_made_absolute():
    """01:16 qa FINDING 2: a program (or subprogram file) that starts in G91 from wherever the
    machine is had its chain written as G90 + G06.2 from an assumed origin."""
    text = "\n".join(["%", "O2000 (SUB)", "G21 G91 G94 G17", "G1 F300"] + _incremental_semicircle()
                     + ["G90", "M99", "%", ""])
    out, _ = fit_text(text, tol=0.005)
    for start in ((0.0, 0.0, 0.0), (5.0, 7.0, 3.0)):
        _assert_same_motion(text, out, start=start)


def test_a_chain_after_a_subprogram_call_keeps_its_first_move():
    """01:25 qa FINDING 4: after M98 the position is unknown, but the next chain's curve
    started at the position before the call."""
    text = "\n".join(["%", "O1000", "G21 G90 G94 G17", "G0 X10. Y0. Z1.", "G1 Z-1. F200", "M98 P2000"]
                     + [f"G1 X{10 * np.cos(i / 100 * np.pi):.3f} Y{10 * np.sin(i / 100 * np.pi):.3f}"
                        for i in range(1, 101)] + ["M30", "%", ""])
    out, report = fit_text(text, tol=0.005)
    assert report["nurbs_curves"] >= 1
    for call_moves in ((0.0, 0.0, 0.0), (3.0, -2.0, 1.0)):
        _assert_same_motion(text, out, call_moves=call_moves)


def test_a_goto_target_inside_a_chain_is_kept():
    """01:16 qa FINDING 3: 'GOTO 600' jumped to N600 inside a chain that was fitted away."""
    lines = ["G21 G90 G94 G17", "G0 X10. Y0. Z1.", "G1 Z-1. F300"]
    lines += [f"N{100 + 10 * i} G1 X{10 * np.cos(i / 100 * np.pi):.3f} Y{10 * np.sin(i / 100 * np.pi):.3f}"
              for i in range(1, 101)]
    lines[10:10] = ["GOTO 600"]
    text = "\n".join(lines + ["M30", ""])
    out, _ = fit_text(text, tol=0.005)
    target = [ln for ln in lines if ln.startswith("N600 ")]
    assert len(target) == 1
    assert [ln for ln in out.splitlines() if ln.startswith("N600 ")] == target


def test_a_g91_chain_after_a_tool_change_is_not_made_absolute():
    """01:36 qa (FINDING 4 note; fixed in 1c95e97): M6 runs the control's tool-change macro,
    which moves Z (often XY) to the change position, but a G91 chain after 'T2 M6' was written
    as G90 + G06.2 from the position before the change."""
    text = "\n".join(["G21 G90 G94 G17", "G0 X10. Y10. Z1.", "T2 M6", "G91 G1 F200"]
                     + _incremental_semicircle() + ["G90", "M30", ""])
    out, _ = fit_text(text, tol=0.005)
    for moves in ((0.0, 0.0, 0.0), (0.0, 0.0, 50.0), (-3.0, 4.0, 50.0)):
        _assert_same_motion(text.replace("T2 M6", "T2 M98 (tool change macro)"),
                            out.replace("T2 M6", "T2 M98 (tool change macro)"), call_moves=moves)
