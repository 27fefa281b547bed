"""Program files read in pieces that end at line ends (bytes; the readers decode them)."""

from __future__ import annotations

import sys
from collections.abc import Iterator

from ..core.errors import InputError

CHUNK_BYTES = 1 << 22
"""Bytes read at a time."""


def file_byte_chunks(path, chunk: int = CHUNK_BYTES) -> Iterator[bytes]:
    """The bytes of a file (``"-"``: standard input) in pieces of about ``chunk`` bytes, each
    ending with ``\\n`` but the last (which has no ``\\n`` only where the file does not end
    with one; a file without any ``\\n`` is one piece). Raises :class:`InputError` if the file
    cannot be opened."""
    name = str(path)
    if name == "-":
        fh = sys.stdin.buffer
    else:
        try:
            fh = open(path, "rb")
        except OSError as exc:
            raise InputError(name, None, exc.strerror or str(exc)) from None
    try:
        rest = b""
        while True:
            data = fh.read(chunk)
            if not data:
                break
            data = rest + data
            cut = data.rfind(b"\n") + 1
            if cut == 0:
                rest = data
                continue
            rest = data[cut:]
            yield data[:cut]
        if rest:
            yield rest
    finally:
        if fh is not sys.stdin.buffer:
            fh.close()
