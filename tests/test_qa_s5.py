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
