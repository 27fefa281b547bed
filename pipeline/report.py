"""The fit report's contract: :data:`REPORT_SCHEMA` and the keys a hook may rely on.

``nurbspost fit --report FILE.json`` and :func:`nurbspost.pipeline.hooks.fit_text` /
:func:`~nurbspost.pipeline.hooks.fit_file` give the same report, a JSON object whose
``schema`` field is a semantic version ``MAJOR.MINOR.PATCH`` of the keys below:

- MAJOR changes when a key listed here is removed, renamed, changes type or meaning;
- MINOR changes when a key is added to these tables;
- PATCH changes for fixes to how a figure is computed that keep its meaning.

A hook should check ``report["schema"].split(".")[0] == "1"`` and may ignore unknown keys.
Keys not listed (and the content of ``regions`` beyond ``chain``, ``first_line``, ``join``)
are informational and may change in any release.

Fit report (``status == "fitted"``, a G-code input):

====================== ======= ==========================================================
key                    type    meaning
====================== ======= ==========================================================
schema                 str     this contract's version, :data:`REPORT_SCHEMA`
status                 str     ``"fitted"``
input                  str     the input's name as given (``-`` for stdin)
input_lines            int     lines of the input
output_lines           int     lines of the output program (as read back)
chains                 int     G01 chains found
points_in              int     cutter points in those chains
nurbs_curves           int     NURBS curves written
nurbs_blocks           int     NURBS blocks written (control points + order per curve)
control_points         int     control points written
max_deviation_mm       float   largest distance of an input cutter point to the output path
                               (the independent check; at most ``tol_mm``)
max_path_deviation_mm  float   largest distance of the output path to the input polyline
tol_mm                 float   the tolerance asked for
contour_tol_mm         float   the contour band: every point of the output path lies
                               within it of the input polyline
allow_growth           bool    ``--allow-growth``: curves even where they take more lines
                               (false: the never-bigger rule; each region's informational
                               ``rule`` says which rule decided it)
method                 str     ``paper`` or ``lsq``
parameters             str     ``chord`` or ``centripetal``
units                  str     ``G21`` (mm) or ``G20`` (inch)
seconds                float   wall time of the fit (not deterministic)
max_angle_deviation_deg float  largest rotary difference (degrees) at the matched points
                               of the output path (0 without rotary motion; at most
                               ``angle_tol_deg``)
angle_tol_deg          float   the rotary tolerance asked for (``--angle-tol``)
tool_chains            list    one object per chain with rotary words (see
                               :mod:`nurbspost.gcode.rotary`): ``first_line``,
                               ``last_line``, ``blocks`` (int), ``axes``, ``feed_mode``,
                               ``decision`` (``fit``, ``fit-xyz``, ``fit-static``,
                               ``keep``), ``reason`` (str); G93 chains also
                               ``implied_feed_median`` and ``implied_feed_spread``
dialect                dict    the output dialect (``--format``): ``format`` (str),
                               ``written`` (object: pieces written per code, e.g.
                               ``{"g5": 3}``), ``fallback_g01`` (int: fitted pieces the
                               dialect cannot express, kept as their G01 lines),
                               ``fallback_g5`` (int: ``g5.2`` pieces written as G5)
regions                list    one object per fitted piece: ``chain`` (int, index),
                               ``first_line`` (int, line of the chain's first move),
                               ``join`` (str), more keys informational
====================== ======= ==========================================================

Fallback report (``status == "copied"``, ``--fallback-copy`` after a failed fit: the output
is the input, unchanged):

====================== ======= ==========================================================
schema                 str     :data:`REPORT_SCHEMA`
status                 str     ``"copied"``
input                  str     the input's name
error                  str     the one-line message of the failure
input_lines            int     lines of the input (= lines of the output)
output_lines           int     the same number
====================== ======= ==========================================================

A DXF input written as drawn (``status == "drawn"``) has ``schema``, ``status``, ``input``,
``output_lines``, ``nurbs_curves``, ``nurbs_blocks``, ``control_points``,
``max_deviation_mm`` (0.0), ``units``.
"""

from __future__ import annotations

REPORT_SCHEMA = "1.3.0"
"""Semantic version of the report keys documented in this module."""

FITTED_KEYS = {
    "schema": str, "status": str, "input": str, "input_lines": int, "output_lines": int,
    "chains": int, "points_in": int, "nurbs_curves": int, "nurbs_blocks": int,
    "control_points": int, "max_deviation_mm": float, "max_path_deviation_mm": float,
    "tol_mm": float, "contour_tol_mm": float, "allow_growth": bool, "method": str, "parameters": str, "units": str, "seconds": float,
    "regions": list,
    "max_angle_deviation_deg": float, "angle_tol_deg": float, "tool_chains": list,
    "dialect": dict,
}
"""The stable keys of a fit report and their JSON types (``float`` also accepts ``int``)."""

REGION_KEYS = {"chain": int, "first_line": int, "join": str}
"""The stable keys of each ``regions`` entry."""

COPIED_KEYS = {"schema": str, "status": str, "input": str, "error": str, "input_lines": int,
               "output_lines": int}
"""The keys of a fallback (``--fallback-copy``) report."""

DRAWN_KEYS = {"schema": str, "status": str, "input": str, "output_lines": int,
              "nurbs_curves": int, "nurbs_blocks": int, "control_points": int,
              "max_deviation_mm": float, "units": str}
"""The stable keys of the report of a DXF input written as drawn."""

_KEYS = {"fitted": FITTED_KEYS, "copied": COPIED_KEYS, "drawn": DRAWN_KEYS}


def copied_report(name: str, text: str, error: str) -> dict:
    """The report of an input copied unchanged after a failed fit (``--fallback-copy``)."""
    n = len(text.splitlines())
    return {"schema": REPORT_SCHEMA, "status": "copied", "input": name, "error": error,
            "input_lines": n, "output_lines": n}


def schema_problems(report: dict) -> list[str]:
    """What in ``report`` breaks the documented contract (empty when it keeps it): a stable
    key missing or of the wrong type, a wrong ``schema`` or an unknown ``status``.

    >>> schema_problems({"schema": REPORT_SCHEMA, "status": "copied", "input": "a.nc",
    ...                  "error": "a.nc:3: bad word", "input_lines": 9, "output_lines": 9})
    []
    >>> schema_problems({"schema": "0.1", "status": "copied"})[:2]
    ["schema is '0.1', not '1.3.0'", 'input missing']
    """
    problems = []
    if report.get("schema") != REPORT_SCHEMA:
        problems.append(f"schema is {report.get('schema')!r}, not {REPORT_SCHEMA!r}")
    keys = _KEYS.get(report.get("status"))
    if keys is None:
        return problems + [f"unknown status {report.get('status')!r}"]
    problems += _check(report, keys, "")
    if keys is FITTED_KEYS and isinstance(report.get("regions"), list):
        for i, region in enumerate(report["regions"]):
            problems += _check(region, REGION_KEYS, f"regions[{i}].")
    return problems


def _check(obj: dict, keys: dict, prefix: str) -> list[str]:
    out = []
    for key, typ in keys.items():
        if key not in obj:
            out.append(f"{prefix}{key} missing")
            continue
        value = obj[key]
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool) if typ is float
              else isinstance(value, typ) and not (typ is int and isinstance(value, bool)))
        if not ok:
            out.append(f"{prefix}{key} is {type(value).__name__}, not {typ.__name__}")
    return out


def kept_reason(region: dict) -> str | None:
    """Why a report region stayed G01, in a few words (None for a region written as a
    curve): ``"more lines"`` (the curve would not be shorter), ``"no curve within tol"``, the
    dialect's or the rotary fit's own reason, ..."""
    kept = region.get("kept_g01")
    if not kept:
        return None
    if isinstance(kept, str):
        return kept.split(" (")[0]
    rule = region.get("rule") or ""
    if "the smallest curve takes" in rule or "the curve takes" in rule:
        return "more lines"
    if rule.startswith("G01: no curve holds tol") or region.get("interpolant_fails"):
        return "no curve within tol"
    return rule[5:] if rule.startswith("G01: ") else (rule or "kept")


def kept_reasons(regions) -> list[tuple[str, int]]:
    """``(reason, regions)`` of the regions kept G01 (:func:`kept_reason`), most first."""
    counts: dict[str, int] = {}
    for r in regions:
        why = kept_reason(r)
        if why is not None:
            counts[why] = counts.get(why, 0) + 1
    return sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
