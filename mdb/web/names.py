"""Clip names in URLs: keys (the name's bytes, percent-encoded) and names for display."""

from __future__ import annotations

import os
from urllib.parse import quote, unquote_to_bytes

from mdb.errors import InvalidInputError

#: Longest key accepted in a URL (a name of a few hundred bytes, each as ``%XX``).
MAX_KEY = 4096


def key_of(name: str) -> str:
    """The URL key of a clip name: its bytes (``os.fsencode``) percent-encoded, ``/`` too."""
    return quote(os.fsencode(name), safe="")


def name_of(key: bytes | str) -> str:
    """The clip name a key (raw, still percent-encoded) stands for.

    Raises:
        InvalidInputError: an empty or overlong key, or one holding a NUL byte.
    """
    raw = key.encode("latin-1") if isinstance(key, str) else key
    if not raw or len(raw) > MAX_KEY:
        raise InvalidInputError(f"a clip key must be 1 to {MAX_KEY} bytes")
    data = unquote_to_bytes(raw)
    if b"\x00" in data:
        raise InvalidInputError("a clip name cannot hold a NUL byte")
    return os.fsdecode(data)


def display(name: str) -> str:
    """A name for display: bytes that are not UTF-8 shown as backslash escapes (``\\xff``)."""
    return os.fsencode(name).decode("utf-8", "backslashreplace")
