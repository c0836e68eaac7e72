"""Ingest: walk folders, parse and compress captures in workers (or on Dask), write the store.

``pipeline`` walks, hashes (``hashing``), hands the files to a runner and writes the store;
``options`` says how a file becomes tracks, ``work`` is one file's work in a worker,
``workers`` the local runner (worker processes here) and ``distributed`` the Dask runner
(dask is imported only there).
"""

from __future__ import annotations

from mdb.ingest.hashing import file_hash
from mdb.ingest.options import IngestOptions, Recorder, Result, WorkItem
from mdb.ingest.pipeline import (
    Failure,
    IngestSummary,
    Runner,
    Skipped,
    TrackChoice,
    ingest,
    ingest_suffixes,
    options_of,
    scan,
    walk,
)
from mdb.ingest.work import process_file, read_targets, safe_process
from mdb.ingest.workers import run_local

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
