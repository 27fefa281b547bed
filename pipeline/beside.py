"""One call run beside this process, in a forked child (``verify`` on two cores).

:func:`beside` forks, runs ``fn()`` in the child and hands its result back through a pipe
(pickled); the caller goes on with its own work and later calls the returned ``wait()``.
The child starts as a copy of this process (copy-on-write: the programs' texts, the loaded
kernels), so ``fn`` reads and computes exactly what it would here, the same floats.

The outcome is the one of ``fn()`` called here, whatever happens to the child: its
exception is raised by ``wait()`` (:class:`~nurbspost.core.errors.InputError` keeps its
``file:line``); if the child cannot hand its outcome back (it died, or the outcome does not
pickle), ``wait()`` calls ``fn()`` in this process instead. Without ``os.fork`` (not POSIX)
``fn()`` simply runs at ``wait()``.
"""

from __future__ import annotations

import os
import pickle

_FAILED = b"!"       # the child could not pickle its outcome


def can_fork() -> bool:
    """Whether :func:`beside` runs its call in another process here."""
    return hasattr(os, "fork")


def beside(fn):
    """Start ``fn()`` in a forked child; returns ``wait()``: its result (see the module
    text). ``wait.cancel()`` stops the child instead (a caller leaving on an exception of
    its own)."""
    if not can_fork():
        def wait():
            return fn()

        wait.cancel = lambda: None
        return wait
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:                      # the child: never returns into the caller's code
        code = 0
        try:
            os.close(r)
            try:
                out = (True, fn())
            except BaseException as exc:      # handed back, raised by wait()
                out = (False, exc)
            try:
                data = pickle.dumps(out, protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:
                data = _FAILED
            with os.fdopen(w, "wb") as fh:
                fh.write(data)
        except BaseException:
            code = 1
        finally:
            os._exit(code)            # no atexit handlers, no flush of the parent's buffers
    os.close(w)
    done = []

    def wait():
        if done:
            raise RuntimeError("wait() called twice")
        done.append(True)
        try:
            with os.fdopen(r, "rb") as fh:
                data = fh.read()
        finally:
            _, status = os.waitpid(pid, 0)
        if not data or data == _FAILED or status != 0:
            return fn()               # the child failed to hand it back: the same call here
        ok, value = pickle.loads(data)
        if not ok:
            raise value
        return value

    def cancel():
        """Stop the child (the caller will not wait for it: an exception of its own)."""
        if done:
            return
        done.append(True)
        try:
            os.kill(pid, 9)
        except OSError:
            pass
        os.close(r)
        os.waitpid(pid, 0)

    wait.cancel = cancel
    return wait
