"""The report's region list kept on disk as it grows, and the report written from it.

A streamed fit (:func:`nurbspost.pipeline.fit.fit_path`) makes one ``regions`` entry per
fitted piece: about 1.5 KB each as Python dicts, ~5 MiB per 10^6 input lines of a finishing
raster, the only part of the engine's memory that grew with the program. :class:`RegionLog`
writes each entry as one line of compact JSON to an anonymous temporary file as it comes and
reads them back in order when iterated, so the engine's memory stays bounded by the window.

:func:`report_chunks` yields the text of ``json.dumps(report, indent=2, sort_keys=True) + "\\n"``
piece by piece, the regions read back one at a time: the same bytes as dumping the report
with the regions as a list (``tests/test_regions.py`` compares them), in memory bounded by one
region.
"""

from __future__ import annotations

import json
import tempfile

_MARK = '\n  "regions": []'


class RegionLog:
    """A list of JSON-able dicts written to a temporary file as they are appended.

    Supports ``append``, ``extend``, ``len``, iteration (each entry read back with
    ``json.loads``: equal to what was appended, as far as JSON keeps it - tuples come back as
    lists) and indexing (``log[i]``, by reading up to entry ``i``: for tests and small reports).
    The file is deleted when the log is closed or collected.
    """

    def __init__(self):
        self._fh = tempfile.TemporaryFile("w+b")
        self._n = 0

    def append(self, entry: dict) -> None:
        self._fh.write(json.dumps(entry, sort_keys=True, separators=(",", ":")).encode() + b"\n")
        self._n += 1

    def extend(self, entries) -> None:
        for e in entries:
            self.append(e)

    def __len__(self) -> int:
        return self._n

    def __bool__(self) -> bool:
        return self._n > 0

    def __iter__(self):
        fh = self._fh
        fh.flush()
        end = fh.tell()
        pos = 0
        try:
            while pos < end:
                fh.seek(pos)
                line = fh.readline()
                pos = fh.tell()
                yield json.loads(line)
        finally:
            fh.seek(0, 2)

    def __getitem__(self, i: int) -> dict:
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(i)
        for k, e in enumerate(self):
            if k == i:
                return e
        raise IndexError(i)   # pragma: no cover

    def close(self) -> None:
        self._fh.close()


def report_chunks(report: dict):
    """The text of ``json.dumps(report, indent=2, sort_keys=True) + "\\n"``, region by region
    when ``report["regions"]`` is a :class:`RegionLog` (see the module text)."""
    regions = report.get("regions")
    if not isinstance(regions, RegionLog):
        yield json.dumps(report, indent=2, sort_keys=True) + "\n"
        return
    text = json.dumps(dict(report, regions=[]), indent=2, sort_keys=True) + "\n"
    at = text.index(_MARK) + len(_MARK) - 1          # at the "]" of the empty list
    if not regions:
        yield text
        return
    yield text[:at - 1] + "[\n"
    first = True
    for region in regions:
        body = json.dumps(region, indent=2, sort_keys=True).replace("\n", "\n    ")
        yield ("    " if first else ",\n    ") + body
        first = False
    yield "\n  " + text[at:]
