"""Compiled inner loops of the fitter (numba), bit for bit the numpy code they replace.

The fitter judges ~20 candidate curves per region, and each judgement is a few dozen small
numpy calls on ~170 points, so its cost is per-call overhead, not arithmetic. The kernels
do one judgement step in one call: spline evaluation (scipy's de Boor recursion, the
same operations in the same order as ``scipy.interpolate._dierckx.evaluate_spline``), the
damped Newton foot points of :meth:`~nurbspost.core.curve.NurbsCurve.project`, the
candidate guards, the contour-band bound, the least-squares sums and the Schoenberg-Whitney
check.

The kernels take cubic splines (the fitter's degree; callers keep numpy for other degrees)
and points of 2 to :data:`MAX_DIM` coordinates. Every kernel performs the same
floating-point operations in the same order as the numpy
code beside it (no fast-math, no reassociation: sums run left to right as numpy's do for
the short rows involved), so the fitter takes the same decisions and writes the same bytes
with or without numba; ``tests/test_kernels.py`` compares both paths bit for bit.

This module is the face; the kernels live by idea in :mod:`.kernels_spline` (evaluation and
the shared scalar helpers), :mod:`.kernels_fit` (foot points, guards, the between test),
:mod:`.kernels_lsq` (least squares) and :mod:`.kernels_band` (the band bound), :mod:`.kernels_guards` (a candidate's guards with
certified bounds), :mod:`.kernels_points` (the three-point radius), :mod:`.kernels_features` (inflections and
curvature maxima), on the lazy
numba machinery of :mod:`.jit`.

numba is optional (``pip install nurbspost[fast]``): without it, or with the environment
variable ``NURBSPOST_JIT=0``, :data:`ENABLED` is False and callers keep their numpy code.
Compiled code is cached on disk (``cache=True``), so only the first run after an install
pays the compilation.
"""

from __future__ import annotations

from . import jit as _jit_machinery

ENABLED = _jit_machinery.ENABLED
"""Whether the callers use the kernels (numba installed and not switched off). numba is
imported, and the kernels compiled or loaded from its cache, at the first call of a kernel,
so commands that never fit or project pay nothing for it."""

MAX_DIM = 7
"""The kernels take points of 2 to this many coordinates: numpy's ``einsum("ij,ij->i")``
sums rows that short in two lanes (even and odd columns, each left to right, then the two),
and the kernels' dot products do the same."""

from .kernels_spline import curvature_parts, evaluate  # noqa: E402
from .kernels_fit import between_points, foot_points, guards_finish, guards_raw, newton, within_between  # noqa: E402
from .kernels_lsq import (REFIT_NUMPY, REFIT_OK, REFIT_SINGULAR, lsq_kkt, refit_finish,  # noqa: E402
                          refit_system, schoenberg_whitney)
from .kernels_band import (BAND_FAIL, BAND_NUMPY, BAND_PASS, band_finish, band_pilot,  # noqa: E402
                           band_samples, band_verdict)
from .kernels_guards import guards_bound  # noqa: E402
from .kernels_lapack import GBSV, GESV, between_reference, refit_solve_finish, solve  # noqa: E402
from .kernels_points import noise_median, three_point_radius, turn_parts  # noqa: E402
from .kernels_features import FEATURES_NUMPY, FEATURES_OK, feature_set, inflections, maxima, valid_points  # noqa: E402

_jit_machinery.register(__name__)

__all__ = ["ENABLED", "MAX_DIM", "curvature_parts", "evaluate", "foot_points", "guards_finish", "guards_raw",
           "newton", "within_between", "lsq_kkt", "schoenberg_whitney", "refit_system",
           "refit_finish", "REFIT_OK", "REFIT_NUMPY", "REFIT_SINGULAR", "band_finish",
           "band_pilot", "band_samples", "band_verdict", "BAND_PASS", "BAND_FAIL", "BAND_NUMPY", "guards_bound",
           "three_point_radius", "FEATURES_OK", "FEATURES_NUMPY", "feature_set", "inflections",
           "maxima", "valid_points", "turn_parts", "noise_median", "between_points", "GBSV", "GESV", "between_reference",
           "refit_solve_finish", "solve"]
