"""Byte-transparent input and atomic output files (``-`` is stdin / stdout)."""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import sys
import tempfile

from ..core.errors import InputError, OutputError


def read_text(path: str) -> str:
    """Whole text of ``path`` (``-`` = stdin), decoded UTF-8 with ``surrogateescape`` (so any
    bytes round-trip), newlines kept. Raises :class:`InputError` if it cannot be read."""
    if path == "-":
        data = sys.stdin.buffer.read()
    else:
        try:
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError as exc:
            raise InputError(path, None, exc.strerror or str(exc)) from None
    return data.decode("utf-8", errors="surrogateescape")


def write_atomic(path: str, chunks) -> None:
    """Write text ``chunks`` to ``path`` atomically (:class:`atomic_output`); ``-`` is stdout.

    ``chunks`` may be a generator: if it raises, no output file is left behind (and nothing
    is written to stdout, which gets the text only once all of it exists). Raises
    :class:`OutputError` if the file cannot be written.
    """
    with atomic_output(path) as write:
        for chunk in chunks:
            write(chunk)


def _special(path: str) -> bool:
    """Whether ``path`` exists and is not a regular file (a device such as ``/dev/null``, a
    FIFO, a socket): such a node is written in place, never replaced by a renamed file."""
    try:
        return not stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False


def _file_mode(path: str) -> int:
    """The mode a plain ``open(path, "w")`` would give (mkstemp makes 0600 files)."""
    try:
        return os.stat(path).st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


class atomic_output:
    """``with atomic_output(path) as write: write(text) ...``: the text goes to a temporary
    file beside ``path``, renamed to ``path`` when the block ends without an exception and
    removed when it raises, so no partial file is ever left. For ``-`` (stdout) the text is
    spooled to an anonymous temporary file and copied to stdout at the end (nothing reaches
    stdout when the block raises). Memory stays bounded either way: text is written through a
    buffer of about ``buffer`` characters. Raises :class:`OutputError` if the file cannot be
    written."""

    def __init__(self, path: str, buffer: int = 1 << 20):
        self.path = path
        # a symbolic link keeps pointing where it did: its target is replaced; a device or
        # FIFO (-o /dev/null) is written in place, after the text is complete, like stdout
        self._dest = os.path.realpath(path) if path != "-" else "-"
        self._in_place = self._dest != "-" and _special(self._dest)
        self._limit = buffer
        self._parts: list = []
        self._size = 0
        self._fh = None
        self._tmp = None

    def __enter__(self):
        if self.path == "-" or self._in_place:
            self._fh = tempfile.TemporaryFile()
        else:
            directory = os.path.dirname(self._dest)
            try:
                fd, self._tmp = tempfile.mkstemp(prefix=".nurbspost-", suffix=".tmp",
                                                 dir=directory)
            except OSError as exc:
                raise OutputError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
            self._fh = os.fdopen(fd, "wb")
        return self.write

    def write(self, text: str) -> None:
        self._parts.append(text)
        self._size += len(text)
        if self._size >= self._limit:
            self._flush()

    def _flush(self):
        if self._parts:
            self._fh.write("".join(self._parts).encode("utf-8", errors="surrogateescape"))
            self._parts.clear()
            self._size = 0

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self._commit()
            return False
        self._discard()
        if issubclass(exc_type, OSError):   # writing the temporary file failed (disk full)
            raise OutputError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        return False

    def _commit(self) -> None:
        """Flush, close and rename the temporary file to the path (stdout: copy it there)."""
        try:
            self._flush()
            if self.path == "-" or self._in_place:
                self._fh.seek(0)
                with contextlib.ExitStack() as stack:
                    if self.path == "-":
                        out = sys.stdout.buffer
                    else:
                        out = stack.enter_context(open(self._dest, "wb"))
                    while True:
                        data = self._fh.read(1 << 20)
                        if not data:
                            break
                        out.write(data)
                    out.flush()
                self._fh.close()
            else:
                self._fh.close()
                os.chmod(self._tmp, _file_mode(self._dest))
                os.replace(self._tmp, self._dest)
        except OSError as err:
            self._discard()
            raise OutputError(f"{self.path}: cannot write: {err.strerror or err}") from None

    def _discard(self) -> None:
        """Close and remove the temporary file (nothing reaches the path)."""
        with contextlib.suppress(OSError):
            self._fh.close()
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self._tmp)


@contextlib.contextmanager
def atomic_outputs(paths: list):
    """``with atomic_outputs([out, report]) as (write, write_report):`` several files written
    as one, each as :class:`atomic_output` writes it: every temporary file is made before the
    block runs (so a path that cannot be written fails before anything is written, a report
    beside an output too), and all are renamed, in the order given, when the block ends
    without an exception, else all removed. A path None gets the writer None."""
    outs = []
    try:
        for path in paths:
            out = atomic_output(path) if path is not None else None
            if out is not None:
                out.__enter__()
            outs.append(out)
    except BaseException:
        for out in outs:
            if out is not None:
                out._discard()
        raise
    try:
        yield [out.write if out is not None else None for out in outs]
    except BaseException as exc:
        for out in outs:
            if out is not None:
                out._discard()
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            name = next(p for p in paths if p is not None)
            raise OutputError(f"{name}: cannot write: {exc.strerror or exc}") from None
        raise
    for k, out in enumerate(outs):
        if out is None:
            continue
        try:
            out._commit()
        except BaseException:
            for later in outs[k + 1:]:
                if later is not None:
                    later._discard()
            raise


def write_files(pairs) -> None:
    """Write ``(path, chunks)`` pairs as one (:func:`atomic_outputs`; a pair whose path is
    None is skipped): nothing is written unless every file can be."""
    pairs = [(path, chunks) for path, chunks in pairs if path is not None]
    with atomic_outputs([path for path, _ in pairs]) as writes:
        for write, (_, chunks) in zip(writes, pairs):
            for chunk in chunks:
                write(chunk)


@contextlib.contextmanager
def readable_twice(path: str):
    """``with readable_twice(path) as src:`` a path the program can be read from more than
    once (the jump-target scan, then the reader): ``path`` itself for a regular file, else a
    temporary copy of it, deleted afterwards (standard input ``-``, a pipe such as bash's
    ``<(..)`` ``/dev/fd/63``, a named FIFO: each can be read only once). Raises
    :class:`InputError` if it cannot be read."""
    if path != "-" and not _special(path):
        yield path
        return
    try:
        source = sys.stdin.buffer if path == "-" else open(path, "rb")
    except OSError as exc:
        raise InputError(path, None, exc.strerror or str(exc)) from None
    with contextlib.ExitStack() as stack:
        if source is not sys.stdin.buffer:
            stack.enter_context(source)
        with tempfile.NamedTemporaryFile(prefix="nurbspost-input-", suffix=".nc",
                                         delete=False) as fh:
            name = fh.name
            try:
                shutil.copyfileobj(source, fh, 1 << 22)
            except OSError as exc:
                os.unlink(name)
                raise InputError(path, None, exc.strerror or str(exc)) from None
    try:
        yield name
    finally:
        with contextlib.suppress(OSError):
            os.unlink(name)
