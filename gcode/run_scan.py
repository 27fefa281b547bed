"""The run reader's search for plain lines compiled: one pass over a chunk's bytes (and the
same pass for the body lines of G06.2 curves, :func:`scan_bodies`).

:func:`~nurbspost.gcode.runs.interpret_items` finds the runs of plain G1 lines with the regular
expression :data:`~nurbspost.gcode.runs.PLAIN_RUN` and then reads each run's numbers with
``numpy.fromstring``. With numba (:mod:`nurbspost.core.jit`), :func:`scan` does both in one
compiled pass: per line whether it is a plain line - the same grammar, as a deterministic
automaton (optional blanks, an optional ``N`` word of digits, an optional ``G1``/``G01``/``G001``
word, one or more words of X Y Z F with a number ``[+-]?(digits[.digits]|.digits)``, blanks
between and after, the line end ``\\n``, ``\\r\\n`` or the end of the text) - and the letter
code and the value of every word of the plain lines.

Values: a number whose digits form an integer ``m <= 2^53`` with ``k <= 22`` digits after the
point is ``m / 10^k``, one IEEE division of two exact doubles, so correctly rounded: the float
``fromstring`` (and ``float``) gives. A plain line with any other number (more digits) makes
:func:`scan` return None, and the caller reads that chunk with the regular expression
(``tests/test_run_scan.py`` compares both on generated and real programs).
"""

from __future__ import annotations

import numpy as np

from ..core import jit as _jit
from ..core.jit import jit

_P10 = np.array([float(f"1e{k}") for k in range(23)])
_EXACT = float(2 ** 53)
SCAN_MIN_BYTES = 1 << 16
"""Chunks of at least this many bytes are scanned compiled (numba's start costs about as much
as the regular expression on ~5 MB; once the kernels are loaded every chunk is)."""


@jit
def _scan(b, p10, letters, n_code, g_code):
    """``(line_start (L + 1,), plain (L,), word_start (L + 1,), code, value, exact)`` for
    the grammar of ``letters`` (per byte the code of a word letter, -1 for others), the code
    of an ``N`` word and of a ``G1`` word (-1: no G word in the grammar)."""
    n = b.size
    L = 0
    words = 0
    for i in range(n):
        c = b[i]
        if c == 10:
            L += 1
        elif c >= 65:
            words += 1
    if n > 0 and b[n - 1] != 10:
        L += 1
    line_start = np.empty(L + 1, dtype=np.int64)
    plain = np.zeros(L, dtype=np.bool_)
    word_start = np.empty(L + 1, dtype=np.int64)
    code = np.empty(words, dtype=np.int8)
    value = np.empty(words, dtype=np.float64)
    exact = True
    nw = 0
    p = 0
    for ln in range(L):
        line_start[ln] = p
        word_start[ln] = nw
        e = p
        while e < n and b[e] != 10:
            e += 1
        nxt = e + 1 if e < n else n
        if e > p and b[e - 1] == 13:
            e -= 1                       # \r\n, or a final \r at the end of the text
        i = p
        ok = True
        inexact = False
        w0 = nw
        while i < e and (b[i] == 32 or b[i] == 9):
            i += 1
        if i < e and (b[i] | 32) == 110:                 # N digits
            i += 1
            while i < e and (b[i] == 32 or b[i] == 9):
                i += 1
            j = i
            m = 0.0
            while i < e and 48 <= b[i] <= 57:
                m = m * 10.0 + (b[i] - 48)
                if m > 9e15:
                    inexact = True
                i += 1
            if i == j:
                ok = False
            else:
                code[nw] = n_code
                value[nw] = m
                nw += 1
                while i < e and (b[i] == 32 or b[i] == 9):
                    i += 1
        if ok and g_code >= 0 and i < e and (b[i] | 32) == 103:          # G 0* 1
            i += 1
            while i < e and (b[i] == 32 or b[i] == 9):
                i += 1
            while i < e and b[i] == 48:
                i += 1
            if i < e and b[i] == 49:
                i += 1
                code[nw] = g_code
                value[nw] = 1.0
                nw += 1
                while i < e and (b[i] == 32 or b[i] == 9):
                    i += 1
            else:
                ok = False
        count = 0
        while ok and i < e:
            k = letters[b[i]]
            if k < 0:
                ok = False
                break
            i += 1
            while i < e and (b[i] == 32 or b[i] == 9):
                i += 1
            neg = False
            if i < e and (b[i] == 43 or b[i] == 45):
                neg = b[i] == 45
                i += 1
            m = 0.0
            digits = 0
            frac = 0
            dot = False
            while i < e:
                c = b[i]
                if 48 <= c <= 57:
                    m = m * 10.0 + (c - 48)
                    if m > 9e15:
                        inexact = True
                    digits += 1
                    if dot:
                        frac += 1
                elif c == 46 and not dot:
                    dot = True
                else:
                    break
                i += 1
            if digits == 0:
                ok = False
                break
            if frac > 22:
                inexact = True
                frac = 22
            v = m / p10[frac] if frac > 0 else m
            code[nw] = k
            value[nw] = -v if neg else v
            nw += 1
            count += 1
            while i < e and (b[i] == 32 or b[i] == 9):
                i += 1
        if ok and count > 0 and i == e:
            plain[ln] = True
            if inexact:
                exact = False
        else:
            nw = w0
        p = nxt
    line_start[L] = n
    word_start[L] = nw
    return line_start, plain, word_start, code[:nw], value[:nw], exact


def usable(size: int) -> bool:
    """Whether a chunk of ``size`` bytes is scanned compiled (numba there and worth it)."""
    return _jit.ENABLED and (size >= SCAN_MIN_BYTES or _jit._BUILT)


def _letters(word_letters: str) -> np.ndarray:
    table = np.full(256, -1, dtype=np.int8)
    for k, c in enumerate(word_letters):
        table[ord(c)] = table[ord(c.lower())] = k
    return table


_PLAIN_LETTERS = _letters("XYZF")
_BODY_LETTERS = _letters("KXYZR")


def scan(data: bytes):
    """The plain lines of ``data`` (a chunk's bytes, ASCII offsets = character offsets):
    ``(line_start, plain, word_start, code, value)`` - line ``l`` is ``data[line_start[l]:
    line_start[l + 1]]``, its words (if ``plain[l]``) ``code[word_start[l]:word_start[l +
    1]]`` (X Y Z F G N = 0..5, :data:`nurbspost.gcode.runs._CODE`) with their ``value`` - or
    None where a plain line has a number this reading does not take exactly (see the module
    text)."""
    got = _scan(np.frombuffer(data, dtype=np.uint8), _P10, _PLAIN_LETTERS, 5, 4)
    return got[:5] if got[5] else None


def scan_bodies(data: bytes):
    """The G06.2 body lines of ``data`` as :func:`scan` gives plain lines: the grammar of
    :data:`nurbspost.gcode.curve_runs.BODY_RUN`'s lines (optional blanks, an optional ``N``
    word of digits, one or more words of K X Y Z R with a number, blanks, the line end),
    codes K X Y Z R N = 0..5 (:data:`nurbspost.gcode.curve_runs._CODE`); None where a body
    line has a number this reading does not take exactly."""
    got = _scan(np.frombuffer(data, dtype=np.uint8), _P10, _BODY_LETTERS, 5, -1)
    return got[:5] if got[5] else None
