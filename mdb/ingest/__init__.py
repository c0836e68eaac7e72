"""Ingest: walk folders, parse and compress captures in workers (or on Dask), write the store.

``pipeline`` holds the options, the per-file processing and the local runner;
``distributed`` the Dask runner (dask is imported only there).
"""

from __future__ import annotations

from mdb.ingest.pipeline import (
    Failure,
    IngestOptions,
    IngestSummary,
    Recorder,
    Result,
    Runner,
    Skipped,
    TrackChoice,
    WorkItem,
    file_hash,
    ingest,
    ingest_suffixes,
    options_of,
    process_file,
    read_targets,
    run_local,
    safe_process,
    scan,
    walk,
)

__all__ = [
    "Failure",
    "IngestOptions",
    "IngestSummary",
    "Recorder",
    "Result",
    "Runner",
    "Skipped",
    "TrackChoice",
    "WorkItem",
    "file_hash",
    "ingest",
    "ingest_suffixes",
    "options_of",
    "process_file",
    "read_targets",
    "run_local",
    "safe_process",
    "scan",
    "walk",
]
