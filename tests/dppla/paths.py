"""Forcing one solver path of ``approximate``: the numpy one for small problems or numba's."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from unittest import mock

from mdb.dppla import solve

PATHS = ("small", "compiled")


@contextmanager
def forced(path: str) -> Iterator[None]:
    """Make ``approximate`` take the numpy path (``"small"``) or the compiled one
    (``"compiled"``), whatever the size and whether the compiled kernels are loaded."""
    if path == "small":
        with (
            mock.patch.object(solve, "SMALL_MAX_WORK", 10**12),
            mock.patch.object(solve, "_KERNELS", "mdb.dppla.not-a-module"),
        ):
            yield
    else:
        with mock.patch.object(solve, "SMALL_MAX_WORK", -1):
            yield
