"""QA regression tests (session 5): bugs found by the independent checker (qa) and fixed by
their owners. Each test reads the written bytes itself (no nurbspost reader), so a bug shared
by writer and reader cannot hide."""

import re

import numpy as np
import pytest
from scipy.interpolate import BSpline

from nurbspost.pipeline.fit import fit_path
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.verify import verify_files

WORD = re.compile(r"([A-Z])([-+]?(?:\d+\.?\d*|\.\d+))")


def _ellipse_program(n=300):
    th = np.linspace(0, 2 * np.pi, n)
    lines = ["%", "(QA CR ONLY)", "G21 G90 G94 G17", "G0 X20. Y0. Z1.", "G1 Z-0.5 F300"]
    lines += [f"G1 X{20 * np.cos(t):.3f} Y{12 * np.sin(t):.3f}" + (" F1500" if i == 0 else "")
              for i, t in enumerate(th[1:])]
    return lines + ["G0 Z5.", "M30", "%"], np.c_[20 * np.cos(th), 12 * np.sin(th)]


def _g062_curves(lines):
    """(knots, control points XY) of every G06.2 curve in ``lines``, read from the text."""
    curves, cur = [], None
    for line in lines:
        d = {k: float(v) for k, v in WORD.findall(line.replace(" ", ""))}
        if line.startswith("G06.2"):
            cur = ([d["K"]], [(d["X"], d["Y"])])
            curves.append(cur)
        elif cur is not None and line.startswith("K"):
            cur[0].append(d["K"])
            if "X" in d or "Y" in d:
                cur[1].append((d.get("X", cur[1][-1][0]), d.get("Y", cur[1][-1][1])))
        else:
            cur = None
    return [(np.array(k), np.array(c)) for k, c in curves]


def _max_point_to_polylines(points, polylines):
    worst = 0.0
    for p in points:
        best = np.inf
        for q in polylines:
            if len(q) == 1:
                best = min(best, float(np.linalg.norm(q[0] - p)))
                continue
            a, ab = q[:-1], np.diff(q, axis=0)
            t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-30), 0, 1)
            best = min(best, float(np.linalg.norm(a + t[:, None] * ab - p, axis=1).min()))
        worst = max(worst, best)
    return worst


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_cr_only_program_is_written_with_cr_only(tmp_path, jobs):
    """03:24 qa FINDING 1 (fixed by stream 9fbb1aa): a CR-only file (classic Mac line ends) was
    fitted, but its curve lines were written with LF, so the output mixed CR and LF and our own
    verify refused it ("unexpected character '%'")."""
    lines, pts = _ellipse_program()
    src, out = tmp_path / "cr.nc", tmp_path / "out.nc"
    src.write_bytes(("\r".join(lines) + "\r").encode())
    report = fit_path(str(src), str(out), FitOptions(tol=0.005), jobs=jobs)
    data = out.read_bytes()
    assert b"\n" not in data, "every line of a CR-only program ends in CR"
    got = data.decode().split("\r")
    assert got[-1] == "" and len(got) - 1 <= len(lines)
    kept = [ln for ln in lines if not ln.startswith("G1 X")]
    assert [ln for ln in got if ln in kept] == kept, "kept lines in order, byte for byte"
    curves = _g062_curves(got)
    assert report["nurbs_curves"] == len(curves) >= 1
    # every input point within tol of the written path (curves sampled densely, kept G1 lines
    # as their end points), as point-to-segment distance
    samples = [BSpline(k, c, 3)(np.linspace(k[3], k[-4], 20000)) for k, c in curves]
    g1 = [(float(m["X"]), float(m["Y"])) for m in
          (dict(WORD.findall(ln.replace(" ", ""))) for ln in got if ln.startswith("G1 X"))]
    assert _max_point_to_polylines(pts, samples + [np.array(p)[None] for p in g1]) <= 0.005 + 1e-4
    v = verify_files(str(src), str(out), 0.005)
    assert v.ok


# ---- lead's fixes of s5 findings 2, 3, 4, 6 (fit_text; the written text read here) -------------

from nurbspost.pipeline.hooks import fit_text  # noqa: E402


def _semicircle(x0, n=150, prefix="G1 "):
    th = np.linspace(0, np.pi, n)
    return [f"{prefix}X{x0 + 10 - 10 * np.cos(t):.3f} Y{6 * np.sin(t):.3f}" for t in th[1:]]


def test_mcall_positions_are_not_fitted():
    """03:24 qa FINDING 2 (fixed by lead f5f7019): under Sinumerik MCALL every motion block
    calls the cycle at its end point, but the G1 positions under it were fitted into one curve
    (199 drilling positions -> 1 G06.2). The positions stay as written; the chain after the
    modal call is cancelled is fitted."""
    holes = _semicircle(0)
    lines = (["G17 G90 G710", "G0 X0 Y0 Z5.", "MCALL CYCLE81(5,0,1,-5)"] + holes
             + ["MCALL", "G0 X20. Y0.", "G1 Z-0.5 F400"] + _semicircle(20) + ["G0 Z5.", "M30", ""])
    out, report = fit_text("\n".join(lines), tol=0.005)
    got = out.splitlines()
    i = got.index("MCALL CYCLE81(5,0,1,-5)")
    assert got[i + 1:i + 1 + len(holes)] == holes, "every position under MCALL kept byte for byte"
    assert report["nurbs_curves"] >= 1 and out.count("G06.2") == report["nurbs_curves"]


def test_sinumerik_language_lines_pass_through():
    """03:24 qa FINDING 3 (fixed by lead f5f7019): T="EM6", CYCLE832(..), MSG(".."), R1=5 and
    X=R1 were refused (exit 1), so a Sinumerik CAM program could not be fitted at all. They
    pass through in order; a move to X=R1 is not followed by a curve from an assumed position."""
    lang = ['T="EM6" D1', "M6", "CYCLE832(0.005,_FINISH,1)", 'MSG("FINISH")', "R1=25 R2=3"]
    lines = (["G17 G90 G710"] + lang + ["G0 X0 Y0 Z5.", "G1 Z-0.5 F400"]
             + [s + (" F2000" if i == 0 else "") for i, s in enumerate(_semicircle(0))]
             + ["G1 X=R1 Y=R2"] + _semicircle(30) + ["CYCLE832(0.01,_OFF,1)", "M30", ""])
    out, report = fit_text("\n".join(lines), tol=0.005, format="bspline")
    got = out.splitlines()
    kept = lang + ["G1 X=R1 Y=R2", "CYCLE832(0.01,_OFF,1)"]
    assert [ln for ln in got if ln in kept] == kept
    assert report["nurbs_curves"] >= 2 and len(got) < len(lines) / 3
    j = got.index("G1 X=R1 Y=R2")
    nxt = next(ln for ln in got[j + 1:] if re.match(r"(G1 |BSPLINE|X)", ln))
    assert nxt == _semicircle(30)[0], "the first move after X=R1 stays as written"


def test_three_axis_g93_chain_is_converted_with_its_implied_feed():
    """03:39 qa FINDING 4 (fixed by lead 50c5882): --g93-to-g94 did nothing on an XYZ-only G93
    chain (3-axis posts that write G93). The chain of constant implied feed 1500 mm/min is now
    one G94 curve at that feed within tol of every point, with G93 restated after it."""
    th = np.linspace(0, np.pi, 120)
    pts = np.round(np.c_[30 - 30 * np.cos(th), 20 * np.sin(th)], 3)
    lines = ["G21 G90 G17 G94", "G0 X0 Y0 Z1", "G1 Z-0.5 F300", "G93"]
    lines += [f"G1 X{b[0]:.3f} Y{b[1]:.3f} F{1500 / np.hypot(*(b - a)):.3f}" for a, b in zip(pts[:-1], pts[1:])]
    lines += ["G94", "G0 Z5", "M30", ""]
    out, report = fit_text("\n".join(lines), tol=0.005, g93_to_g94=True)
    got = out.splitlines()
    assert len(got) < len(lines) / 3
    k = next(i for i, ln in enumerate(got) if ln.startswith("G06.2"))
    assert got[k - 1] == "G94", "the curve is written in G94"
    feed = float(re.search(r"F([\d.]+)", got[k]).group(1))
    assert abs(feed - 1500) <= 0.02 * 1500
    assert "G93 G01" in got[k:], "G93 restated after the curve"
    curves = _g062_curves(got)
    samples = [BSpline(kn, c, 3)(np.linspace(kn[3], kn[-4], 20000)) for kn, c in curves]
    g1 = [np.array([[float(m["X"]), float(m["Y"])]]) for m in
          (dict(WORD.findall(ln.replace(" ", ""))) for ln in got if ln.startswith("G1 X"))]
    assert _max_point_to_polylines(pts, samples + g1) <= 0.005 + 1e-4


def test_an_input_bspline_ended_by_a_moving_g1_is_read():
    """04:03 qa FINDING 6 (fixed by lead cb08a60): a CAM system's BSPLINE in an input program
    (ended by a moving 'G1 X.. Y..', no PL) refused the whole program. It passes through byte
    for byte and the chain after it is fitted, starting where the G1 after the spline ends."""
    spline = ["BSPLINE SD=3 X10. Y5. F2000", "X20. Y-5.", "X30. Y5.", "X40. Y0.", "G1 X41. Y0."]
    chain = _semicircle(41, prefix="")
    lines = ["G17 G90 G710", "G0 X0 Y0 Z5.", "G1 Z-0.5 F400", "G64"] + spline + chain + ["G0 Z5.", "M30", ""]
    out, report = fit_text("\n".join(lines), tol=0.005, format="bspline")
    got = out.splitlines()
    i = got.index(spline[0])
    assert got[i:i + len(spline)] == spline, "the input's spline and its ending G1 kept in order"
    assert report["nurbs_curves"] >= 1 and len(got) < len(lines) / 2
