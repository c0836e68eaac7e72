"""Validation of request parameters: every bad value is a one-line 400 naming it."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from urllib.parse import parse_qsl

from mdb.errors import InvalidInputError, MdbError


class BadParameter(InvalidInputError):
    """A query parameter that is missing, malformed or out of range (HTTP 400)."""


class RenderTooLong(MdbError):
    """A render longer than the service's bound (HTTP 413)."""


class Busy(MdbError):
    """Too many renders at once (HTTP 503); the client may retry."""


#: Longest query string read (bytes); longer ones are refused.
MAX_QUERY = 16384


def parse_query(raw: bytes) -> list[tuple[str, str]]:
    """The query string's pairs, values decoded as file names are (``os.fsdecode``: bytes
    that are not UTF-8 survive as surrogate escapes), blank values kept."""
    if len(raw) > MAX_QUERY:
        raise BadParameter(f"the query string is longer than {MAX_QUERY} bytes")
    text = raw.decode("utf-8", "surrogateescape")
    return parse_qsl(text, keep_blank_values=True, encoding="utf-8", errors="surrogateescape")


class Params:
    """Typed, bounded access to a request's query parameters."""

    def __init__(self, pairs: Sequence[tuple[str, str]]) -> None:
        self.pairs = list(pairs)

    def all(self, key: str) -> list[str]:
        return [v for k, v in self.pairs if k == key]

    def text(self, key: str, *, max_length: int = 1024) -> str | None:
        """The last value of ``key`` (None when absent or blank)."""
        values = self.all(key)
        if not values or values[-1] == "":
            return None
        value = values[-1]
        if len(value) > max_length:
            raise BadParameter(f"{key} is longer than {max_length} characters")
        if "\x00" in value:
            raise BadParameter(f"{key} holds a NUL character")
        return value

    def integer(self, key: str, *, default: int, low: int, high: int) -> int:
        """An integer in ``[low, high]``."""
        value = self.text(key, max_length=32)
        if value is None:
            return default
        try:
            number = int(value, 10)
        except ValueError:
            raise BadParameter(f"{key} must be an integer, not {_shown(value)}") from None
        if not low <= number <= high:
            raise BadParameter(f"{key} must be in {low}..{high}, not {number}")
        return number

    def number(self, key: str, *, low: float = -math.inf, high: float = math.inf) -> float | None:
        """A finite number in ``[low, high]``, or None when absent."""
        value = self.text(key, max_length=64)
        if value is None:
            return None
        try:
            number = float(value)
        except ValueError:
            raise BadParameter(f"{key} must be a number, not {_shown(value)}") from None
        if not math.isfinite(number):
            raise BadParameter(f"{key} must be a finite number, not {_shown(value)}")
        if not low <= number <= high:
            raise BadParameter(f"{key} must be in [{low:g}, {high:g}], not {number:g}")
        return number

    def required_number(self, key: str, *, low: float = -math.inf) -> float:
        number = self.number(key, low=low)
        if number is None:
            raise BadParameter(f"{key} is required")
        return number

    def choice(self, key: str, choices: Sequence[str]) -> str | None:
        value = self.text(key, max_length=32)
        if value is not None and value not in choices:
            raise BadParameter(f"{key} must be one of {', '.join(choices)}, not {_shown(value)}")
        return value


def _shown(value: str) -> str:
    """A value quoted for an error message, shortened, bytes escaped."""
    text = os.fsencode(value).decode("utf-8", "backslashreplace")
    return repr(text if len(text) <= 40 else text[:40] + "...")
