"""Composition items resolved against the store: ``clip``, ``clip:START-END``, ``like:CLIP``.

A capture ingested with both wrists is stored as two clips, ``X.R`` and ``X.L``. An item that
names such a capture (``X``, ``X.R``, ``X.L``, or a part of any of them) resolves to a piece
carrying both wrists: the one it names (the right for ``X``) and its partner.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.compose.core import compose_pieces
from mdb.compose.records import LEFT, RIGHT, Composition, Piece, Wrist
from mdb.errors import InvalidInputError, MdbError

if TYPE_CHECKING:
    from mdb.store import Store

#: The prefix of an item that stands for the nearest other clip.
LIKE = "like:"
#: How many matches a two-wrist ``like:`` looks through for another two-wrist capture.
LIKE_CANDIDATES = 20


def wrists(store: Store, name: str, names: set[str] | None = None) -> tuple[str, str | None, str]:
    """The clip a name stands for, its partner wrist if stored, and its side.

    ``X.R`` (``X.L``) is the right (left) wrist with partner ``X.L`` (``X.R``) when that is
    stored; a name that is no clip but ``X.R`` and ``X.L`` are stands for the pair, right
    first (``X`` with only one of them stands for that one); any other clip is a right wrist
    with no partner.

    Returns:
        ``(clip, partner or None, "R" or "L")``.

    Raises:
        UnknownClipError: no such clip (the message suggests close names).
    """
    known = set(store.names()) if names is None else names
    if name in known:
        stem, _, suffix = name.rpartition(".")
        if stem and suffix in (RIGHT, LEFT):
            partner = f"{stem}.{LEFT if suffix == RIGHT else RIGHT}"
            return name, partner if partner in known else None, suffix
        return name, None, RIGHT
    right, left = f"{name}.{RIGHT}", f"{name}.{LEFT}"
    if right in known:
        return right, left if left in known else None, RIGHT
    if left in known:
        return left, None, LEFT
    store.clip(name)  # raises UnknownClipError, suggesting close names
    raise AssertionError("unreachable")  # pragma: no cover


def _stem(clip: str) -> str:
    stem, _, suffix = clip.rpartition(".")
    return stem if stem and suffix in (RIGHT, LEFT) else clip


def resolve(store: Store, item: str, *, names: set[str] | None = None) -> Piece:
    """The target sequence(s) an item stands for.

    Args:
        store: the database.
        item: a clip name, a part ``clip:START-END`` (seconds), or ``like:ITEM``: the clip
            (or, for a part, the span of a clip) that the index finds nearest to ITEM; for a
            two-wrist ITEM, the nearest clip of the same wrist of another capture that has
            both wrists (else the nearest clip of another capture).
        names: the store's clip names, if already read.

    Returns:
        The piece, with ``partner`` set when the item names a two-wrist capture.

    Raises:
        UnknownClipError: no such clip (the message suggests close names).
        InvalidInputError: a part outside its clip or empty.
        MdbError: ``like:`` in a database with no other clip.
    """
    from mdb.query import parse_item, query

    known = set(store.names()) if names is None else names
    if not item.startswith(LIKE):
        name, start, end = parse_item(item)
        clip, partner, side = wrists(store, name, known)
        return _piece(store, item, clip, partner, side, start, end)
    inner = item[len(LIKE) :]
    name, start, end = parse_item(inner)
    clip, partner, side = wrists(store, name, known)
    found = query(store, clip + inner[len(name) :], k=LIKE_CANDIDATES if partner else 1).results
    if partner is not None:  # not the capture's own other wrist
        found = [m for m in found if _stem(m.name) != _stem(clip)]
    if not found:
        raise MdbError(f"{item}: no other clip in the database is like {inner!r}")
    best = found[0]
    if partner is not None:
        for m in found:
            _, other, other_side = wrists(store, m.name, known)
            if other is not None and other_side == side:
                best = m
                break
    b_clip, b_partner, b_side = wrists(store, best.name, known)
    if start is None:  # a whole clip is like a whole clip
        return _piece(store, item, b_clip, b_partner, b_side, None, None)
    return _piece(store, item, b_clip, b_partner, b_side, best.start, best.end)


def _targets(
    store: Store, item: str, clip: str, start: float | None, end: float | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A clip's targets, ``(K,)`` s and ``(K, 3)`` m, or those of its part."""
    from mdb.descriptors import excerpt

    times, coords = store.targets_of(clip)
    if start is not None and end is not None:
        try:
            times, coords = excerpt(times, coords, start, end)
        except InvalidInputError as exc:
            raise InvalidInputError(f"{item}: {exc} ({clip})") from None
    return times, coords[:, :3]


def _piece(
    store: Store,
    item: str,
    clip: str,
    partner: str | None,
    side: str,
    start: float | None,
    end: float | None,
) -> Piece:
    times, coords = _targets(store, item, clip, start, end)
    other = None
    if partner is not None:
        other = Wrist(partner, *_targets(store, item, partner, start, end))
    info = store.clip(clip)
    up = "y" if info.format.lower() == "bvh" else "z"
    return Piece(item, clip, times, coords, info.rate, up, side, other)


def compose_items(
    store: Store,
    items: Sequence[str],
    *,
    smooth: bool = True,
    rotate: bool = False,
    both: bool = True,
    up: str | None = None,
    rate: float | None = None,
) -> Composition:
    """Resolve ``items`` (see :func:`resolve`) and chain them (:func:`compose_pieces`).

    Args:
        store: the database.
        items: one or more items; the same clip may appear several times.
        smooth: blend the joins.
        rotate: turn each next piece about the vertical axis so the heading continues.
        both: compose both wrists when every item names a two-wrist capture.
        up: the vertical axis (default: ``"y"`` when the first clip is BVH, else ``"z"``).
        rate: the output rate, Hz (default: the highest of the clips').

    Raises:
        UnknownClipError: an item names no clip (the message suggests close names).
        InvalidInputError: a bad part, or no items.
    """
    if not items:
        raise InvalidInputError("nothing to compose: give at least one item")
    names = set(store.names())
    pieces = [resolve(store, item, names=names) for item in items]
    return compose_pieces(pieces, smooth=smooth, rotate=rotate, up=up, rate=rate, both=both)


#: The former name of :func:`compose_items`.
compose = compose_items
