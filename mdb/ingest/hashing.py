"""Hashing an ingest's files: SHA-256 of each, in order, in a forked helper process for
large collections (it hashes while the ingest loads the compiled kernels, then beside the
workers) or in the ingest's own process."""

from __future__ import annotations

import hashlib
import os
import signal
import threading
from collections.abc import Generator
from pathlib import Path
from typing import TYPE_CHECKING

from mdb._children import die_with
from mdb.ingest.workers import leave_ctrl_c_to_the_ingest

if TYPE_CHECKING:
    from multiprocessing.connection import Connection


def file_hash(path: Path) -> tuple[str, int]:
    """SHA-256 hex digest and size in bytes of a file."""
    with path.open("rb") as f:
        # file_digest reads into one reused buffer: no new 1 MiB bytes object (and its page
        # faults) per chunk, about a third less CPU than read() in a loop
        h = hashlib.file_digest(f, "sha256")
        return h.hexdigest(), f.tell()


#: Files adding up to this many bytes are hashed in a helper process, forked before the
#: compiled kernels load: it hashes while this process loads them (about 0.45 s, with a core
#: idle), then beside the workers, and this process only reads the digests.
HELPER_HASH_BYTES = 64 * 2**20
_HASH_BATCH_BYTES = 8 * 2**20  # files per batch: up to this many bytes, at most 64 files
_HASH_BATCH_FILES = 64
HELPER_NAME = "mdb-hash-helper"  # its multiprocessing name


def _hash_batch(paths: list[str]) -> list[tuple[str, int] | OSError]:
    """:func:`file_hash` of each path, or the OSError that stopped it."""
    out: list[tuple[str, int] | OSError] = []
    for path in paths:
        try:
            out.append(file_hash(Path(path)))
        except OSError as exc:
            out.append(exc)
    return out


def may_fork_helper() -> bool:
    """Whether the hashing helper may be forked: the OS can fork, and no other thread runs
    here (a lock another thread holds at the fork would stay held in the helper; a caller's
    threads, e.g. a Dask client's). The helper only saves time: else files hash here."""
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def hashes(sized: list[tuple[int, Path]]) -> Generator[tuple[str, int] | OSError]:
    """:func:`file_hash` of each file of ``(size, path)``, in order, or the OSError that
    stopped it: in a helper process where they add up to :data:`HELPER_HASH_BYTES` and
    :func:`may_fork_helper` (else, where it cannot start, or from where it died, here).

    The helper is a bare forked process that sends each batch's digests down a pipe: it
    starts no thread here, so the workers forked later are forked from a process with no
    thread of mdb's besides the main one.
    """
    import multiprocessing

    paths = [str(p) for _, p in sized]
    if sum(n for n, _ in sized) < HELPER_HASH_BYTES or not may_fork_helper():
        yield from (r for p in paths for r in _hash_batch([p]))
        return
    batches: list[list[str]] = [[]]
    size = 0
    for n, p in sized:
        if batches[-1] and (size >= _HASH_BATCH_BYTES or len(batches[-1]) >= _HASH_BATCH_FILES):
            batches.append([])
            size = 0
        batches[-1].append(str(p))
        size += n
    ctx = multiprocessing.get_context("fork")
    digests, send = ctx.Pipe(duplex=False)
    helper = ctx.Process(
        target=_hash_in_helper, args=(batches, send, os.getpid()), name=HELPER_NAME, daemon=True
    )
    # Ctrl-C held back until the helper ignores it (it is the ingest's: it comes after)
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        helper.start()
        started = True
    except OSError:  # no process to be had (EAGAIN, ENOMEM): hashed here
        started = False
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    send.close()  # the helper's end: the pipe reads as ended once the helper has
    if not started:
        digests.close()
        yield from (r for p in paths for r in _hash_batch([p]))
        return
    try:
        for i in range(len(batches)):
            try:
                got: list[tuple[str, int] | OSError] = digests.recv()
            except (EOFError, OSError):  # the helper died (killed): the rest here
                yield from (r for rest in batches[i:] for r in _hash_batch(rest))
                return
            yield from got
    finally:  # done, or stopped early (an error, Ctrl-C): no helper is left hashing
        if helper.is_alive():
            helper.terminate()
        helper.join()
        digests.close()


def _hash_in_helper(batches: list[list[str]], send: Connection, parent: int) -> None:
    """The hashing helper: each batch's :func:`_hash_batch`, in order, down ``send``."""
    die_with(parent)
    leave_ctrl_c_to_the_ingest()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked at the fork
    for batch in batches:
        send.send(_hash_batch(batch))
