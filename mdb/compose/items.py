"""Composition items resolved against the store: clips, parts and neighbours (``mdb.items``).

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
from mdb.compose.cuts import CUT_SPAN
from mdb.compose.records import LEFT, Composition, Piece, Wrist
from mdb.errors import InvalidInputError, MdbError
from mdb.items import Item, Like, Part, clip_of, item_text
from mdb.store import wrist_names, wrist_side

if TYPE_CHECKING:
    from mdb.store import Store

#: How many matches a two-wrist ``like:`` looks through for another two-wrist capture.
LIKE_CANDIDATES = 20


def wrists(store: Store, name: str, names: set[str] | None = None) -> tuple[str, str | None, str]:
    """The clip a name stands for, its partner wrist if stored, and its side.

    ``X.R`` (``X.L``) is the right (left) wrist with partner ``X.L`` (``X.R``) when that is
    stored (:func:`mdb.store.wrist_side`); a name that is no clip but ``X.R`` and ``X.L`` are
    stands for the pair, right first (``X`` with only one of them stands for that one); any
    other clip is a right wrist with no partner.

    Returns:
        ``(clip, partner or None, "R" or "L")``.

    Raises:
        UnknownClipError: no such clip (the message suggests close names).
    """
    known = set(store.names()) if names is None else names
    if name in known:
        side, partner = wrist_side(name)
        return name, partner if partner in known else None, side
    right, left = wrist_names(name)
    if right in known:
        return right, left if left in known else None, wrist_side(right)[0]
    if left in known:
        return left, None, LEFT
    store.clip(name)  # raises UnknownClipError, suggesting close names
    raise AssertionError("unreachable")  # pragma: no cover


def _stem(clip: str) -> str:
    _, partner = wrist_side(clip)
    return clip if partner is None else clip[:-2]


def _span(ref: str | Part) -> tuple[float | None, float | None]:
    return (ref.start, ref.end) if isinstance(ref, Part) else (None, None)


def resolve(store: Store, item: Item, *, names: set[str] | None = None) -> Piece:
    """The target sequence(s) an item stands for.

    Args:
        store: the database.
        item: a clip name, a :class:`~mdb.items.Part` of a clip (seconds), or a
            :class:`~mdb.items.Like`: the clip (or, for a part, the span of a clip) that the
            index finds nearest to its item; for a two-wrist item, the nearest clip of the same
            wrist of another capture that has both wrists (else the nearest clip of another
            capture).
        names: the store's clip names, if already read.

    Returns:
        The piece, with ``partner`` set when the item names a two-wrist capture.

    Raises:
        UnknownClipError: no such clip (the message suggests close names).
        InvalidInputError: a part outside its clip or empty.
        MdbError: a neighbour in a database with no other clip.
    """
    from mdb.retrieval.query import query

    known = set(store.names()) if names is None else names
    label = item_text(item)
    if not isinstance(item, Like):
        clip, partner, side = wrists(store, clip_of(item), known)
        return _piece(store, label, clip, partner, side, *_span(item))
    inner = item.of
    clip, partner, side = wrists(store, clip_of(inner), known)
    asked = Part(clip, inner.start, inner.end) if isinstance(inner, Part) else clip
    found = query(store, asked, k=LIKE_CANDIDATES if partner else 1).results
    if partner is not None:  # not the capture's own other wrist
        found = [m for m in found if _stem(m.name) != _stem(clip)]
    if not found:
        raise MdbError(f"{label}: no other clip in the database is like {item_text(inner)!r}")
    best = found[0]
    if partner is not None:
        for m in found:
            _, other, other_side = wrists(store, m.name, known)
            if other is not None and other_side == side:
                best = m
                break
    b_clip, b_partner, b_side = wrists(store, best.name, known)
    if not isinstance(inner, Part):  # a whole clip is like a whole clip
        return _piece(store, label, b_clip, b_partner, b_side, None, None)
    return _piece(store, label, b_clip, b_partner, b_side, best.start, best.end)


def _targets(
    store: Store, item: str, clip: str, start: float | None, end: float | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A clip's targets, ``(K,)`` s and ``(K, 3)`` m, or those of its part."""
    from mdb.targets import excerpt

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
    return Piece(item, clip, times, coords, info.rate, info.vertical, side, other, info.frame)


def compose_items(
    store: Store,
    items: Sequence[Item],
    *,
    smooth: bool = True,
    rotate: bool = False,
    both: bool = True,
    up: str | None = None,
    rate: float | None = None,
    cut: float = CUT_SPAN,
) -> Composition:
    """Resolve ``items`` (see :func:`resolve`) and chain them (:func:`compose_pieces`).

    Args:
        store: the database.
        items: one or more items (clip names, parts, neighbours); the same clip may appear
            several times.
        smooth: blend the joins.
        rotate: turn each next piece about the vertical axis so the heading continues.
        both: compose both wrists when every item names a two-wrist capture.
        up: the vertical axis (default: the first clip's, as stored with it).
        rate: the output rate, Hz (default: the highest of the clips').
        cut: body-frame pieces: the most seconds each join may trim from each piece's end to
            join at closer arm postures (:mod:`mdb.compose.cuts`); 0 keeps them whole.

    Raises:
        UnknownClipError: an item names no clip (the message suggests close names).
        InvalidInputError: a bad part, or no items.
    """
    if not items:
        raise InvalidInputError("nothing to compose: give at least one item")
    names = set(store.names())
    pieces = [resolve(store, item, names=names) for item in items]
    return compose_pieces(
        pieces, smooth=smooth, rotate=rotate, up=up, rate=rate, both=both, cut=cut
    )


#: The former name of :func:`compose_items`.
compose = compose_items
