"""The raw tag scan of a DXF file before ezdxf loads it: header prescan and group-code checks
that give an error with the line number.

Part of :mod:`.reader`."""

from __future__ import annotations

import math
import re

from ..core.errors import InputError

_SUB_ENTITIES = {"VERTEX", "SEQEND", "ATTRIB"}


# ------------------------------------------------------------------------------------------
# the tag scan
# ------------------------------------------------------------------------------------------
def _prescan(text: str):
    """Header facts of an ASCII DXF: ($ACADVER, $INSUNITS, header line index, has subclass
    markers). Values are None when absent."""
    lines = text.splitlines()
    acadver = insunits = None
    header_at = None
    in_header = False
    has_subclass = False
    i = 0
    n = len(lines) - 1
    while i < n:
        code = lines[i].strip()
        value = lines[i + 1].strip()
        if code == "2" and value == "HEADER" and header_at is None:
            in_header, header_at = True, i + 1
        elif code == "0" and value == "ENDSEC":
            if in_header and acadver is not None:
                break  # a versioned file: nothing more to learn
            in_header = False
        elif in_header and code == "9" and value in ("$ACADVER", "$INSUNITS") and i + 3 <= n:
            v = lines[i + 3].strip()
            if value == "$ACADVER":
                acadver = v
            else:
                try:
                    insunits = int(v)
                except ValueError:
                    insunits = v  # reported as an error later
            i += 4
            continue
        elif code == "100":
            has_subclass = True
            break
        i += 2
    return acadver, insunits, header_at, has_subclass, len(lines)


_LINE_RE = re.compile(r"line:?\s*(\d+)", re.IGNORECASE)
_NEWLINE = re.compile(r"\r\n|\r|\n")

# group code ranges by value type (DXF reference, "Group code value types")
_FLOAT_CODES = ((10, 59), (110, 149), (210, 239), (460, 469), (1010, 1059))
_INT_CODES = ((60, 99), (160, 179), (270, 289), (290, 299), (370, 389), (400, 409),
              (420, 429), (440, 459), (1060, 1071))


def _code_kind(code: int) -> str | None:
    for lo, hi in _FLOAT_CODES:
        if lo <= code <= hi:
            return "float"
    for lo, hi in _INT_CODES:
        if lo <= code <= hi:
            return "int"
    return None


def check_tags(filename: str, text: str) -> dict:
    """Check the tag stream of an ASCII DXF and map entity handles to their line.

    Every group code must be an integer with a value line after it; the values of numeric
    group codes must be finite numbers (integers within 64 bits for the integer codes), or
    an :class:`InputError` names the line (1-based, as an editor counts). ezdxf would
    otherwise raise from deep inside (``int(float("inf"))``) or keep a NaN coordinate.

    The structure is checked as far as a line can be named: every ``0 SECTION`` is followed
    by ``2 name`` and closed by ``0 ENDSEC`` before the next section or the end of the file;
    a ``102 {...`` application group is closed by ``102 }`` before the next ``0``; handles
    (group codes 5 and 105) are hexadecimal.

    Returns ``({handle: line}, [(type, line), ...])``: the line of each entity's type name by
    handle, and the top-level entities of the ENTITIES section in file order (for files
    without handles), so that errors found later in an entity can name its line. Cost: one
    pass over the lines.
    """
    lines = _NEWLINE.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    handles = {}
    order = []                # top-level entities of the ENTITIES section
    entity_line = None
    section = None            # (name, line) of the open section
    group = None              # line of an open 102 group
    polyline = None           # line of a POLYLINE whose VERTEX list is not ended by SEQEND
    variable = None           # (name, codes seen) of the header variable being read
    seen_eof = False
    sort_entry = None         # in a SORTENTSTABLE: False, or the line of a 331 awaiting its 5
    n = len(lines)
    i = 0

    def fail(line, msg):
        raise InputError(filename, line, f"invalid DXF: {msg}")

    while i < n:
        raw = lines[i].strip()
        try:
            code = int(raw)
        except ValueError:
            if i == 0:
                raise InputError(filename, 1, "not a DXF file") from None
            raise InputError(filename, i + 1, f"invalid DXF: group code {raw[:20]!r} is not an "
                                              "integer") from None
        if i + 1 >= n:
            raise InputError(filename, i + 1, f"invalid DXF: file ends after group code {code} "
                                              "(truncated?)")
        value = lines[i + 1].strip()
        kind = _code_kind(code)
        if kind is not None:
            try:
                v = float(value)
            except ValueError:
                raise InputError(filename, i + 2, f"invalid DXF: group code {code} needs a "
                                                  f"number, got {value[:20]!r}") from None
            if not math.isfinite(v) or (kind == "int" and abs(v) >= 2.0 ** 63):
                raise InputError(filename, i + 2, f"invalid DXF: group code {code}: value "
                                                  f"{value[:20]!r} out of range")
        if sort_entry is not None and code != 0:
            # a SORTENTSTABLE's table (after its subclass marker and owner 330): pairs of
            # 331 entity handle, 5 its sort handle (ezdxf's load_table)
            if sort_entry == "head":
                if code == 100 and value == "AcDbSortentsTable":
                    sort_entry = "owner"
            elif sort_entry == "owner" and code == 330:
                sort_entry = False
            elif sort_entry is False or sort_entry == "owner":
                if code != 331:
                    fail(i + 1, f"SORTENTSTABLE: group code {code} where an entry's handle "
                                "(331) belongs")
                sort_entry = i + 1
            else:
                if code != 5:
                    fail(i + 1, f"SORTENTSTABLE entry of line {sort_entry}: group code {code} "
                                "where its sort handle (5) belongs")
                sort_entry = False
        if code == 0:
            sort_entry = "head" if value == "SORTENTSTABLE" else None
            entity_line = i + 2
            if variable is not None and not variable[1]:
                fail(variable[2], f"header variable {variable[0][:20]} without a value")
            variable = None
            if group is not None:
                fail(group, "group '102 {' not closed by '102 }'")
            if polyline is not None:
                if value == "SEQEND":
                    polyline = None
                elif value != "VERTEX":
                    fail(i + 2, f"{value[:20]!r} inside the vertices of the POLYLINE of line "
                                f"{polyline} (VERTEX or SEQEND expected)")
            elif value == "POLYLINE":
                polyline = i + 2
            if value == "SECTION":
                if section is not None:
                    fail(i + 2, f"section {section[0]} (line {section[1]}) has no ENDSEC")
                if i + 3 >= n:
                    fail(i + 2, "file ends after SECTION (truncated?)")
                if lines[i + 2].strip() != "2":
                    fail(i + 3, "SECTION without its name (2, name)")
                section = (lines[i + 3].strip()[:20], i + 2)
            elif value == "ENDSEC":
                if section is None:
                    fail(i + 2, "ENDSEC without SECTION")
                section = None
            elif value == "EOF":
                seen_eof = True
                break
            elif section is not None and section[0] == "ENTITIES" and value not in _SUB_ENTITIES:
                order.append((value, i + 2))
        elif code == 102:
            if value.startswith("{"):
                if group is not None:
                    fail(group, "group '102 {' not closed by '102 }'")
                group = i + 2
            elif value == "}":
                group = None
        elif code == 9 and section is not None and section[0] == "HEADER":
            if variable is not None and not variable[1]:
                fail(variable[2], f"header variable {variable[0][:20]} without a value")
            variable = (value, set(), i + 2)
        elif code in (5, 105):
            if not value or any(c not in "0123456789abcdefABCDEF" for c in value):
                fail(i + 2, f"handle {value[:20]!r} is not hexadecimal")
            if code == 5 and entity_line is not None:
                handles.setdefault(value, entity_line)
        if variable is not None and code != 9:
            if code in variable[1]:
                fail(i + 1, f"header variable {variable[0][:20]}: group code {code} twice")
            variable[1].add(code)
        i += 2
    if section is not None:
        fail(n, f"section {section[0]} (line {section[1]}) has no ENDSEC (truncated?)")
    if not seen_eof and n:
        fail(n, "file ends without '0 EOF' (truncated?)")
    return handles, order
