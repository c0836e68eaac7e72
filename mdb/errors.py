"""The errors mdb raises. Every one is an :class:`MdbError`; the CLI turns them into one line."""

from __future__ import annotations


class MdbError(Exception):
    """Base class of every error mdb raises on purpose."""


class InvalidInputError(MdbError, ValueError):
    """An argument or an array that the library cannot work with (NaN, wrong shape, range)."""


class InfeasibleError(InvalidInputError):
    """A constraint that no solution satisfies, such as a band too short for the target count."""


class CaptureError(MdbError):
    """A capture file that cannot be read: the message names the file and the problem."""


class TrackError(MdbError):
    """A track that cannot be built from a capture (missing marker, too few valid frames)."""


class StoreError(MdbError):
    """A problem with the SQLite store (schema version, unknown clip, corrupt row)."""


class UnknownClipError(StoreError, KeyError):
    """A clip name that the store does not hold; the message suggests the closest names."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def one_line(exc: BaseException) -> str:
    """The first line of an exception's message (its type's name when it has none): what a
    user is shown of a failure."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
