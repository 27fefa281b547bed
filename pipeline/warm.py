"""The compiled kernels' first compilation, kept off the user's first large run.

numba compiles a kernel at its first call and caches the machine code on disk
(``cache=True``): the first large program after an install paid the whole compilation, about
15-25 s of CPU on these 2-core machines (10^5-line raster: 30 s CPU cold, 4 s warm), more
than the numpy code needs for the same program up to ~2x10^5 lines. So:

* :func:`is_warm` tells whether this installation's kernels have been compiled: a marker file
  (:func:`marker_path`, in the user's cache directory) holds a key of the numba and Python
  versions and the size and modification time of every source file of ``nurbspost.core`` and
  ``nurbspost.gcode`` (any change of them, or another numba, makes the cache cold again, as
  it makes numba recompile).
* :func:`warm` compiles them in this process: it fits, self-checks, verifies and analyzes a
  small synthetic program (XZ raster, 3-D helix, XY contour with arcs, an A-axis chain) with
  the kernels on, which calls the kernels with the argument types real programs give them,
  then writes the marker. ``nurbspost warm`` runs it.
* :func:`warm_in_background` starts ``python -m nurbspost.pipeline.warm`` detached, at the
  lowest priority, when the cache is cold (once: a lock file holds its process id). The
  kernel policy (:func:`nurbspost.pipeline.pool.kernels_for`) calls it and, while the cache is
  cold, keeps an input below :data:`COLD_KERNEL_MIN_BYTES` on the numpy code (the same bytes).

``NURBSPOST_WARM=0`` switches all of this off: no process is started and the policy takes the
cache as warm (the kernels from :data:`~nurbspost.pipeline.pool.KERNEL_MIN_BYTES` on, compiled
at their first call, as before).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WARM_ENV = "NURBSPOST_WARM"

COLD_KERNEL_MIN_BYTES = 4 * 1024 * 1024
"""While the kernels are not compiled, the smallest input (bytes) that compiles them in the
foreground: ~2.7x10^5 lines of a finishing raster, where the numpy code would spend more
than the compilation (~15-25 s CPU). Smaller inputs run on the numpy code (the same bytes)
while :func:`warm_in_background` compiles the kernels for the next run."""

LOCK_STALE_S = 900.0
"""A background compilation's lock older than this (s) is taken as abandoned."""


def enabled() -> bool:
    """Whether the cold-cache policy and the background compilation are on (``NURBSPOST_WARM``
    not ``0``)."""
    return os.environ.get(WARM_ENV, "1") != "0"


def _sources():
    root = Path(__file__).resolve().parent.parent     # the directory holding core/, gcode/
    return sorted(root.glob("core/*.py")) + sorted(root.glob("gcode/*.py"))


def cache_key() -> str:
    """The key :func:`is_warm` compares: numba and Python versions, and the size and
    modification time (ns) of every source file of ``nurbspost.core`` and ``nurbspost.gcode``."""
    from importlib.metadata import version

    h = hashlib.sha256()
    h.update(f"numba {version('numba')} python {sys.version}".encode())
    for f in _sources():
        st = f.stat()
        h.update(f"{f}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def marker_path() -> Path:
    """The marker file: ``$XDG_CACHE_HOME/nurbspost/kernels-<hash of the package path>``
    (``~/.cache`` without ``XDG_CACHE_HOME``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    where = hashlib.sha256(str(Path(__file__).resolve().parent.parent).encode()).hexdigest()[:16]
    return Path(base) / "nurbspost" / f"kernels-{where}"


def is_warm() -> bool:
    """Whether this installation's kernels have been compiled (see the module text)."""
    try:
        return marker_path().read_text() == cache_key()
    except (OSError, ImportError, ValueError):   # no marker, no numba distribution
        return False


def _mark_warm() -> None:
    p = marker_path()
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + f".{os.getpid()}.tmp")
    tmp.write_text(cache_key())
    os.replace(tmp, p)


def _workload() -> str:
    """A small program whose fit, self-check, verify and analysis call the kernels."""
    import math

    out = ["%", "O1 (NURBSPOST WARM-UP)", "G21 G90 G17 G94", "G0 X0. Y0. Z5."]
    for j in range(3):                                  # XZ raster passes
        y = 0.05 * j
        out.append(f"G0 Z5.\nG0 X0. Y{y:.3f}\nG1 Z0. F1500.")
        for i in range(1, 700):
            x = 0.05 * i
            z = 2 * math.sin(x / 7) + 0.3 * math.sin(x / 2.3) + abs(math.sin(x / 1.5 + y / 5))
            out.append(f"X{x:.3f} Z{z:.3f}")
    out.append("G0 Z5.\nG0 X40. Y0.\nG1 Z0. F1000.")     # 3-D helix
    for i in range(1, 600):
        s = i * 0.02
        out.append(f"X{40 * math.cos(s):.3f} Y{25 * math.sin(s):.3f} Z{-0.05 * s:.3f}")
    out.append("G0 Z5.\nG0 X0. Y-10.\nG1 Z0. F800.\nG2 X10. Y-10. I5. J0.")   # arcs, a contour
    for i in range(1, 400):
        s = i * 0.01
        out.append(f"{'G1 ' if i == 1 else ''}X{10 + 20 * s:.3f} Y{-10 + 3 * math.sin(3 * s):.3f}")
    out.append("G0 Z5.\nG0 X0. Y20. A0.\nG1 Z0. F600.")                    # an A-axis chain
    for i in range(1, 300):
        s = i * 0.02
        out.append(f"X{10 * s:.3f} Y{20 + math.sin(s):.3f} A{3 * s:.3f}")
    out += ["G0 Z25.", "M30", "%"]
    return "\n".join(out) + "\n"


def warm() -> float:
    """Compile (or load) the kernels in this process with the workload of the module text and
    write the marker; returns the seconds it took. Raises whatever the workload raises."""
    from ..core import jit
    from . import analyze as an
    from . import pool
    from .fit import fit_path
    from .options import FitOptions
    from .verify import verify_files

    t0 = time.perf_counter()
    was = jit.set_enabled(True)
    pool.FORCE_KERNELS = True
    try:
        if not jit.ENABLED:
            return 0.0
        with tempfile.TemporaryDirectory(prefix="nurbspost-warm-") as d:
            src, dst = os.path.join(d, "warm.nc"), os.path.join(d, "warm_fit.nc")
            Path(src).write_text(_workload())
            fit_path(src, dst, FitOptions(tol=0.005), jobs=1, window=None)
            verify_files(src, dst, 0.005, jobs=1)
            settings = an.Settings()
            an.analyze_text(Path(dst).read_text(), dst, an.machine_for(None), settings)
    finally:
        pool.FORCE_KERNELS = False
        jit.set_enabled(was)
    _mark_warm()
    return time.perf_counter() - t0


def _lock_path() -> Path:
    return marker_path().with_name(marker_path().name + ".lock")


def warm_in_background() -> bool:
    """Start ``python -m nurbspost.pipeline.warm`` detached (new session, lowest priority,
    no terminal output) unless it is off (``NURBSPOST_WARM=0``), the cache is warm, or one
    started less than :data:`LOCK_STALE_S` ago is running; returns whether it started one."""
    from ..core import jit

    if not enabled() or not jit.AVAILABLE or is_warm():
        return False
    lock = _lock_path()
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        try:
            if time.time() - lock.stat().st_mtime < LOCK_STALE_S:
                return False
            lock.unlink()
        except FileNotFoundError:
            pass
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except OSError:
        return False
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "nurbspost.pipeline.warm", "--lock", str(lock)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True, close_fds=True,
            preexec_fn=(lambda: os.nice(19)) if hasattr(os, "nice") else None)
        os.write(fd, str(proc.pid).encode())
    except OSError:
        os.close(fd)
        lock.unlink(missing_ok=True)
        return False
    os.close(fd)
    return True


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    lock = args[args.index("--lock") + 1] if "--lock" in args else None
    try:
        warm()
    finally:
        if lock is not None:
            Path(lock).unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
