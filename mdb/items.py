"""What a user names: a whole clip, a part of one, or the clip nearest to either.

The library takes these types: ``query(store, Part("tennis_serve", 3, 6))``,
``compose_items(store, ["131_01", Like("131_01"), Part("tennis_serve", 1, 5)])``; a plain
``str`` is always a whole clip's name, whatever characters it holds. The text forms users type
— ``NAME:START-END`` (seconds) for a part, ``like:ITEM`` for the nearest other clip — are parsed
by :func:`parse_item` only at the edges (the CLI and the web service) and written back by
:func:`item_text`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TypeAlias

from mdb.errors import InvalidInputError

#: The prefix of an item that stands for the nearest other clip.
LIKE = "like:"

_PART = re.compile(r"^(?P<name>.+):(?P<start>[0-9.]+)-(?P<end>[0-9.]+)$")


@dataclass(frozen=True)
class Part:
    """The span ``[start, end]`` seconds (on the clip's time line) of the clip ``name``."""

    name: str
    start: float
    end: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and math.isfinite(self.end)):
            raise InvalidInputError(f"{self.name}: a part needs finite times")
        if not self.end > self.start:
            raise InvalidInputError(f"{item_text(self)}: the part must end after it starts")


@dataclass(frozen=True)
class Like:
    """The clip (for a part: the span of a clip) nearest to ``of``, other than itself."""

    of: str | Part


#: A clip or a part of one, as retrieval takes them.
ClipRef: TypeAlias = str | Part
#: Anything a composition chains.
Item: TypeAlias = str | Part | Like


def clip_of(item: Item) -> str:
    """The stored clip an item refers to."""
    if isinstance(item, Like):
        return clip_of(item.of)
    return item.name if isinstance(item, Part) else item


def parse_clip(text: str) -> ClipRef:
    """``"clip"`` -> ``"clip"``; ``"clip:1.5-3"`` -> ``Part("clip", 1.5, 3.0)``.

    Raises:
        InvalidInputError: a part that ends before it starts.
    """
    m = _PART.match(text)
    if m is None:
        return text
    try:
        start, end = float(m["start"]), float(m["end"])
    except ValueError:  # "1.2.3": not a number, so not a part
        return text
    if not end > start:
        raise InvalidInputError(f"{text}: the part must end after it starts")
    return Part(m["name"], start, end)


def parse_item(text: str) -> Item:
    """:func:`parse_clip`, and ``"like:X"`` -> ``Like(parse_clip("X"))``."""
    if text.startswith(LIKE):
        return Like(parse_clip(text[len(LIKE) :]))
    return parse_clip(text)


def item_text(item: Item) -> str:
    """The text form of an item, as :func:`parse_item` reads it."""
    if isinstance(item, Like):
        return LIKE + item_text(item.of)
    if isinstance(item, Part):
        return f"{item.name}:{_seconds(item.start)}-{_seconds(item.end)}"
    return item


def _seconds(value: float) -> str:
    """A time as :func:`parse_clip` reads it: decimal, no exponent, no trailing zeros."""
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return text or "0"
