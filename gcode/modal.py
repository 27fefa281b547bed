"""G-code tables: modal groups of the G codes the interpreter knows, and the constants.

One table per idea, as in LinuxCNC's ``interp_array`` / grbl's ``gc_execute_line`` groups: the
interpreter looks codes up here and nowhere else.
"""

from __future__ import annotations

MM_PER_INCH = 25.4
AXES = "XYZABC"
_NAN = float("nan")

_BASIC = {"G0", "G1", "G2", "G3"}
_FAST_MODES = {"G0", "G1", "G2", "G3", None}
_CYCLES = {"G73", "G74", "G76", "G81", "G82", "G83", "G84", "G85", "G86", "G87", "G88", "G89"}
_OTHER_MOTION = {"G33", "G33.1", "G38.2", "G38.3", "G38.4", "G38.5", "G5", "G5.1", "G5.2"}
_GROUP = {}
for _g in _BASIC | _CYCLES | _OTHER_MOTION | {"G6.2", "G80"}:
    _GROUP[_g] = "motion"
for _grp, _codes in {
    "plane": ("G17", "G18", "G19"),
    "distance": ("G90", "G91"),
    "arc_distance": ("G90.1", "G91.1"),
    "feed_mode": ("G93", "G94", "G95"),
    "units": ("G20", "G21"),
    "cutter_comp": ("G40", "G41", "G42", "G41.1", "G42.1"),
    "tool_length": ("G43", "G43.1", "G43.2", "G43.4", "G43.5", "G49"),
    "retract": ("G98", "G99"),
    "coord_system": ("G54", "G55", "G56", "G57", "G58", "G59", "G59.1", "G59.2", "G59.3"),
    "path": ("G61", "G61.1", "G64"),
    "spindle": ("G96", "G97"),
    "nonmodal": ("G10", "G28", "G28.1", "G30", "G30.1", "G92", "G92.1", "G92.2", "G92.3",
                 "G52"),
    "dwell": ("G4",),
    "g53": ("G53",),
    "exact": ("G9",),
    "polar": ("G15", "G16"),
    "scaling": ("G50", "G51"),
    "mirror": ("G50.1", "G51.1"),
    "rotation": ("G68", "G69"),
    "diameter": ("G7", "G8"),
    "nurbs_end": ("G5.3",),
}.items():
    for _g in _codes:
        _GROUP[_g] = _grp
_TRANSFORM_ON = {"G16": "polar", "G51": "scaling", "G51.1": "mirror", "G68": "rotation",
                 "G7": "diameter"}
_WCS = ("G54", "G55", "G56", "G57", "G58", "G59", "G59.1", "G59.2", "G59.3")
_AXIS_CONSUMING = {"G10", "G28", "G30", "G92", "G52", "G43.1"}
_PROGRAM_END = {"M2", "M30"}
_ARC_LETTERS = "IJK"

UNITS_ALIASES = {"G70": "G20", "G700": "G20", "G71": "G21", "G710": "G21"}
"""Inch/metric codes of other controls, read as ``G20``/``G21``: Sinumerik ``G70``/``G71``
(lengths; feeds stay in the machine's basic system) and ``G700``/``G710`` (lengths and
feeds), Fanuc lathes' G-code systems B/C ``G70``/``G71``. The fit writes every number it
keeps in the units it read, so an F word is written as the same number either way."""
_CYCLE_WORDS = frozenset("PQUWR")


def units_alias(code: str, params) -> str:
    """``code`` as the units code it stands for (:data:`UNITS_ALIASES`), else ``code``. A
    ``G70``/``G71`` with cycle words (``G70 P10 Q20``, ``G71 U1. R.5``: the Fanuc lathe
    finishing and roughing cycles) stays itself (an unknown code)."""
    alias = UNITS_ALIASES.get(code)
    if alias is None or (code in ("G70", "G71") and params and not _CYCLE_WORDS.isdisjoint(params)):
        return code
    return alias
