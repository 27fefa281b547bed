"""Feed figures of a program under a machine and controller model (``nurbspost analyze``'s
library side; :mod:`nurbspost.cli.analyze` is the click wiring).

The cutting path
----------------
Runs of feed moves without a stop (:mod:`nurbspost.pipeline.cutting`): each is scheduled rest
to rest, so each run boundary is an exact stop. **Rapids are excluded** from the cycle time.

Scheduling
----------
Both programs of a comparison are scheduled with the same machine and the same **controller
model** (:mod:`nurbspost.core.controller`: ``jerk`` by default, ``linuxcnc``, ``junction``;
``Settings.controller`` or the machine's ``controller`` key), which applies the same limits to
G01 corners and to joins between curves, with ``--tol`` (default 0.005 mm) as the junction
deviation / G64 tolerance. The exact-stop model (a stop at every block end, same controller
otherwise) is scheduled as well and reported as the other bound, ``cycle_time_exact_stop_s``.

Limits
------
``limits`` (and ``within_limits``) compare the largest axis acceleration and jerk of the
schedule (:func:`nurbspost.core.feed.axis_kinematics`: the controller's own corner blends
included) with the machine's limits (:func:`nurbspost.core.controller.limit_check`: accel
within ``A_i``, jerk within the controller's stated bound, 2 ``J_i`` for the FIR models).

Figures
-------
Per-run figures of :func:`~nurbspost.core.feed.profile_metrics` are combined over the runs:
times, lengths and dips are added, length shares and the feed's coefficient of variation are
length-weighted over the whole cutting path, peaks are maxima; the per-axis acceleration and
jerk are finite differences of the axis positions sampled at the interpolation period (as in
``profile_metrics``), their RMS over all cutting-time samples. ``min_radius_mm`` is the smallest
radius of curvature of the path (arcs and NURBS; G01 segments have none, so a pure G01 program
has ``null`` = infinite); ``min_vertex_radius_mm`` is the paper's discrete estimate for the G01
parts, the smallest three-point radius through consecutive G01 vertices inside the segment
regions of ``split_regions`` (corners excluded).

JSON output is strict: infinite or undefined values are written as ``null``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.controller import limit_check, schedule_run
from ..core.feed import Limit, axis_kinematics, profile_metrics
from ..core.machine import AXES, Machine, load_machine
from ..core.path import Line
from ..gcode.errors import InputError
from ..gcode.reader import read_program
from .analyze_output import (RATIO_KEYS, TABLE_ROWS, ratios, strict,  # noqa: F401 (re-exported)
                             table_lines, to_json)
from .cutting import (GAP_MM, STOP_GCODES, CuttingPath, CuttingRun,  # noqa: F401 (re-exported)
                      cutting_path)

PROGRESS_RUNS = 50
"""Show a progress bar (on a terminal) from this many cutting runs on."""

JSON_KEYS = ("cycle_time_s", "mean_feed_ratio", "feed_cv", "feed_dips", "min_radius_mm",
             "curvature_limited_share", "peak_accel", "peak_jerk")


# ----------------------------------------------------------------------------------------------
# scheduling
# ----------------------------------------------------------------------------------------------
@dataclass
class Settings:
    tol: float = 0.005
    ds: float = 0.01
    jerk: str = "fir"
    exact_stop: bool = True
    controller: str | None = None   # None: the machine's own (its TOML ``controller`` key)
    depth: int = 50                 # linuxcnc look-ahead depth
    rotary_limits: bool = True      # keep the tip schedule within the rotary axes' limits

    def controller_for(self, machine: Machine) -> str:
        return self.controller or machine.controller


def run_profile(run: CuttingRun, machine: Machine, settings: Settings, model: str | None = None):
    """Feed profile of one cutting run, rest to rest, under the settings' controller
    (``model="exact-stop"``: a stop at every block end)."""
    return schedule_run(run.elements, np.asarray(run.feeds, float), machine,
                        settings.controller_for(machine), tol=settings.tol, ds=settings.ds,
                        jerk=settings.jerk, depth=settings.depth, model_override=model,
                        rotary=run.rotary)


def run_rotary(run: CuttingRun, by_id: dict):
    """``(slope_max, slope_in, slope_out)`` (n, 3) deg/mm of the rotary axes A, B, C per element
    of ``run`` (``by_id``: block of each element; the rotary values along an element as
    :func:`nurbspost.pipeline.rotary_feed._element_rotary` follows them), or None when no
    rotary axis turns in the run. :func:`nurbspost.core.controller.schedule_run` keeps the tip
    schedule within the rotary axes' limits with them."""
    from .rotary_feed import _element_rotary

    n = len(run.elements)
    smax, s_in, s_out = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for k, e in enumerate(run.elements):
        b = by_id.get(id(e))
        if b is None:
            continue
        sl, q = _element_rotary(e, b)
        ds_ = np.diff(sl)
        ok = ds_ > 1e-12
        if not np.any(ok):
            continue
        slope = np.diff(q, axis=0)[ok] / ds_[ok, None]
        smax[k], s_in[k], s_out[k] = np.abs(slope).max(axis=0), slope[0], slope[-1]
    if not np.any(smax > 0):
        return None
    return smax, s_in, s_out


EXACT_STOP_CHUNK = 2000
"""Elements per piece when scheduling the exact-stop bound (bounded memory; exact, see below)."""


def exact_stop_time(run: CuttingRun, machine: Machine, settings: Settings) -> float:
    """Cycle time of ``run`` under the exact-stop model (a stop at every block end).

    Every join is a stop where the jerk-filtered motion dwells ``Tj + T`` at rest (the
    scheduler's stop), so the filter never averages across a join and the run splits there
    exactly: scheduled in pieces of :data:`EXACT_STOP_CHUNK` elements, the cycle time is the sum
    of the pieces' (each ends with the filter delay ``Tj`` instead of the dwell ``Tj + T``) plus
    one period per inner piece boundary when a jerk filter is used.
    """
    n = len(run.elements)
    total, pieces, filtered = 0.0, 0, False
    for a in range(0, n, EXACT_STOP_CHUNK):
        sub = CuttingRun(run.elements[a:a + EXACT_STOP_CHUNK], run.feeds[a:a + EXACT_STOP_CHUNK],
                         run.lines[a:a + EXACT_STOP_CHUNK],
                         None if run.rotary is None else tuple(x[a:a + EXACT_STOP_CHUNK]
                                                               for x in run.rotary))
        p = run_profile(sub, machine, settings, model="exact-stop")
        total += p.cycle_time
        filtered = p.jerk_time > 0
        pieces += 1
    return total + (pieces - 1) * (machine.period if filtered else 0.0)


def _axis_sums(p, T):
    """Per-axis acceleration and jerk of the scheduled motion at t = k T
    (:func:`nurbspost.core.feed.axis_kinematics`, the controller's corner blends included):
    peaks, sums of squares and sample counts."""
    return axis_kinematics(p)


def _length_weights(s):
    w = np.zeros(s.size)
    d = np.diff(s)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w


@dataclass
class Analysis:
    """Everything ``analyze`` computed for one program."""

    filename: str
    path: CuttingPath
    profiles: list            # FeedProfile per run (junction model), if kept
    offsets: np.ndarray       # arc length at the start of each run
    metrics: dict

    def feed_along_path(self, with_binding: bool = False):
        """``(s, v, vlim)`` of all runs on one arc-length axis (mm, mm/s, mm/s); NaN between runs.
        ``with_binding=True`` adds the :class:`~nurbspost.core.feed.Limit` code binding at each
        sample (-1 between runs)."""
        parts_s, parts_v, parts_l, parts_b = [], [], [], []
        for p, off in zip(self.profiles, self.offsets):
            parts_s += [p.s - p.s[0] + off, [np.nan]]
            parts_v += [p.v, [np.nan]]
            parts_l += [p.vlim, [np.nan]]
            parts_b += [p.binding.astype(np.int16), [-1]]
        if not parts_s:
            z = np.zeros(0)
            return (z, z, z, np.zeros(0, np.int16)) if with_binding else (z, z, z)
        out = (np.concatenate(parts_s[:-1]), np.concatenate(parts_v[:-1]),
               np.concatenate(parts_l[:-1]))
        if with_binding:
            out += (np.concatenate(parts_b[:-1]).astype(np.int16),)
        return out


def _vertex_radius(run: CuttingRun, tol: float) -> float:
    """Smallest three-point radius over consecutive G01 vertices of a run, inside the segment
    regions the fitter would use (``split_regions`` with ``chord_tol="auto"``: corners, where
    the three-point circle means nothing, are region ends and not counted)."""
    from ..core.segment import split_regions
    from ..core.smoothing import three_point_radius

    best = math.inf
    chain = []

    def close():
        nonlocal best
        if len(chain) >= 3:
            pts = np.asarray(chain)
            keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12])
            pts = pts[keep]
            if len(pts) >= 3:
                for a, b in np.asarray(split_regions(pts, tol, chord_tol="auto").bounds):
                    if b - a >= 2:
                        best = min(best, float(np.min(three_point_radius(pts[a:b + 1]))))
        chain.clear()

    for e in run.elements:
        if type(e) is Line:
            if not chain:
                chain.append(np.asarray(e.start[:3], float))
            chain.append(np.asarray(e.end[:3], float))
        else:
            close()
    close()
    return best


def analyze_program(program, machine: Machine, settings: Settings, quiet: bool = True,
                    label: str = "scheduling", keep_profiles: bool = False,
                    on_progress=None) -> Analysis:
    """Schedule every cutting run of ``program`` and combine the figures.

    ``on_progress(1)`` is called once per cutting run (a progress bar). ``quiet`` and ``label``
    are kept for callers of the former CLI function and ignored. ``keep_profiles`` keeps each run's :class:`~nurbspost.core.feed.FeedProfile` (junction
    model) in ``Analysis.profiles`` (memory: about 200 bytes per mm of path at ``ds = 0.01``).
    """
    path = cutting_path(program)
    runs = path.runs
    T = machine.period
    profiles, offsets = [], []
    tot = dict(cycle=0.0, cycle_stop=0.0, ideal=0.0, length=0.0, W=0.0, wv=0.0, wv2=0.0, dips=0,
               kmax=0.0, vmax=0.0, over=0.0)
    share = {lim.name: 0.0 for lim in Limit}
    ax = {"na": 0, "nj": 0, "amax": np.zeros(3), "a2": np.zeros(3), "jmax": np.zeros(3),
          "j2": np.zeros(3)}
    vertex_r = math.inf
    from .rotary_feed import RotaryFigures, moves_rotary   # five: rotary-axis figures

    rot = RotaryFigures(program, machine) if moves_rotary(program) else None
    if True:
        for run in runs:
            if on_progress is not None:
                on_progress(1)
            if rot is not None and settings.rotary_limits:
                run.rotary = run_rotary(run, rot.by_id)
            try:
                p = run_profile(run, machine, settings)
                stop = exact_stop_time(run, machine, settings) if settings.exact_stop else math.nan
            except ValueError as exc:  # the scheduler's own checks (should not happen)
                raise InputError(program.filename, run.first_line,
                                 f"cannot schedule lines {run.first_line}-{run.last_line}: {exc}") from exc
            met = profile_metrics(p, machine)
            if rot is not None:
                rot.add(run, p)
            if keep_profiles:
                profiles.append(p)
            offsets.append(tot["length"])
            L = met["length_mm"]
            tot["cycle"] += p.cycle_time
            tot["cycle_stop"] += stop
            tot["ideal"] += met["mean_feed_ratio"] * p.cycle_time
            tot["length"] += L
            w = _length_weights(p.s)
            tot["W"] += w.sum()
            tot["wv"] += (w * p.v).sum()
            tot["wv2"] += (w * p.v ** 2).sum()
            tot["dips"] += met["feed_dips"]
            tot["kmax"] = max(tot["kmax"], float(np.max(np.abs(p.kappa))))
            tot["vmax"] = max(tot["vmax"], met["peak_feed"])
            tot["over"] = max(tot["over"], p.info.get("max_v_over_cap", 0.0))
            for k, v in met["binding_share"].items():
                share[k] += v * L
            a = _axis_sums(p, T)
            ax["na"] += a["na"]
            ax["nj"] += a["nj"]
            ax["a2"] += a["a2"]
            ax["j2"] += a["j2"]
            ax["amax"] = np.maximum(ax["amax"], a["amax"])
            ax["jmax"] = np.maximum(ax["jmax"], a["jmax"])
            if any(type(e) is Line for e in run.elements):
                vertex_r = min(vertex_r, _vertex_radius(run, settings.tol))
    nan = math.nan
    Ltot = tot["length"]
    if tot["W"] > 0:
        mean = tot["wv"] / tot["W"]
        var = max(tot["wv2"] / tot["W"] - mean * mean, 0.0)
        cv = math.sqrt(var) / mean if mean > 0 else nan
    else:
        mean = cv = nan

    def per_axis(arr, n=None):
        if n is not None:
            if n == 0:
                return {k: nan for k in AXES}
            arr = np.sqrt(arr / n)
        elif ax["na"] == 0:
            return {k: nan for k in AXES}
        return {k: float(arr[i]) for i, k in enumerate(AXES)}

    metrics = {
        "cycle_time_s": tot["cycle"],
        "cycle_time_exact_stop_s": tot["cycle_stop"] if settings.exact_stop else nan,
        "mean_feed_ratio": tot["ideal"] / tot["cycle"] if tot["cycle"] > 0 else nan,
        "mean_feed_mm_min": 60.0 * Ltot / tot["cycle"] if tot["cycle"] > 0 else nan,
        "feed_cv": cv,
        "feed_dips": int(tot["dips"]),
        "peak_feed_mm_min": 60.0 * tot["vmax"] if runs else nan,
        "peak_accel": per_axis(ax["amax"]),
        "rms_accel": per_axis(ax["a2"], ax["na"]),
        "peak_jerk": per_axis(ax["jmax"]),
        "rms_jerk": per_axis(ax["j2"], ax["nj"]),
        "min_radius_mm": 1.0 / tot["kmax"] if tot["kmax"] > 0 else math.inf,
        "min_vertex_radius_mm": vertex_r,
        "curvature_limited_share": (share[Limit.CURVATURE_ACCEL.name] + share[Limit.CURVATURE_JERK.name])
        / Ltot if Ltot > 0 else nan,
        "binding_share": {k: (v / Ltot if Ltot > 0 else nan) for k, v in share.items()},
        "length_mm": Ltot,
        "cutting_runs": len(runs),
        "elements": dict(path.counts),
        "rapid_moves": path.rapid_moves,
        "rapid_length_mm": path.rapid_length_mm,
        "max_v_over_cap": tot["over"] if runs else nan,
        "controller": settings.controller_for(machine),
    }
    metrics["limits"] = limit_check(ax, machine, settings.controller_for(machine)) if ax["na"] else {
        "within_limits": True, "max_axis_accel_mm_s2": nan, "max_axis_jerk_mm_s3": nan,
        "accel_ratio": nan, "jerk_ratio": nan, "worst_excess": None}
    metrics["within_limits"] = metrics["limits"]["within_limits"]
    if rot is not None:   # programs whose feed moves turn rotary axes (pipeline.rotary_feed)
        metrics["rotary"] = rot.result()
    return Analysis(program.filename, path, profiles, np.asarray(offsets, float), metrics)


def analyze_text(text: str, filename: str, machine: Machine, settings: Settings,
                 on_progress=None) -> Analysis:
    """Read ``text`` as a program named ``filename`` and analyze it."""
    return analyze_program(read_program(text, filename), machine, settings, on_progress=on_progress)


def machine_for(spec) -> Machine:
    """The machine of ``--machine SPEC``: None = the built-in default, a TOML path or a shipped
    profile name (``hsm``). Raises :class:`~nurbspost.core.errors.MachineError`."""
    return Machine() if spec is None else load_machine(spec)
