import os

import numpy as np
import pytest

# no background compilation of the kernels from the tests (nurbspost.pipeline.warm); the
# kernel policy takes the cache as warm, as the tests of it expect
os.environ.setdefault("NURBSPOST_WARM", "0")


def g01_program(points, *, units="G21", feed=1200.0, header=("%", "O1234 (TEST)"),
                footer=("M05", "M30", "%"), newline="\n", decimals=None):
    """A CAM-like G01 program through ``points`` (mm), in mm or inch."""
    unit = 25.4 if units == "G20" else 1.0
    dec = decimals or (4 if units == "G20" else 3)
    p = np.asarray(points, float) / unit
    lines = list(header) + [f"{units} G90 G17 G94", "T1 M06", "S12000 M03",
                            f"G00 X{p[0, 0]:.{dec}f} Y{p[0, 1]:.{dec}f} Z{p[0, 2] + 5:.{dec}f}",
                            f"G01 Z{p[0, 2]:.{dec}f} F{feed / unit:.1f}"]
    n = 10
    for i, q in enumerate(p[1:], start=1):
        words = f"X{q[0]:.{dec}f} Y{q[1]:.{dec}f} Z{q[2]:.{dec}f}"
        lines.append(f"N{n} G01 {words}" if i == 1 else f"N{n} {words}")
        n += 10
    lines.append("G00 Z25.")
    lines += list(footer)
    return newline.join(lines) + newline


@pytest.fixture
def helix_program():
    s = np.linspace(0, 4 * np.pi, 500)
    pts = np.round(np.c_[40 * np.cos(s), 25 * np.sin(s), -1 + 0.5 * s], 3)
    return g01_program(pts)


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="rewrite the committed golden files (golden/) instead of comparing")


@pytest.fixture(scope="session")
def update_golden(request):
    """True when pytest runs with --update-golden."""
    return bool(request.config.getoption("--update-golden"))
