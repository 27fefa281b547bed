#!/usr/bin/env python3
"""Benchmark ``nurbspost fit`` (streamed, with its self-check) and ``verify`` on G-code files.

Per file: lines/s and peak RSS per phase (read: the reader; fit; check: the output read back
and measured; write: the output lines made and written) of the streamed fit
(:func:`nurbspost.pipeline.fit.fit_path`), ``verify`` alone on the pair, and as the yardstick a
bare Python regex tokenisation of the same file measured in the same run (``re.findall`` of the
words of every line); the ratios to it are printed.

    python bench/bench_fit.py FILES... [--tol 0.005] [--verify] [--jobs N] [--format bspline]
    python bench/bench_fit.py --scale 1e5 1e6 [--dir /tmp] [--verify] [--pass-points N]
    python bench/bench_fit.py --verify-only ORIGINAL FITTED [--global]   # verify a pair

``--format`` picks the output dialect (``g06.2``, ``g5``, ``g5.2``, ``bspline``: all streamed;
the raster is XZ, so G5 and G5.2, XY only, keep it G01). ``--jobs N`` fits with N processes (:mod:`nurbspost.pipeline.pool`); without it, as
``nurbspost fit`` does: the usable cores for an input of at least ``POOL_MIN_BYTES``, else 1.
The CPU time of this process and of its children is printed too (wall time on a shared machine
says little), with the load average, and the CPU time of this process per phase.

``--scale N`` writes an N-line synthetic XZ raster (passes of 2000 points 0.05 mm apart along
X, 0.05 mm between passes, a smooth surface with a ridge every 4.7 mm, 3 decimals, a rapid
between passes: regions of ~140 points, as finishing programs have) and benchmarks it.
Figures, not assertions: the machine is shared, so timings are indicative only; compare the
ratios, which are measured side by side.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import threading
import time
from pathlib import Path

# the steady state of an installation whose kernels are compiled (nurbspost warm): no
# background compilation, the kernels from 128 KiB on (nurbspost.pipeline.warm)
os.environ.setdefault("NURBSPOST_WARM", "0")

from nurbspost.pipeline.fit import fit_path  # noqa: E402
from nurbspost.pipeline.options import FitOptions  # noqa: E402
from nurbspost.pipeline.stream import Phases  # noqa: E402

WORD = re.compile(r"[A-Za-z][+-]?[0-9.]+")


def raster(path, n_lines: int, pass_points: int = 2000, step: float = 0.05,
           gap: float = 0.05) -> Path:
    """Write an ``n_lines``-line XZ raster program to ``path`` (see the module text)."""
    path = Path(path)
    with open(path, "w", newline="\n") as fh:
        fh.write("%\nO1000 (RASTER)\nG21 G90 G17 G94\nG00 X0. Y0. Z5.\n")
        written, j, first = 4, 0, True
        while written < n_lines - 2:
            y = j * gap
            k = min(pass_points, n_lines - 4 - written)
            if k < 2:
                break
            lines = []
            for i in range(k):
                x = i * step
                z = (2.0 * math.sin(x / 7.0) * math.cos(y / 11.0) + 0.3 * math.sin(x / 2.3)
                     + 1.0 * abs(math.sin(x / 1.5 + y / 5.0)))
                if i == 0:
                    lines.append(f"G00 Z5.\nG00 X{x:.3f} Y{y:.3f}\nG01 Z{z:.3f}"
                                 + (" F1500.\n" if first else "\n"))
                    first = False
                else:
                    lines.append(f"X{x:.3f} Z{z:.3f}\n")
            fh.write("".join(lines))
            written += k + 2
            j += 1
        fh.write("M30\n%\n")
    return path


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class RssSampler:
    """Peak RSS per phase, sampled every ``period`` seconds in a thread."""

    def __init__(self, period: float = 0.005):
        self.peak: dict = {}
        self.phase = None
        self._stop = False
        self._t = threading.Thread(target=self._run, args=(period,), daemon=True)
        self._t.start()

    def switch(self, name):
        self._note()
        self.phase = name

    def _note(self):
        if self.phase is not None:
            r = rss_mb()
            self.peak[self.phase] = max(self.peak.get(self.phase, 0.0), r)

    def _run(self, period):
        while not self._stop:
            self._note()
            time.sleep(period)

    def stop(self):
        self._stop = True
        self._t.join()


def tokenise_seconds(path) -> float:
    t0 = time.perf_counter()
    findall = WORD.findall
    with open(path, encoding="utf-8", errors="surrogateescape", newline="") as fh:
        for line in fh:
            findall(line)
    return time.perf_counter() - t0


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (user + system)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def bench_file(path: Path, options: FitOptions, verify: bool, out_dir: Path,
               jobs: int | None = None) -> dict:
    from nurbspost.pipeline.pool import default_jobs

    from nurbspost.pipeline.verify import verify_files

    out = out_dir / (path.name + ".fitted.nc")
    sampler = RssSampler()
    sampler.switch("start")
    tok = tokenise_seconds(path)
    phases = Phases(on_switch=sampler.switch)
    t0, c0 = time.perf_counter(), cpu_seconds()
    rep = fit_path(str(path), str(out), options, phases=phases, jobs=jobs)
    t_fit = time.perf_counter() - t0
    cpu_fit = cpu_seconds() - c0
    r = {"file": path.name, "lines": rep["input_lines"], "lines_out": rep["output_lines"],
         "curves": rep["nurbs_curves"], "ctrl": rep["control_points"],
         "points": rep["points_in"], "tokenise_s": tok, "fit_s": t_fit, "fit_cpu_s": cpu_fit,
         "jobs": jobs or f"{default_jobs(path.stat().st_size)} (default)",
         "load": os.getloadavg()[0], "phases_cpu": dict(phases.cpu),
         "phases": dict(phases.seconds), "max_dev_um": 1e3 * rep["max_deviation_mm"],
         "path_dev_um": 1e3 * rep["max_path_deviation_mm"]}
    if verify:
        sampler.switch("verify")
        t0, c0 = time.perf_counter(), cpu_seconds()
        v = verify_files(str(path), str(out), options.tol)
        r["verify_s"] = time.perf_counter() - t0
        r["verify_cpu_s"] = cpu_seconds() - c0
        r["verify_ok"] = v.ok
        r["verify_dev_um"] = 1e3 * v.max_point_deviation_mm
        r["verify_path_um"] = 1e3 * v.max_path_deviation_mm
        r["verify_global"] = v.points_global
    sampler.switch(None)
    sampler.stop()
    r["rss"] = dict(sampler.peak)
    if out.exists():
        out.unlink()
    return r


def report(r: dict) -> None:
    n = r["lines"]
    print(f"\n{r['file']}: {n} lines -> {r['lines_out']}, {r['curves']} curves, "
          f"{r['ctrl']} control points, max dev {r['max_dev_um']:.3f} um, path {r['path_dev_um']:.3f} um")
    print(f"  tokenise (re.findall)   {r['tokenise_s']:8.2f} s  {n / r['tokenise_s']:10.0f} lines/s")
    print(f"  fit incl. self-check    {r['fit_s']:8.2f} s  {n / r['fit_s']:10.0f} lines/s  "
          f"= {r['fit_s'] / r['tokenise_s']:.1f} x tokenise  (CPU {r['fit_cpu_s']:.2f} s, "
          f"jobs {r['jobs']}, load {r['load']:.1f})")
    for ph in ("read", "fit", "check", "write"):
        s = r["phases"].get(ph, 0.0)
        print(f"    {ph:6s}                {s:8.2f} s  {n / s if s else 0:10.0f} lines/s  "
              f"peak RSS {r['rss'].get(ph, 0.0):7.1f} MiB  (CPU here "
              f"{r['phases_cpu'].get(ph, 0.0):.2f} s = "
              f"{r['phases_cpu'].get(ph, 0.0) / r['tokenise_s']:.1f} x tokenise)")
    if "verify_s" in r:
        print(f"  verify alone            {r['verify_s']:8.2f} s  {n / r['verify_s']:10.0f} lines/s  "
              f"= {r['verify_s'] / r['tokenise_s']:.1f} x tokenise, peak RSS "
              f"{r['rss'].get('verify', 0.0):.1f} MiB, ok={r['verify_ok']}, "
              f"{r['verify_dev_um']:.3f} um, path {r['verify_path_um']:.3f} um, CPU "
              f"{r['verify_cpu_s']:.2f} s, {r['verify_global']} points measured globally")
    print(f"  peak RSS of the fit     {max(r['rss'].get(p, 0.0) for p in ('read', 'fit', 'check', 'write')):.1f} MiB")
    sys.stdout.flush()


def verify_pair(original: Path, fitted: Path, tol: float, global_check: bool) -> None:
    """Time ``verify`` (the sweep, both files streamed) of a pair, and with ``global_check``
    the previous global check (both programs read whole), against the tokenisation."""
    from nurbspost.gcode.reader import read_program
    from nurbspost.gcode.verify import verify_programs_global
    from nurbspost.pipeline.verify import verify_files

    sampler = RssSampler()
    tok_o = tokenise_seconds(original)
    tok = tok_o + tokenise_seconds(fitted)
    sampler.switch("sweep")
    t0, c0 = time.perf_counter(), cpu_seconds()
    v = verify_files(str(original), str(fitted), tol)
    t, c = time.perf_counter() - t0, cpu_seconds() - c0
    print(f"{original.name} vs {fitted.name}: tokenise the original {tok_o:.2f} s, both {tok:.2f} s")
    print(f"  verify (sweep)  {t:8.2f} s  CPU {c:7.2f} s  = {t / tok_o:.1f} x tokenise (original), "
          f"{t / tok:.1f} x (both), peak RSS "
          f"{sampler.peak.get('sweep', 0.0):.0f} MiB; point {1e3 * v.max_point_deviation_mm:.3f} um,"
          f" path {1e3 * v.max_path_deviation_mm:.3f} um, ok={v.ok}, {v.points_global} points "
          f"and {v.chords_global} chords measured globally")
    if global_check:
        sampler.switch("global")
        t0, c0 = time.perf_counter(), cpu_seconds()
        g = verify_programs_global(read_program(original.read_text(), str(original)),
                                   read_program(fitted.read_text(), str(fitted)), tol)
        t, c = time.perf_counter() - t0, cpu_seconds() - c0
        print(f"  verify (global) {t:8.2f} s  CPU {c:7.2f} s  = {t / tok_o:.1f} x tokenise (original), peak RSS "
              f"{sampler.peak.get('global', 0.0):.0f} MiB; point "
              f"{1e3 * g.max_point_deviation_mm:.3f} um, path {1e3 * g.max_path_deviation_mm:.3f} um")
    sampler.switch(None)
    sampler.stop()
    sys.stdout.flush()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path)
    ap.add_argument("--scale", nargs="+", type=float, default=None, metavar="N",
                    help="make N-line rasters (e.g. 1e5 1e6 1e7) and benchmark them")
    ap.add_argument("--pass-points", type=int, default=2000,
                    help="points per pass of the --scale raster (issue 9 measured 100000: "
                    "passes longer than a window, fitted window by window)")
    ap.add_argument("--dir", type=Path, default=Path("/tmp"), help="where rasters and outputs go")
    ap.add_argument("--keep", action="store_true", help="keep the raster files")
    ap.add_argument("--tol", type=float, default=0.005)
    ap.add_argument("--method", default="paper", choices=["paper", "lsq"])
    ap.add_argument("--verify", action="store_true", help="also time verify of the pair")
    ap.add_argument("--jobs", type=int, default=None,
                    help="processes fitting chains (default: as nurbspost fit)")
    ap.add_argument("--format", default="g06.2", choices=["g06.2", "g5", "g5.2", "bspline"],
                    help="output dialect")
    ap.add_argument("--verify-only", nargs=2, type=Path, metavar=("ORIGINAL", "FITTED"),
                    help="only time verify of an existing pair (and the tokenisation)")
    ap.add_argument("--global", dest="global_check", action="store_true",
                    help="with --verify-only: also time the old global check")
    args = ap.parse_args(argv)
    options = FitOptions(tol=args.tol, method=args.method, format=args.format)
    args.dir.mkdir(parents=True, exist_ok=True)
    if args.verify_only:
        verify_pair(*args.verify_only, options.tol, args.global_check)
        return 0
    for f in args.files:
        report(bench_file(f, options, args.verify, args.dir, args.jobs))
    for n in args.scale or ():
        name = f"raster_{int(n)}" + ("" if args.pass_points == 2000 else f"_p{args.pass_points}")
        path = raster(args.dir / f"{name}.nc", int(n), pass_points=args.pass_points)
        try:
            report(bench_file(path, options, args.verify, args.dir, args.jobs))
        finally:
            if not args.keep:
                path.unlink()
    return 0


if __name__ == "__main__":
    sys.exit(main())
