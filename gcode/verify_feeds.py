"""The feed of each move as ``verify`` compares it (:func:`nurbspost.gcode.verify.summarize` gives
it to the sampled path, :mod:`nurbspost.core.sweep_feeds` compares the two programs'), and the
reader's open modes that leave it unknown."""

from __future__ import annotations

_CURVES = frozenset(("G6.2", "G5", "G5.2", "BSPLINE"))   # gcode.verify.CURVE_MOTIONS

_NAN = float("nan")


_FEED_MODES = frozenset({"feed", "motion", "feed_mode", "units"})


def _open(undecided) -> bool:
    """Whether the reader's open modes leave a move's feed unknown (:mod:`.flow`)."""
    return not _FEED_MODES.isdisjoint(undecided)


def _stated(b, undecided, stated) -> bool:
    """Whether the feed is known again while the reader leaves it open: a block with a
    numeric F word (``f_word``) states it where only the feed is open, or where the block is
    a curve's (its own motion word, as a fitted program writes it: ``G06.2 .. F500.``); a block
    that does not move and has an F (an ``F#1`` the reader cannot evaluate) makes it unknown
    again."""
    if not _open(undecided):
        return False
    if b.f_word is not None and (undecided <= _ONLY_FEED or b.motion in _CURVES):
        return True
    if b.motion is None and ("F" in b.text or "f" in b.text):
        return False
    return stated


_ONLY_FEED = frozenset({"feed"})


def _feed_of(state, element) -> float:
    """The feed of a move in ``state`` as verify compares it (:attr:`SampledPath.feed`):
    mm/min under G94; under G93 (inverse time) the speed it implies along the element,
    ``F * length`` mm/min; ``-F`` (mm/rev) under G95; nan where the feed is unknown."""
    f = state.feed
    if f is None:
        return _NAN
    mode = state.feed_mode
    if mode == "G94":
        return float(f)
    if mode == "G95":
        return -float(f)
    if mode == "G93" and element is not None:
        return float(f) * float(element.length())
    return _NAN
