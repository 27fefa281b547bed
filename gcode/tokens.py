"""Tokenizer: one line of G-code text -> words, comments and the lenient cases.

Two tokenizers share one token grammar: the fast one (:data:`_FAST_TOKEN`, ``findall`` of plain
strings, used by the interpreter's main loop for the common line shapes and by the lazy
``Block.words``) and the careful one (:func:`_careful_tokens`, every special case and the
precise error messages). Both run in linear time on any line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..core.errors import InputError
from .modal import _NAN, AXES

@dataclass(frozen=True, slots=True)
class Word:
    """One word: upper-case ``letter``, the number ``text`` as written, its ``value``.

    Flag words without a number (3-D printer style ``M84 X Y``) have ``text == ""`` and a NaN
    ``value``. ``Block.words`` of most blocks is built on first access from ``Block.text``.
    """

    letter: str
    text: str
    value: float




# One regex per line: a word (letter, optional blanks, number), a ( ) comment, a ; comment to
# the end of the line, or any other single non-blank character (an error, or a lenient case).
# Linear time on any line: no alternative can fail after scanning far. A '(' comment token
# runs to its ')' or, unclosed, to the end of the line (the ')' is optional), so a line of
# n '(' is one token, not n scans to the end of the line (which took 13.7 s at n = 80,000).
# An unclosed comment token is then treated as a stray '(' at its start.
_TOKEN = re.compile(
    r"([A-Za-z])\s*([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))?|\(([^)]*)(\))?|;(.*)|(\S)")
# the same without groups for the fast path: findall then returns plain strings
_FAST_TOKEN = re.compile(r"[A-Za-z]\s*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)|\([^)]*\)?|;.*|\S")
_lazy_findall = _FAST_TOKEN.findall
_LETTERS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz")

_AXIS, _G, _M, _PARAM = range(4)
_AXIS_INDEX = {c: i for i, c in enumerate(AXES)}


_new = object.__new__
_set_letter, _set_text, _set_value = Word.letter.__set__, Word.text.__set__, Word.value.__set__


def _word(letter: str, text: str, value: float) -> Word:
    """``Word(letter, text, value)`` without the frozen-dataclass ``__setattr__`` detour."""
    w = _new(Word)
    _set_letter(w, letter)
    _set_text(w, text)
    _set_value(w, value)
    return w


def _canon(letter: str, v: float) -> str:
    if v == int(v):
        return f"{letter}{int(v)}"
    return f"{letter}{v:g}"


_LETTER_INFO = {}
for _c in _LETTERS:
    _L = _c.upper()
    if _L == "G":
        _LETTER_INFO[_c] = (_L, _G, None, False)
    elif _L == "M":
        _LETTER_INFO[_c] = (_L, _M, None, False)
    elif _L in _AXIS_INDEX:
        _LETTER_INFO[_c] = (_L, _AXIS, _AXIS_INDEX[_L], _AXIS_INDEX[_L] < 3)
    else:
        _LETTER_INFO[_c] = (_L, _PARAM, _L, _L in "FN")


_G_CANON = {float(g): f"G{g}" for g in range(100)}
_G_CANON.update({v: f"G{v:g}" for v in (6.2, 90.1, 91.1, 92.1, 92.2, 92.3, 28.1, 30.1, 43.1,
                                         38.2, 38.3, 38.4, 38.5, 33.1, 5.1, 5.2, 59.1, 61.1)})


def _words_of(toks) -> tuple:
    """The Words of the fast tokenizer's token strings (comments skipped)."""
    out = []
    for tok in toks:
        info = _LETTER_INFO.get(tok[0])
        if info is not None and len(tok) > 1:
            num = tok[1:]
            if num[0] <= " ":
                num = num.lstrip()
            out.append(_word(info[0], num, float(num)))
    return tuple(out)


class _Tokens:
    """Result of the careful (slow) tokenizer."""

    __slots__ = ("words", "comments", "gcodes", "mcodes", "axes", "params", "simple",
                 "block_delete", "opaque", "lead", "tape", "language", "corner")

    def __init__(self):
        self.words = []
        self.comments = []
        self.gcodes = None
        self.mcodes = None
        self.axes = None
        self.params = None
        self.simple = False
        self.block_delete = False
        self.opaque = False
        self.lead = None          # letter of the first word other than N
        self.tape = False         # '%' or end-of-file mark: opaque, but no control flow
        self.language = None      # a controller-language line: :class:`LanguageLine`
        self.corner = False       # a Fanuc/Haas ``,R`` / ``,C`` corner word (:data:`CORNER_WORD`)


_EXTENDED = re.compile(r"\s*[A-Z_][A-Z0-9_]{3,}(?=[\s;]|$)")   # Klipper-style commands
# Sinumerik ``X=10``, ``F=1000``: an address, '=', a plain number is the word ``X10``
_ASSIGNED_NUMBER = re.compile(
    r"(?<![A-Za-z0-9_.])([A-Za-z])\s*=\s*([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))(?=[\s;(]|$)")
_STRING = re.compile(r'"[^"]*"?')
CORNER_WORD = re.compile(r",\s*([RCrc])\s*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)")
"""Fanuc/Haas direct corner words after a move: ``,R2.`` rounds the corner at the block's end
with a 2 mm arc, ``,C1.`` chamfers it: the control changes this block's end and the next
block's start, so neither is fitted (the line is kept as written). ``,A`` (the end point given
by an angle) is not followed: the line is read as a controller-language line (every axis
unanchored after it)."""
_HEIDENHAIN = re.compile(r"(?:[0-9]+\s+)?BEGIN\s+PGM\b")         # 0 BEGIN PGM NAME MM
_VARIABLE = re.compile(r"#\s*(?:[0-9]|<)")                        # X#101, Z#<depth>
_ASSIGNMENT = re.compile(r"#\s*(?:[0-9]+|<[^>]*>)\s*=")          # #101 = ..
_LANG_G = re.compile(r"(?<![A-Za-z0-9_.])[Gg]\s*([0-9]+(?:\.[0-9]+)?)(?![A-Za-z0-9_.])")
_LANG_F = re.compile(r"(?<![A-Za-z0-9_.])[Ff](?=\s*[=0-9.+\-#\[])")   # F1500, F=R1, F#1, F[..]
_LANG_G_VALUE = re.compile(r"(?<![A-Za-z0-9_.])[Gg](?=\s*[#\[])")        # G#1, G[#2]: any code
_LANG_KEYWORD = re.compile(r"\s*(?:[Nn]\s*[0-9]+\s*)?([A-Za-z_][A-Za-z0-9_]+)")


@dataclass(frozen=True, slots=True)
class LanguageLine:
    """What the reader keeps of a line in a controller's programming language (Sinumerik
    ``CYCLE832(..)``, ``T="EM6"``, ``MSG("..")``, ``R1=5``, ``X=R1``, ``G0 SUPA Z0``, ``IF ..
    GOTOF``, labels ``LBL1:``; Fanuc macro B / LinuxCNC ``#101=5``, ``G1 X#101 Y[#2*2]``): the
    line is passed through as written and the reader does not
    follow it (every axis unanchored after it, :mod:`.flow`). ``gcodes``: its plain G words
    (their modes are applied or left undecided), ``any_g``: whether it has a G word whose
    code is a parameter or expression (``G#1``: any mode may change), ``feed``: whether it
    sets the feed (``F1500``, ``F#1``, ``F[#1*2]``),
    ``keyword``: its first name (``MCALL`` switches modal cycle calls), ``rest``: whether
    anything follows the keyword."""

    gcodes: tuple
    feed: bool
    keyword: str | None
    rest: bool
    any_g: bool = False


def _language_start(s: str, m) -> bool:
    """Whether the letter of token ``m`` (a letter without a number) starts a
    controller-language construct: a name in capitals (``SOFT``, ``CYCLE832``, ``MSG``,
    ``IF``; CAM systems write Sinumerik code in capitals, and a lower-case run such as
    ``X1 abc`` stays an error), an assignment or a string (``T="EM6"``, ``X=R1``), a macro
    variable or expression as its value, signed or not (Fanuc/LinuxCNC ``X#101``, ``Z[#1+2]``,
    ``Z-#101``, ``X-[#1]``)."""
    nxt = s[m.start() + 1:m.start() + 2]
    if s[m.start()].isupper() and (nxt.isupper() or nxt == "_"):
        return True
    after = s[m.end():m.end() + 1]
    if after in ('=', '"', '['):
        return True
    j = m.end() + 1 if after in ("+", "-") else m.end()   # Z-#101, X+[#1*2]
    return s[j:j + 1] == "[" or _VARIABLE.match(s, j) is not None


def _language_line(s: str) -> LanguageLine:
    bare = _STRING.sub('""', s)
    i = bare.find(";")
    if i >= 0:
        bare = bare[:i]
    bare = re.sub(r"\([^)]*\)", lambda m: m.group(0) if "," in m.group(0) else "", bare)
    gcodes = tuple(_canon("G", float(g)) for g in _LANG_G.findall(bare))
    k = _LANG_KEYWORD.match(bare)
    keyword = k.group(1).upper() if k else None
    rest = bool(k and bare[k.end():].strip())
    return LanguageLine(gcodes, bool(_LANG_F.search(bare)), keyword, rest,
                        bool(_LANG_G_VALUE.search(bare)))
_MESSAGE_M = {"M117", "M118", "M23", "M28", "M32", "M928"}     # M codes taking free text


_EXCERPT = 40     # characters of a line quoted in an error message, at most


def _run_around(s: str, pos: int) -> str:
    """The blank-delimited run of ``s`` around ``pos``, cut to :data:`_EXCERPT` characters
    (centred on ``pos``, with ``...`` where cut) so that an error message stays one short line
    on a line of any length."""
    a = pos
    lo = max(0, pos - _EXCERPT)
    while a > lo and not s[a - 1].isspace():
        a -= 1
    b = pos
    hi = min(len(s), pos + _EXCERPT)
    while b < hi and not s[b].isspace():
        b += 1
    run = s[a:b]
    if len(run) > _EXCERPT:
        run = s[max(a, pos - _EXCERPT // 2):][:_EXCERPT]
        a = max(a, pos - _EXCERPT // 2)
        b = a + len(run)
    if a > 0 and not s[a - 1].isspace():
        run = "..." + run
    if b < len(s) and not s[b].isspace():
        run = run + "..."
    return run


_BLANKS_IN_NUMBER = re.compile(r"(?<=[+\-.0-9])[ \t]+(?=[.0-9])")
_COMMENT_PARTS = re.compile(r"(\([^)]*\)?|;.*)")


def _despaced(raw: str) -> str:
    """``raw`` with the blanks inside numbers removed outside comments (``Z - 0 . 5`` ->
    ``Z -0.5``): LinuxCNC and Fanuc ignore blanks anywhere in a word. Lines with a string are
    left as they are."""
    if '"' in raw:
        return raw
    parts = _COMMENT_PARTS.split(raw)
    parts[::2] = [_BLANKS_IN_NUMBER.sub("", p) for p in parts[::2]]
    return "".join(parts)


def _careful_tokens(raw: str, line_no: int, filename: str, lenient: bool = False) -> _Tokens:
    """Tokenize one line with all special cases and precise error messages.

    ``lenient`` (after program end): any problem makes the block opaque instead of an error.
    A line that fails only because of blanks inside a number (``G1 Z - 0 . 5``) is read
    without them (:func:`_despaced`); every other line is read as written.
    """
    try:
        return _careful_once(raw, line_no, filename, lenient)
    except InputError as exc:
        spaced = _despaced(raw)
        if spaced == raw:
            raise
        error = exc
    try:
        return _careful_once(spaced, line_no, filename, lenient)
    except InputError:
        raise error from None


def _careful_once(raw: str, line_no: int, filename: str, lenient: bool) -> _Tokens:
    out = _Tokens()
    s = raw
    if line_no == 1 and s.startswith("\ufeff"):
        s = s[1:]
    st = s.lstrip()
    if not st.strip("\x1a"):                 # DOS end-of-file marker ^Z
        out.opaque = out.tape = True
        return out
    if st.startswith("$"):                   # grbl system command: $H homes, $J=.. jogs
        out.opaque = True
        return out
    if st.startswith("%"):
        rest = st[1:].strip()
        if rest:
            out.comments.append(rest)
        out.opaque = out.tape = True
        return out
    if st.startswith("/"):
        out.block_delete = True
        st = st[1:]
        if st[:1].isdigit():          # Fanuc block delete levels /1../9
            st = st[1:]
        s = st
    if not lenient and _HEIDENHAIN.match(st):
        raise InputError(filename, line_no, "a Heidenhain plain-text (conversational) program "
                                            "is not G-code: not supported")
    if st[:1] == ":" and st[1:2].isdigit():
        s = "O" + st[1:]              # ISO code's program number :1000 is O1000
    if "=" in s:
        s = _ASSIGNED_NUMBER.sub(r"\1\2", s)
    if _EXTENDED.match(s) and not _TOKEN.match(s.lstrip()).group(2):
        out.opaque = True
        out.language = _language_line(s)
        i = s.find(";")
        if i >= 0:
            if s[i + 1:].strip():  # a bare ';' (Fanuc end-of-block mark) is no comment
                out.comments.append(s[i + 1:].strip())
        return out

    first = None          # canonical first G/M/O code word (after N)
    seen_axes = {}
    params = {}
    gcodes = []
    mcodes = []

    def fail(msg):
        if lenient:
            raise _Opaque
        raise InputError(filename, line_no, msg)

    skip_to = -1
    try:
        for m in _TOKEN.finditer(s):
            if m.start() < skip_to:
                continue                        # the R/C word of a corner (CORNER_WORD)
            letter, num, paren, close, semi, stray = m.groups()
            if paren is not None and close is None:
                paren, stray = None, "("       # unclosed comment: a stray '(' at its start
            if letter:
                L = letter.upper()
                if num:
                    v = float(num)
                    if not math.isfinite(v):
                        fail(f"number out of range in {_run_around(s, m.start())!r}")
                    w = Word(L, num, v)
                if first is None and L != "N":
                    if not num and L != "O" and _language_start(s, m):
                        raise _Language         # the line starts with a name: MSG(..), IF ..
                    first = "O" if L == "O" else (_canon(L, v) if num else L)
                    out.lead = L
                if not num:
                    if L == "O" or first == "O":
                        out.opaque = True       # o100 sub, o<name> call: control flow
                        break
                    if first is not None and (first[0] == "M" or first in ("G28", "G29")):
                        w = Word(L, "", _NAN)
                        v = _NAN
                    elif _language_start(s, m):
                        raise _Language
                    else:
                        fail(f"{L} word without a number in {_run_around(s, m.start())!r}")
                out.words.append(w)
                if L == "G":
                    if not num:
                        fail("G without a number")
                    gcodes.append(_canon("G", v))
                elif L == "M":
                    if not num:
                        fail("M without a number")
                    code = _canon("M", v)
                    mcodes.append(code)
                    if code in _MESSAGE_M and first == code:
                        rest = s[m.end():]
                        i = rest.find(";")
                        msg = rest if i < 0 else rest[:i]
                        if msg.strip():
                            out.comments.append(msg.strip())
                        if i >= 0:
                            out.comments.append(rest[i + 1:].strip())
                        break
                elif L in _AXIS_INDEX:
                    idx = _AXIS_INDEX[L]
                    if not num and first is not None and first[0] == "M":
                        continue            # M84 X Y: flag, not a coordinate
                    if idx in seen_axes:
                        if first is not None and first[0] == "M":
                            continue
                        fail(f"repeated {L} word")
                    seen_axes[idx] = v
                else:
                    if L in params:
                        if first is not None and first[0] in "MO":
                            continue
                        fail(f"repeated {L} word")
                    params[L] = v
            elif stray:
                if first is not None and first[0] in "MO":
                    # printer strings / control-flow keywords: rest of the line is opaque
                    rest = s[m.start():]
                    i = rest.find(";")
                    if i >= 0:
                        out.comments.append(rest[i + 1:].strip())
                    if first == "O":
                        out.opaque = True
                    break
                c = stray
                if c == ",":
                    corner = CORNER_WORD.match(s, m.start())
                    if corner is None:
                        if s[m.start() + 1:].lstrip()[:1] in ("A", "a"):
                            raise _Language             # ,A45.: the end point by an angle
                    elif not out.corner:
                        out.corner = True
                        skip_to = corner.end()
                        continue
                if c in '="':
                    raise _Language                 # R1=5, a string
                if c == "#" and _ASSIGNMENT.match(s, m.start()):
                    raise _Language                 # #100=5, #<depth> = 2 (macro variables)
                if c in "#[]":
                    fail(f"unexpected {c!r} (no variable assignment or axis value) in "
                         f"{_run_around(s, m.start())!r}")
                if c == "(":
                    fail("unclosed comment '('")
                if c == ")":
                    fail("')' without '('")
                if c in "0123456789.+-":
                    fail(f"malformed number in {_run_around(s, m.start())!r}")
                fail(f"unexpected character {c!r} in {_run_around(s, m.start())!r}")
            elif paren is not None or semi.strip():  # a bare ';' (Fanuc end of block): none
                out.comments.append((paren if paren is not None else semi).strip())
    except _Opaque:
        out = _Tokens()
        out.opaque = True
        return out
    except _Language:
        block_delete = out.block_delete
        out = _Tokens()
        out.opaque = True
        out.block_delete = block_delete
        out.language = _language_line(s)
        return out
    if out.opaque:
        gcodes, mcodes, seen_axes, params = [], [], {}, {}
    else:
        out.simple = all((w.letter in "XYZFN" and w.text) or (w.letter == "G" and w.value == 1)
                         for w in out.words)
    out.gcodes = gcodes or None
    out.mcodes = mcodes or None
    out.axes = seen_axes or None
    out.params = params or None
    return out


class _Opaque(Exception):
    pass


class _Language(Exception):
    """A controller-language construct: the line is kept whole (:class:`LanguageLine`)."""

