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

:func:`in_thread` is the same protocol in a thread of this process: for calls whose time
goes into the compiled kernels (numba, ``nogil``) and numpy's large-array loops, which run
beside this thread's Python; nothing is copied or pickled, and the outcome is the call's
own (its result, or its exception raised by ``wait()``).
"""

from __future__ import annotations

import os
import pickle
import struct
import threading

_FAILED = b"!"       # the child could not pickle its outcome


def can_fork() -> bool:
    """Whether :func:`beside` runs its call in another process here."""
    return hasattr(os, "fork")


def beside(fn):
    """Start ``fn()`` in a forked child; returns ``wait()``: its result (see the module
    text). ``wait.cancel()`` stops the child instead (a caller leaving on an exception of
    its own). The outcome travels pickled (protocol 5), its large arrays out of band: their
    bytes are written to the pipe from the arrays and read into the arrays that come back,
    no copy into one bytes object on either side."""
    if not can_fork():
        def wait():
            return fn()

        wait.cancel = lambda: None
        return wait
    r, w = os.pipe()
    _wide(w)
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
                data, views = _dumps(out)
            except Exception:
                data, views = _FAILED, []
            with os.fdopen(w, "wb", buffering=0) as fh:
                head = struct.pack(f"<QQ{len(views)}Q", len(data), len(views),
                                   *(v.nbytes for v in views))
                for part in (head, data, *views):
                    _write_all(fh, part)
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
            with os.fdopen(r, "rb", buffering=0) as fh:
                got = _receive(fh)
        finally:
            _, status = os.waitpid(pid, 0)
        if got is None or got[0] == _FAILED or status != 0:
            return fn()               # the child failed to hand it back: the same call here
        ok, value = pickle.loads(got[0], buffers=got[1])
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


def _dumps(out):
    """``(pickle, out-of-band buffers as flat byte views)``; all in band if a buffer is not
    contiguous."""
    bufs = []
    data = pickle.dumps(out, protocol=5, buffer_callback=bufs.append)
    try:
        return data, [b.raw() for b in bufs]
    except BufferError:
        return pickle.dumps(out, protocol=5), []


def _wide(fd) -> None:
    """A larger pipe buffer where Linux allows it (fewer switches between the processes)."""
    try:
        import fcntl

        fcntl.fcntl(fd, getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
    except (ImportError, OSError):
        pass


def _write_all(fh, data) -> None:
    view = memoryview(data).cast("B")
    while len(view):
        n = fh.write(view)
        view = view[n:]


def _read_into(fh, buf) -> bool:
    view = memoryview(buf)
    while len(view):
        n = fh.readinto(view)
        if not n:
            return False
        view = view[n:]
    return True


def _receive(fh):
    """``(pickle, buffers)`` as the child wrote them, or None if the stream ends early (the
    child died)."""
    head = bytearray(16)
    if not _read_into(fh, head):
        return None
    size, count = struct.unpack("<QQ", head)
    sizes = bytearray(8 * count)
    if not _read_into(fh, sizes):
        return None
    data = bytearray(size)
    if not _read_into(fh, data):
        return None
    buffers = []
    for n in struct.unpack(f"<{count}Q", sizes):
        b = bytearray(n)
        if not _read_into(fh, b):
            return None
        buffers.append(b)
    return bytes(data), buffers


def in_thread(fn):
    """Start ``fn()`` in a new thread of this process; returns ``wait()``: its result, or its
    exception raised (see the module text). ``wait.cancel()`` only forgets it (a thread
    cannot be stopped; it ends on its own, a daemon thread)."""
    out = []

    def run():
        try:
            out.append((True, fn()))
        except BaseException as exc:          # handed to wait()
            out.append((False, exc))

    t = threading.Thread(target=run, name="nurbspost-beside", daemon=True)
    t.start()
    done = []

    def wait():
        if done:
            raise RuntimeError("wait() called twice")
        done.append(True)
        t.join()
        ok, value = out[0]
        if not ok:
            raise value
        return value

    def cancel():
        done.append(True)

    wait.cancel = cancel
    return wait
