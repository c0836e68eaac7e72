"""The SQLite store (DDL in ``schemas/store.sql``): typed reads and writes, no algorithms."""

from __future__ import annotations

from mdb.store.db import (
    CaptureInfo,
    CatalogueRow,
    Clip,
    ClipData,
    Descriptor,
    DescriptorRow,
    Store,
    TrackRecord,
    catalogue,
    clips_named,
    has_clip,
    neighbour_names,
    open_read_only,
    open_store,
    ready_for_reading,
    sort_key,
)
from mdb.store.migrations import SCHEMA_VERSION
from mdb.store.names import Namer, assign_names, stem_key, wrist_names, wrist_side

__all__ = [
    "SCHEMA_VERSION",
    "CaptureInfo",
    "CatalogueRow",
    "Clip",
    "ClipData",
    "Descriptor",
    "DescriptorRow",
    "Namer",
    "Store",
    "TrackRecord",
    "assign_names",
    "catalogue",
    "clips_named",
    "has_clip",
    "neighbour_names",
    "open_read_only",
    "open_store",
    "ready_for_reading",
    "sort_key",
    "stem_key",
    "wrist_names",
    "wrist_side",
]
