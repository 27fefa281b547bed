"""The fitter's per-call cost, with and without the compiled kernels (core/kernels*.py).

Makes an N-line raster (``bench_fit.raster``), records the ``fit_chain`` calls the streamed
fit makes on it, and replays them: CPU per fitted region with the kernels and with the numpy
code (``kernels.ENABLED`` off), a digest of every piece's raw floats (both must agree), and
the CPU per call of the numerics the fitter's decisions call (a refit with the writer's
rounding, a candidate's foot points, guards, band bound and contour check, a curvature
sampling, a region's three-point radii), on the candidates the replay met. Figures are process CPU seconds, best of ``--repeat``; the load
average is printed beside them (the machine is shared).

    python bench/bench_fitcore.py [--lines 20000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_fit import raster  # noqa: E402

from nurbspost.core import fit_problem, kernels, knots  # noqa: E402
from nurbspost.core.distance import segment_band_bounds  # noqa: E402
from nurbspost.core.fit import fit_chain  # noqa: E402
from nurbspost.core.lsq import SchoenbergWhitneyError  # noqa: E402
from nurbspost.core.smoothing import three_point_radius  # noqa: E402
import nurbspost.pipeline.stream as stream  # noqa: E402
from nurbspost.pipeline.fit import fit_path  # noqa: E402
from nurbspost.pipeline.options import FitOptions  # noqa: E402


def record(n_lines: int):
    """The ``fit_chain`` calls (points, tol, keyword arguments) of the streamed fit."""
    calls = []
    real = stream.fit_chain

    def recording(points, tol, **kw):
        kw2 = dict(kw)
        kw2.pop("on_piece", None)
        calls.append((np.array(points), tol, kw2))
        return real(points, tol, **kw)

    with tempfile.TemporaryDirectory() as tmp:
        src = raster(Path(tmp) / "raster.nc", n_lines)
        stream.fit_chain = recording
        try:
            fit_path(str(src), str(Path(tmp) / "out.nc"), FitOptions(tol=0.005), jobs=1)
        finally:
            stream.fit_chain = real
    return calls


def replay(calls):
    """CPU seconds, fitted regions and a digest of the pieces' raw floats."""
    h = hashlib.sha256()
    regions = 0
    c0 = time.process_time()
    for points, tol, kw in calls:
        for p in fit_chain(points, tol, **kw).pieces:
            h.update(f"{p.start} {p.end} {p.join} {p.max_error!r}".encode())
            if p.curve is not None:
                regions += 1
                h.update(p.curve.knots.tobytes())
                h.update(p.curve.control_points.tobytes())
    return time.process_time() - c0, regions, h.hexdigest()[:16]


def best(f, repeat):
    out = None
    for _ in range(repeat):
        c0 = time.process_time()
        f()
        c = time.process_time() - c0
        out = c if out is None else min(out, c)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lines", type=float, default=2e4)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    calls = record(int(args.lines))
    print(f"{int(args.lines)}-line raster: {len(calls)} fit_chain calls, "
          f"{sum(len(c[0]) for c in calls)} points; kernels {'on' if kernels.ENABLED else 'off'}")
    if not kernels.ENABLED:
        print("numba not installed or NURBSPOST_JIT=0: only the numpy code is timed")
    # the candidates the fitter met: every refit's region and knots
    met = []
    real = fit_problem._fit_with_knots

    def capturing(prob, interior):
        met.append((prob, np.array(interior, dtype=float)))
        return real(prob, interior)

    knots._fit_with_knots = capturing
    try:
        replay(calls)  # warm, and the candidates
    finally:
        knots._fit_with_knots = real
    modes = [("kernels", True), ("numpy", False)] if kernels.ENABLED else [("numpy", False)]
    digests = set()
    for name, on in modes:
        kernels.ENABLED = on
        cpu, regions, digest = None, 0, ""
        for _ in range(args.repeat):
            c, regions, digest = replay(calls)
            cpu = c if cpu is None else min(cpu, c)
        digests.add(digest)
        print(f"  replay ({name:7s}) {cpu:7.3f} s CPU, {regions} fitted regions, "
              f"{1e3 * cpu / max(regions, 1):6.2f} ms per region, digest {digest}")
    kernels.ENABLED = modes[0][1]
    if len(digests) > 1:
        print("  DIGESTS DIFFER: the kernels changed a decision")

    def refits():
        for prob, interior in met:
            prob._refits = None  # time the refit itself, not the memo
            try:
                prob.quantizer.curve(fit_problem._fit_with_knots(prob, interior))
            except SchoenbergWhitneyError:
                pass

    cands = []
    for prob, interior in met[::3]:
        try:
            cands.append((prob, prob.quantizer.curve(fit_problem._fit_with_knots(prob, interior))))
        except SchoenbergWhitneyError:
            pass
    feet = [prob.foot_points(w)[1] for prob, w in cands]

    def foot():
        for prob, w in cands:
            prob.foot_points(w)

    def guards():
        for (prob, w), uf in zip(cands, feet):
            prob.guards(w, uf)

    def band():
        for (prob, w), uf in zip(cands, feet):
            segment_band_bounds(w, prob.points, uf)

    # the contour check as the fitter calls it: on candidates whose points and guards pass
    judged = [(prob, w, uf) for (prob, w), uf in zip(cands, feet)
              if prob.foot_points(w)[0].max(initial=0.0) <= prob.tol
              and prob.guards(w, uf).max(initial=-1.0) <= 0.0]

    def contour():
        for prob, w, uf in judged:
            prob.contour_violations(w, uf)

    regions = list({id(prob): prob for prob, _ in met}.values())

    def radius():
        for prob in regions:
            three_point_radius(prob.points)

    samples = []
    for _, w in cands[::2]:
        e = np.unique(w.knots)
        u = np.concatenate([(e[:-1, None] + np.arange(20) / 20 * np.diff(e)[:, None]).ravel(),
                            e[-1:]])
        samples.append((w, u))

    def curvature():
        for w, u in samples:
            w.curvature(u)

    print(f"  per call, best of {args.repeat} (us):  {'':24s}" + "".join(f"{n:>10s}" for n, _ in modes))
    for label, f, count in (("refit + writer's rounding", refits, len(met)),
                            ("foot points", foot, len(cands)), ("guards", guards, len(cands)),
                            ("band bound", band, len(cands)),
                            ("contour check of a passing candidate", contour, len(judged)),
                            ("three-point radius of a region", radius, len(regions)),
                            ("curvature (20 per span)", curvature, len(samples))):
        row = []
        for _, on in modes:
            kernels.ENABLED = on
            row.append(1e6 * best(f, args.repeat) / max(count, 1))
        kernels.ENABLED = modes[0][1]
        print(f"    {label:44s}" + "".join(f"{v:10.1f}" for v in row))
    print(f"  load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
