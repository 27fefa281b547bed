"""The output of ``nurbspost analyze``: strict JSON, ratios of two analyses, the table
(:mod:`nurbspost.pipeline.analyze` computes the figures)."""

from __future__ import annotations

import json
import math

import numpy as np

from ..core.machine import AXES


def strict(obj):
    """``obj`` with every non-finite float replaced by None (strict JSON)."""
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def to_json(obj) -> str:
    return json.dumps(strict(obj), indent=2, sort_keys=True, allow_nan=False)


def _ratio(a, b):
    """``b / a`` for numbers (None where undefined), per key for dicts."""
    if isinstance(a, dict) and isinstance(b, dict):
        return {k: _ratio(a[k], b[k]) for k in a if k in b}
    if isinstance(a, bool) or isinstance(b, bool):
        return None
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        a, b = float(a), float(b)
        if math.isfinite(a) and math.isfinite(b) and a != 0:
            return b / a
        if math.isinf(a) and math.isinf(b):
            return None
        return None
    return None


RATIO_KEYS = ("cycle_time_s", "cycle_time_exact_stop_s", "mean_feed_ratio", "mean_feed_mm_min",
              "feed_cv", "feed_dips", "peak_feed_mm_min", "peak_accel", "rms_accel", "peak_jerk",
              "rms_jerk", "min_radius_mm", "min_vertex_radius_mm", "curvature_limited_share",
              "length_mm")


def ratios(original: dict, fitted: dict) -> dict:
    """fitted / original for the numeric figures (None where undefined: 0/0, inf, ...)."""
    return {k: _ratio(original[k], fitted[k]) for k in RATIO_KEYS}


def _fmt(x, spec=".4g"):
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf"
    return format(x, spec)


TABLE_ROWS = (
    ("cycle time", "cycle_time_s", "s", None),
    ("cycle time (exact stop)", "cycle_time_exact_stop_s", "s", None),
    ("mean feed / F", "mean_feed_ratio", "", None),
    ("mean feed", "mean_feed_mm_min", "mm/min", None),
    ("peak feed", "peak_feed_mm_min", "mm/min", None),
    ("feed CV", "feed_cv", "", None),
    ("feed dips (>10% below limit)", "feed_dips", "", None),
    ("peak accel", "peak_accel", "mm/s^2", "axes"),
    ("RMS accel", "rms_accel", "mm/s^2", "axes"),
    ("peak jerk", "peak_jerk", "mm/s^3", "axes"),
    ("RMS jerk", "rms_jerk", "mm/s^3", "axes"),
    ("min radius of curvature", "min_radius_mm", "mm", None),
    ("min 3-point radius (G01)", "min_vertex_radius_mm", "mm", None),
    ("curvature-limited share", "curvature_limited_share", "", None),
    ("within limits (accel, jerk bound)", "within_limits", "", None),
    ("cutting length", "length_mm", "mm", None),
    ("cutting runs (stops)", "cutting_runs", "", None),
    ("rapid moves (not timed)", "rapid_moves", "", None),
)


def table_lines(columns: list[tuple[str, dict]], ratio: dict | None = None) -> list[str]:
    """Human table: one column per (title, metrics), plus a ratio column."""
    rows = []
    for label, key, unit, kind in TABLE_ROWS:
        if kind == "axes":
            for a in AXES:
                vals = [_fmt(m[key][a]) for _, m in columns]
                r = [_fmt(ratio[key][a], ".3f")] if ratio is not None else []
                rows.append([f"{label} {a}", unit] + vals + r)
        else:
            vals = [_fmt(m[key]) for _, m in columns]
            r = ([_fmt(ratio.get(key), ".3f") if key in ratio else ""] if ratio is not None else [])
            rows.append([label, unit] + vals + r)
    head = ["", "unit"] + [t for t, _ in columns] + (["ratio"] if ratio is not None else [])
    widths = [max(len(r[i]) for r in rows + [head]) for i in range(len(head))]
    out = ["  ".join(h.ljust(w) if i < 2 else h.rjust(w) for i, (h, w) in enumerate(zip(head, widths)))]
    for r in rows:
        out.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))
    return out
