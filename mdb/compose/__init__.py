"""The composer: chain clips, parts of clips and their nearest neighbours into one target
sequence, continuous in position and velocity at the joins (docs/compose.md)."""

from __future__ import annotations

from mdb.compose.core import Composition, Join, Piece, compose_pieces, hermite
from mdb.compose.items import compose, resolve
from mdb.compose.metrics import FrameDerivatives, frame_derivatives, own_percentiles

__all__ = [
    "Composition",
    "FrameDerivatives",
    "Join",
    "Piece",
    "compose",
    "compose_pieces",
    "frame_derivatives",
    "hermite",
    "own_percentiles",
    "resolve",
]
