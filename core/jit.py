"""numba made optional and lazy for the compiled kernels (:mod:`.kernels` and the
``kernels_*`` modules it gathers).

A kernel is written as plain Python under :func:`jit` (or :func:`inline`): until the first
call of any kernel it is a :class:`_Lazy` placeholder. That first call imports numba and turns
every placeholder into a numba dispatcher (:func:`build`), in every module that holds one,
including the names one kernel module imported from another (a compiled kernel finds its
callees through its module's globals), then runs the call. Without numba, or with
``NURBSPOST_JIT=0``, :data:`ENABLED` is False and nothing here is ever built: the callers keep
their numpy code.
"""

from __future__ import annotations

import importlib.util
import os
import sys

ENABLED = (os.environ.get("NURBSPOST_JIT", "1") != "0"
           and importlib.util.find_spec("numba") is not None)
"""Whether numba is installed and not switched off (the callers read
:data:`nurbspost.core.kernels.ENABLED`, which starts as this)."""

AVAILABLE = ENABLED
"""Whether the kernels can be used at all (numba installed, ``NURBSPOST_JIT`` not 0)."""

_FLAGGED = ("nurbspost.core.kernels", "nurbspost.core.sweep_kernels",
            "nurbspost.core.sample_kernels")
"""The modules whose ``ENABLED`` the callers read."""


def set_enabled(on: bool) -> bool:
    """Use the compiled kernels (``on``, only where :data:`AVAILABLE`) or the numpy code for
    the calls that follow; returns whether they were in use. Both give the same floats, so
    this is a choice of speed only: loading the compiled kernels costs ~0.3 s of CPU per
    process (the first run after an install compiles them: ~15 s), more than the numpy code
    spends on a small program (:func:`nurbspost.pipeline.pool.kernels_for`)."""
    global ENABLED
    import importlib

    was = ENABLED
    ENABLED = bool(on) and AVAILABLE
    for name in _FLAGGED:
        (sys.modules.get(name) or importlib.import_module(name)).ENABLED = ENABLED
    return was


_INLINE = set()
_MODULES = []   # names of the modules whose globals hold kernels (placeholders until built)
_BUILT = False
_BEFORE = []    # callables run once numba is imported, before the first kernel is compiled


def before_build(fn) -> None:
    """Have :func:`build` call ``fn()`` once, after importing numba and before compiling:
    a kernel module defines its numba intrinsics there (importing numba at module import
    would cost every command that never fits)."""
    _BEFORE.append(fn)


class _Lazy:
    """A kernel before numba is imported: the first call of any kernel turns every one of
    them into a numba dispatcher (:func:`build`) and then runs it."""

    def __init__(self, f):
        self.py_func = f
        self.compiled = None
        self.__name__ = f.__name__
        self.__doc__ = f.__doc__
        self.__module__ = f.__module__

    def __call__(self, *args):
        if self.compiled is None:
            build()
        return self.compiled(*args)


def register(module_name: str) -> None:
    """Have :func:`build` replace the placeholders in the globals of ``module_name`` (a
    module that imports kernels by name without defining any, such as the face
    :mod:`.kernels`)."""
    if module_name not in _MODULES:
        _MODULES.append(module_name)


def build() -> None:
    """Compile (or load from numba's cache) every kernel not built yet and put the dispatchers
    in place of the placeholders, in every registered module. A module imported after the
    first build (``gcode.run_scan`` is imported by the first streamed read, which may come
    after a fit) gets its kernels at their first call."""
    global ENABLED, _BUILT
    spaces = [vars(sys.modules[name]) for name in _MODULES if name in sys.modules]
    lazy = {}
    for g in spaces:
        for v in g.values():
            if isinstance(v, _Lazy) and v.compiled is None:
                lazy[id(v)] = v
    if lazy:
        try:
            import numba
        except ImportError:  # pragma: no cover - find_spec saw it, the import failed
            ENABLED = False
            for g in spaces:
                if "ENABLED" in g:
                    g["ENABLED"] = False
            for v in lazy.values():
                v.compiled = v.py_func
        else:
            while _BEFORE:
                _BEFORE.pop(0)()
            for v in lazy.values():
                v.compiled = numba.njit(cache=True, nogil=True, error_model="numpy",
                                        inline="always" if v.__name__ in _INLINE
                                        else "never")(v.py_func)
    _BUILT = True
    for g in spaces:
        for name, v in list(g.items()):
            if isinstance(v, _Lazy):
                g[name] = v.compiled


def jit(f):
    """A kernel: compiled with numba at the first kernel call."""
    register(f.__module__)
    return _Lazy(f)


def inline(f):
    """A small helper that calls others, inlined into its callers by numba: a call that
    LLVM does not inline passes (and reference-counts) every array argument, which costs
    more than the arithmetic of one point."""
    _INLINE.add(f.__name__)
    return jit(f)
