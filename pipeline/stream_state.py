"""What the streaming engine (:mod:`nurbspost.pipeline.stream`) measures and returns:
:class:`Phases` (wall time per phase, for the benchmark) and :class:`StreamResult` (the
figures of the fit report)."""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field


class Phases:
    """Wall time per phase (``read``, ``fit``, ``check``, ``write``) in ``seconds``, and the
    CPU time of this process per phase in ``cpu`` (worker processes not included), for the
    benchmark.

    ``enter(name)`` switches the current phase and returns the previous one; ``on_switch`` (if
    given) is called with the new phase name (the benchmark samples memory per phase)."""

    def __init__(self, on_switch=None):
        self.seconds: dict = {}
        self.cpu: dict = {}
        self.current = None
        self._t = time.perf_counter()
        self._c = time.process_time()
        self._on_switch = on_switch

    def enter(self, name):
        now, cpu = time.perf_counter(), time.process_time()
        prev = self.current
        if prev is not None:
            self.seconds[prev] = self.seconds.get(prev, 0.0) + now - self._t
            self.cpu[prev] = self.cpu.get(prev, 0.0) + cpu - self._c
        self._t, self._c = now, cpu
        self.current = name
        if self._on_switch is not None:
            self._on_switch(name)
        return prev

    @contextlib.contextmanager
    def phase(self, name):
        prev = self.enter(name)
        try:
            yield
        finally:
            self.enter(prev)


class _NoPhases:
    def enter(self, name):
        return None

    @contextlib.contextmanager
    def phase(self, name):
        yield


@dataclass
class StreamResult:
    """Figures of a streamed fit (the fit report without ``seconds``: see :func:`report`)."""

    filename: str
    input_lines: int = 0
    output_lines: int = 0
    chains: int = 0
    points_in: int = 0
    nurbs_blocks: int = 0
    nurbs_curves: int = 0
    control_points: int = 0
    max_deviation_mm: float = 0.0
    max_path_deviation_mm: float = 0.0
    units: str = "G21"
    regions: list = field(default_factory=list)
    fits: list = field(default_factory=list)
    dialect: dict | None = None     # dialect_counts of the output (report key "dialect")
