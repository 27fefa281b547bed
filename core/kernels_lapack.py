"""LAPACK from inside the kernels (numba, :mod:`.jit`): the very routines the numpy code
calls, by their addresses, so the same floats.

- ``dgbsv`` of scipy's LAPACK (``scipy.linalg.cython_lapack``, the library behind the
  ``get_lapack_funcs("gbsv")`` wrapper ``make_interp_spline`` solves with), for
  :func:`between_reference`: knot removal's interpolant and its points between the cutter
  points in one call.
- ``dgesv`` of numpy's LAPACK (the routine ``np.linalg.solve``'s gufunc calls, on the same
  column-major copies), for :func:`refit_solve_finish`: a refit's solve and its finish in
  one call.

A routine is called through an address handed in as an integer (:func:`_call10`, an
intrinsic that casts it to a function pointer), not through a ctypes global: the kernels
stay cacheable. :data:`GBSV` is 0 where the address cannot be found (another scipy
layout); the callers then keep their numpy code. Part of :mod:`.kernels`."""

from __future__ import annotations

import ctypes

import numpy as np

from . import jit as _jit
from .jit import jit
from .kernels_fit import between_parameters
from .kernels_lsq import REFIT_SINGULAR, refit_finish
from .kernels_spline import _combine4, _cubic_levels, _de_boor, _eval_point, _find_interval


def _capsule_address(module, name, signature):
    """Address of the function ``name`` exported in ``module.__pyx_capi__`` if its C
    signature is ``signature``; 0 otherwise."""
    try:
        cap = module.__pyx_capi__[name]
        api = ctypes.pythonapi
        api.PyCapsule_GetName.restype = ctypes.c_char_p
        api.PyCapsule_GetName.argtypes = [ctypes.py_object]
        api.PyCapsule_GetPointer.restype = ctypes.c_void_p
        api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
        cname = api.PyCapsule_GetName(cap)
        sig = cname.decode()
        for long_name in ("__pyx_t_5scipy_6linalg_13cython_lapack_d",):
            sig = sig.replace(long_name, "double")
        if sig.replace(" ", "") != signature.replace(" ", ""):
            return 0
        return int(api.PyCapsule_GetPointer(cap, cname) or 0)
    except Exception:  # noqa: BLE001 - any other layout: the numpy code runs
        return 0


def _gbsv_address():
    try:
        from scipy.linalg import cython_lapack
    except ImportError:  # pragma: no cover
        return 0
    return _capsule_address(cython_lapack, "dgbsv",
                            "void (int *, int *, int *, int *, double *, int *, int *, double *,"
                            " int *, int *)")


GBSV = _gbsv_address()
"""Address of scipy's ``dgbsv`` (32-bit integers), 0 if not found."""


def _gesv_address():
    """Address of the ``dgesv`` numpy's ``np.linalg.solve`` calls: ``scipy_dgesv_64_``
    (64-bit integers) of the OpenBLAS numpy's wheels bundle, looked up from numpy's own
    ``_umath_linalg`` (its dependencies: the routine it is linked to); 0 for any other
    build (the gufunc is then called as before)."""
    try:
        from numpy.linalg import _umath_linalg
        lib = ctypes.CDLL(_umath_linalg.__file__)
        return int(ctypes.cast(lib.scipy_dgesv_64_, ctypes.c_void_p).value or 0)
    except Exception:  # noqa: BLE001 - another numpy build
        return 0


GESV = _gesv_address()
"""Address of numpy's ``dgesv`` (64-bit integers), 0 if not found."""


def _call10(fn, a0, a1, a2, a3, a4, a5, a6, a7, a8, a9):  # pragma: no cover - replaced
    """``fn(a0, ..., a9)``: a void C function of ten pointers (compiled code only; replaced
    by a numba intrinsic when the kernels are built)."""
    raise RuntimeError("_call10 runs only inside compiled kernels")


def _install():
    """Define the intrinsic (numba is imported by then: :func:`.jit.build`)."""
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic

    @intrinsic
    def call10(typingctx, fn, a0, a1, a2, a3, a4, a5, a6, a7, a8, a9):
        sig = types.void(types.int64, *([types.int64] * 10))

        def codegen(context, builder, signature, args):
            ptr = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [ptr] * 10)
            f = builder.inttoptr(args[0], fnty.as_pointer())
            builder.call(f, [builder.inttoptr(a, ptr) for a in args[1:]])
            return context.get_dummy_value()
        return sig, codegen

    @intrinsic
    def call8(typingctx, fn, a0, a1, a2, a3, a4, a5, a6, a7):
        sig = types.void(types.int64, *([types.int64] * 8))

        def codegen(context, builder, signature, args):
            ptr = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [ptr] * 8)
            f = builder.inttoptr(args[0], fnty.as_pointer())
            builder.call(f, [builder.inttoptr(a, ptr) for a in args[1:]])
            return context.get_dummy_value()
        return sig, codegen

    globals()["_call10"] = call10
    globals()["_call8"] = call8


def _call8(fn, a0, a1, a2, a3, a4, a5, a6, a7):  # pragma: no cover - replaced
    """``fn(a0, ..., a7)`` (compiled code only, as :func:`_call10`)."""
    raise RuntimeError("_call8 runs only inside compiled kernels")


_jit.before_build(_install)


@jit
def between_reference(u, q, gbsv):
    """:func:`~nurbspost.core.knots._between_reference_of` in one call for finite points
    ``q`` (m >= 4, float64 C array) on finite, strictly increasing parameters ``u`` (else
    ``ok`` is False): the
    cubic through every point as ``make_interp_spline(u, q, k=3)`` builds it (not-a-knot
    knots, the banded collocation matrix by scipy's de Boor recursion, scipy's ``dgbsv`` at
    address ``gbsv``), then :func:`~nurbspost.core.kernels_fit.between_points`' parameters,
    points and unit tangents. Returns ``(ok, us, points, tangents)``; ``ok`` False (a
    singular system, a coefficient not finite) leaves it to the numpy code."""
    n, d = q.shape
    for i in range(n):  # interpolating_spline's own path takes only these
        ok = np.isfinite(u[i]) and (i == 0 or u[i] > u[i - 1])
        for j in range(d):
            ok = ok and np.isfinite(q[i, j])
        if not ok:
            return False, np.empty(0), np.empty((0, d)), np.empty((0, d))
    t = np.empty(n + 4)
    for j in range(4):
        t[j] = u[0]
        t[n + j] = u[n - 1]
    for j in range(2, n - 2):
        t[j + 2] = u[j]
    # ab (10, n) in Fortran order is abT (n, 10) in C order: ab[r, col] = abT[col, r]
    abT = np.zeros((n, 10))
    h = np.empty(8)
    ell = 3
    for j in range(n):
        x = u[j]
        ell2 = _find_interval(t, 3, x, ell)
        if ell2 < 0:
            return False, np.empty(0), np.empty((0, d)), np.empty((0, d))
        ell = ell2
        _de_boor(t, x, 3, ell, 0, h)
        for a in range(4):
            col = ell - 3 + a
            abT[col, 6 + j - col] = h[a]
    bT = np.empty((d, n))  # the right-hand sides in Fortran order
    for i in range(n):
        for j in range(d):
            bT[j, i] = q[i, j]
    ints = np.empty(6, dtype=np.int32)  # n, kl, ku, nrhs, ldab, info; ldb = n
    ints[0] = n
    ints[1] = 3
    ints[2] = 3
    ints[3] = d
    ints[4] = 10
    ints[5] = 0
    ipiv = np.empty(n, dtype=np.int32)
    base = ints.ctypes.data
    _call10(gbsv, base, base + 4, base + 8, base + 12, abT.ctypes.data, base + 16,
            ipiv.ctypes.data, bT.ctypes.data, base, base + 20)
    if ints[5] != 0:
        return False, np.empty(0), np.empty((0, d)), np.empty((0, d))
    c = np.empty((n, d))
    for i in range(n):
        for j in range(d):
            v = bT[j, i]
            if not np.isfinite(v):
                return False, np.empty(0), np.empty((0, d)), np.empty((0, d))
            c[i, j] = v
    # the points between: all quarters, then the halves, then the three quarters
    m = 3 * (n - 1)
    us = between_parameters(u)
    lo = t[3]
    hi = t[t.size - 4]
    p0 = np.empty((m, d))
    tan = np.empty((m, d))
    keep = np.empty(m, dtype=np.int64)
    buf = np.empty((1, d))
    ell = 3
    r = 0
    for i in range(m):
        x = min(max(us[i], lo), hi)
        ell2 = _find_interval(t, 3, x, ell)
        if ell2 < 0:  # (x is clamped to the domain: not reached)
            _eval_point(t, c, 3, x, 1, d, ell2, h, buf, 0)
        else:  # C and C' from one pass of the levels (each _deBoor_D's operations)
            ell = ell2
            bb = _cubic_levels(t, ell, x)
            _combine4(c, ell - 3, d, bb[4], bb[5], bb[6], bb[7], buf, 0)
        acc = 0.0
        for j in range(d):
            acc = buf[0, j] * buf[0, j] if j == 0 else acc + buf[0, j] * buf[0, j]
        speed = np.sqrt(acc)
        if not speed > 0:
            continue
        for j in range(d):
            tan[r, j] = buf[0, j] / speed
        if ell2 < 0:
            _eval_point(t, c, 3, x, 0, d, ell2, h, p0, r)
        else:
            _combine4(c, ell - 3, d, bb[0], bb[1], bb[2], bb[3], p0, r)
        keep[r] = i
        r += 1
    out = np.empty(r)
    for j in range(r):
        out[j] = us[keep[j]]
    return True, out, p0[:r].copy(), tan[:r].copy()


@jit
def solve(K, rhs, gesv):
    """``np.linalg.solve(K, rhs)`` as numpy's gufunc does it: ``K`` and ``rhs`` copied to
    column-major order, numpy's ``dgesv`` at address ``gesv``. Returns ``(ok, sol)``;
    ``ok`` False (a nonzero ``info``) where numpy raises ``LinAlgError``."""
    nk, d = rhs.shape
    a = np.empty((nk, nk))  # a[c, r] = K[r, c]: K in Fortran order
    for r in range(nk):
        for c in range(nk):
            a[c, r] = K[r, c]
    b = np.empty((d, nk))
    for i in range(nk):
        for j in range(d):
            b[j, i] = rhs[i, j]
    ints = np.empty(3, dtype=np.int64)  # n, nrhs, info; lda = ldb = n
    ints[0] = nk
    ints[1] = d
    ints[2] = 0
    ipiv = np.empty(max(nk, 1), dtype=np.int64)
    base = ints.ctypes.data
    _call8(gesv, base, base + 8, a.ctypes.data, base, ipiv.ctypes.data, b.ctypes.data, base,
           base + 16)
    sol = np.empty((nk, d))
    for i in range(nk):
        for j in range(d):
            sol[i, j] = b[j, i]
    return ints[2] == 0, sol


@jit
def refit_solve_finish(K, rhs, u, q, t, kf, cf, unit, gesv):
    """:func:`solve`, then :func:`~nurbspost.core.kernels_lsq.refit_finish`: its tuple, or
    :data:`~nurbspost.core.kernels_lsq.REFIT_SINGULAR` where numpy's solve would raise
    ``LinAlgError`` (the caller raises as the numpy code does)."""
    ok, sol = solve(K, rhs, gesv)
    if not ok:
        none = np.empty((0, rhs.shape[1]))
        return REFIT_SINGULAR, none, none, t, none, none, False
    return refit_finish(K, rhs, sol, u, q, t, kf, cf, unit)
