"""The composer: chain clips, parts of clips and their nearest neighbours into one target
sequence per wrist, continuous in position and velocity at the joins (docs/compose.md).

Entry points: :func:`compose_items` (items resolved against a store) and
:func:`compose_pieces` (target sequences without a store); the result's
:meth:`Composition.summary` is the ``mdb compose --json`` summary and
:meth:`Composition.path` a side's composed targets.
"""

from __future__ import annotations

from mdb.compose.blend import hermite
from mdb.compose.core import compose_pieces
from mdb.compose.items import compose, compose_items, resolve
from mdb.compose.metrics import FrameDerivatives, frame_derivatives, own_percentiles
from mdb.compose.records import Composition, Join, Piece, Side, Wrist

__all__ = [
    "Composition",
    "FrameDerivatives",
    "Join",
    "Piece",
    "Side",
    "Wrist",
    "compose",
    "compose_items",
    "compose_pieces",
    "frame_derivatives",
    "hermite",
    "own_percentiles",
    "resolve",
]
