"""The region list kept on disk (pipeline/regions.py): the same report bytes as a list."""

from __future__ import annotations

import json

from nurbspost.pipeline.fit import fit_path, fit_program
from nurbspost.pipeline.options import FitOptions
from nurbspost.pipeline.regions import RegionLog, report_chunks
from nurbspost.gcode.reader import read_program

from test_pool import _program


def _dumps(rep):
    return json.dumps(rep, indent=2, sort_keys=True) + "\n"


def test_report_chunks_are_json_dumps():
    entries = [{"chain": 0, "first_line": 3, "join": "start", "x": 1.0 / 3, "n": None,
                "nested": {"b": [1, 2.5e-07, "q\"u\u00e9"], "a": {}}, "empty": []},
               {"chain": 1, "first_line": 9, "join": "corner", "rule": "never-bigger"}]
    for n in (0, 1, 2):
        log = RegionLog()
        log.extend(entries[:n])
        rep = {"schema": "1.3.0", "status": "fitted", "regions": log, "tool_chains": [],
               "units": "G21", "dialect": {"written": {"g06.2": 2}}}
        assert "".join(report_chunks(rep)) == _dumps(dict(rep, regions=entries[:n]))
        assert len(log) == n and list(log) == entries[:n] and bool(log) == (n > 0)
        if n:
            assert log[-1] == entries[n - 1] and log[0] == entries[0]
        log.append({"chain": 5})            # appending after a read goes to the end
        assert list(log)[-1] == {"chain": 5} and len(log) == n + 1


def test_fit_path_report_file_is_the_dumped_report(tmp_path):
    """The streamed report file is byte for byte ``json.dumps`` of the report with its regions
    as a list, and they are the regions of the in-memory fit of the same program."""
    src = tmp_path / "p.nc"
    text = _program(n_pass=3, long_n=150)
    src.write_text(text)
    rep_path = tmp_path / "r.json"
    rep = fit_path(str(src), str(tmp_path / "o.nc"), FitOptions(tol=0.005), report=str(rep_path))
    assert isinstance(rep["regions"], RegionLog) and len(rep["regions"]) >= 3
    written = rep_path.read_text()
    assert written == _dumps(dict(rep, regions=list(rep["regions"])))
    mem = fit_program(read_program(text, str(src)), FitOptions(tol=0.005)).report
    untimed = lambda rs: [{k: v for k, v in r.items() if not k.endswith("_us")} for r in rs]  # noqa: E731
    assert untimed(json.loads(written)["regions"]) == untimed(mem["regions"])


def test_stdin_is_streamed_through_a_spool_file(tmp_path, monkeypatch):
    """fit_path("-") copies stdin to a temporary file and streams it (no whole-program read):
    the same bytes as from the file, messages name "-", and the copy is deleted."""
    import io
    import os
    import sys

    import nurbspost.pipeline.fit as pfit

    text = _program(n_pass=2, long_n=150)
    src = tmp_path / "p.nc"
    src.write_text(text)
    from_file = tmp_path / "a.nc"
    fit_path(str(src), str(from_file), FitOptions(tol=0.005))
    import nurbspost.pipeline.io as pio

    spools = []
    real = pio.tempfile.NamedTemporaryFile

    def spooling(*a, **k):          # the copy of stdin (pipeline.io.readable_twice)
        fh = real(*a, **k)
        spools.append(fh.name)
        return fh

    monkeypatch.setattr(pio.tempfile, "NamedTemporaryFile", spooling)
    monkeypatch.setattr(pfit, "read_program", lambda *a, **k: (_ for _ in ()).throw(
        AssertionError("read whole")))
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text.encode())))
    rep = fit_path("-", str(tmp_path / "b.nc"), FitOptions(tol=0.005))
    assert (tmp_path / "b.nc").read_bytes() == from_file.read_bytes()
    assert rep["input"] == "-" and rep["nurbs_curves"] >= 2
    assert len(spools) == 1 and not os.path.exists(spools[0])
