"""The sensory-motor model's own error kind."""

from __future__ import annotations

from mdb.errors import MdbError


class SmmError(MdbError):
    """A model that lacks what the player needs, or a simulation or render that failed."""
