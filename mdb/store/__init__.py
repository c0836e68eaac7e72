"""The SQLite store (DDL in ``schemas/store.sql``): typed reads and writes, no algorithms."""

from __future__ import annotations

from mdb.store.db import (
    CaptureInfo,
    Clip,
    ClipData,
    DescriptorRow,
    Store,
    TrackRecord,
    open_store,
)
from mdb.store.migrations import SCHEMA_VERSION
from mdb.store.names import assign_names

__all__ = [
    "SCHEMA_VERSION",
    "CaptureInfo",
    "Clip",
    "ClipData",
    "DescriptorRow",
    "Store",
    "TrackRecord",
    "assign_names",
    "open_store",
]
