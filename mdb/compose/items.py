"""Composition items resolved against the store: ``clip``, ``clip:START-END``, ``like:CLIP``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from mdb.compose.core import Composition, Piece, compose_pieces
from mdb.errors import MdbError

if TYPE_CHECKING:
    from mdb.store import Store

#: The prefix of an item that stands for the nearest other clip.
LIKE = "like:"


def resolve(store: Store, item: str) -> Piece:
    """The target sequence an item stands for.

    Args:
        store: the database.
        item: a clip name, a part ``clip:START-END`` (seconds), or ``like:ITEM``: the clip
            (or, for a part, the span of a clip) that the index finds nearest to ITEM.

    Raises:
        UnknownClipError: no such clip (the message suggests close names).
        InvalidInputError: a part outside its clip or empty.
        MdbError: ``like:`` in a database with no other clip.
    """
    from mdb.query import parse_item, query

    if not item.startswith(LIKE):
        name, start, end = parse_item(item)
        return _piece(store, item, name, start, end)
    inner = item[len(LIKE) :]
    found = query(store, inner, k=1).results
    if not found:
        raise MdbError(f"{item}: no other clip in the database is like {inner!r}")
    best = found[0]
    _, start, end = parse_item(inner)
    if start is None:  # a whole clip is like a whole clip
        return _piece(store, item, best.name, None, None)
    return _piece(store, item, best.name, best.start, best.end)


def _piece(store: Store, item: str, name: str, start: float | None, end: float | None) -> Piece:
    from mdb.descriptors import excerpt

    times, coords = store.targets_of(name)  # unknown names suggest close ones
    if start is not None and end is not None:
        times, coords = excerpt(times, coords, start, end)
    clip = store.clip(name)
    up = "y" if clip.format.lower() == "bvh" else "z"
    return Piece(item, name, times, coords[:, :3], clip.rate, up)


def compose(
    store: Store,
    items: list[str],
    *,
    smooth: bool = True,
    rotate: bool = False,
    up: str | None = None,
    rate: float | None = None,
) -> Composition:
    """Resolve ``items`` (see :func:`resolve`) and chain them (:func:`compose_pieces`).

    Args:
        store: the database.
        items: one or more items; the same clip may appear several times.
        smooth: blend the joins.
        rotate: turn each next piece about the vertical axis so the heading continues.
        up: the vertical axis (default: ``"y"`` when the first clip is BVH, else ``"z"``).
        rate: the output rate, Hz (default: the highest of the clips').
    """
    pieces = [resolve(store, item) for item in items]
    return compose_pieces(pieces, smooth=smooth, rotate=rotate, up=up, rate=rate)
