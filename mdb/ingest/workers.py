"""The local runner: an ingest's files processed in worker processes forked from the
ingest's (or in it, for one file or one worker), and what every child of the ingest does
first (die with it, leave Ctrl-C to it)."""

from __future__ import annotations

import contextlib
import itertools
import logging
import os
import signal
import threading
from collections import deque
from collections.abc import Callable, Iterable, Sized
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from functools import partial

from mdb._children import die_with
from mdb.errors import MdbError
from mdb.ingest.options import IngestOptions, Recorder, Result, WorkItem
from mdb.ingest.work import safe_process
from mdb.retrieval.descriptors import DescriptorOptions

log = logging.getLogger(__name__)


def leave_ctrl_c_to_the_ingest() -> None:
    """Ctrl-C, sent to the whole process group, is the ingest's to handle (it stops the
    hashing helper through :func:`mdb.ingest.hashing.hashes`, and lets the workers end the
    files under way), not its children's: a KeyboardInterrupt in a worker lands anywhere (in
    numba's dispatcher, a library's finalizer, the pool's own loop) and prints its
    traceback, and a worker killed while it sends a result can hang the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(
    todo: Iterable[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions | Callable[[], DescriptorOptions],
    record: Recorder,
    *,
    most: int | None = None,
) -> None:
    """The default :class:`Runner`: ``options.workers`` processes here (None: one per core).

    With one worker, or one file, files are processed in this process. A run of several files
    takes the compiled kernels for every file (:func:`load_compiled`). ``todo`` may be an
    iterator that hashes as it goes (the ingest's, with ``most`` items at most): the pool's
    workers start once it has given two items, and results are recorded in order as they
    come, between the items taken (with one worker, after every item is taken); ``describe``
    may then be a function, called once there is something to do.
    """
    workers = options.workers or os.cpu_count() or 1
    items = iter(todo)
    head = list(itertools.islice(items, 2))
    if not head:
        return
    settings = describe() if callable(describe) else describe
    if len(head) > 1:
        load_compiled()
    if workers <= 1 or len(head) <= 1:
        for key, sha, size in [*head, *items]:
            record(key, safe_process(key, sha, size, options, settings))
    else:
        most = len(todo) if isinstance(todo, Sized) else most
        workers = min(workers, most) if most is not None else workers
        _run_pool(itertools.chain(head, items), options, settings, workers, record)


def _run_pool(
    todo: Iterable[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions,
    workers: int,
    record: Recorder,
) -> None:
    """Process ``todo`` in worker processes, writing results in input order as they come.

    Workers are forked from this process once it has loaded the compiled kernels (numba's
    start-up, ~0.45 s, is paid once instead of once per worker), where the OS can fork; files
    are handed out in input order (largest first, :func:`mdb.ingest.ingest`). A worker that dies
    (killed, out of memory) breaks its pool: the files handed out after go to a new pool, and
    those the broken one held are tried alone, once each. Stopped early (an error, Ctrl-C),
    the files not started are cancelled and the workers end those under way; a second
    Ctrl-C meanwhile kills the workers (a file that never ends no longer holds the ingest).
    """
    import multiprocessing

    fork = "fork" in multiprocessing.get_all_start_methods()
    if fork:
        _warm_up(options, describe)
    ctx = multiprocessing.get_context("fork" if fork else "spawn")
    retry: list[WorkItem] = []
    pool_of = partial(
        ProcessPoolExecutor, mp_context=ctx, initializer=_start_worker, initargs=(os.getpid(),)
    )
    pools = [pool_of(max_workers=workers)]  # the last one takes the new items
    submitted: deque[tuple[WorkItem, Future[Result]]] = deque()

    def record_first() -> None:
        item, future = submitted.popleft()
        try:
            record(item[0], future.result())
        except BrokenProcessPool:
            retry.append(item)

    prefetch = threading.Thread(target=_load_index_library, daemon=True)
    try:
        for item in todo:  # each handed out as soon as it is hashed
            try:
                future = pools[-1].submit(safe_process, *item, options, describe)
            except BrokenProcessPool:  # a worker died while files were still handed out
                pools[-1].shutdown()  # its threads end before the next pool forks
                pools.append(pool_of(max_workers=workers))
                future = pools[-1].submit(safe_process, *item, options, describe)
            submitted.append((item, future))
            while submitted and submitted[0][1].done():  # results in order, as they come
                record_first()
        prefetch.start()  # every file handed out: this process mostly waits from here
        while submitted:
            record_first()
    finally:
        try:
            for pool in pools:  # stopped early (an error, Ctrl-C): only the files under way end
                pool.shutdown(cancel_futures=True)
        except KeyboardInterrupt:  # a second Ctrl-C while they end: they are abandoned
            for pool in pools:
                _kill_workers(pool)
            raise
        if prefetch.is_alive():
            prefetch.join()  # before any fork below: no import under way in a child
    # A worker died (killed, out of memory): try each file it took down alone, once.
    for item in retry:
        with pool_of(max_workers=1) as pool:
            try:
                record(item[0], pool.submit(safe_process, *item, options, describe).result())
            except BrokenProcessPool:
                record(item[0], f"{item[0]}: the worker process died while reading it")


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    """SIGKILL to ``pool``'s worker processes (the executor's own record of them, CPython's
    ``_processes``): its manager thread then finds them dead and ends, so that this process
    can exit; their files under way are lost, none is stored half."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):  # already gone
            proc.kill()


def _load_index_library() -> None:
    """Import faiss (about 0.13 s) while the last results come in, for the index refresh
    that ends the ingest (it would else run with a core idle)."""
    with contextlib.suppress(ImportError):
        import faiss  # noqa: F401


#: how much lower the pool's workers run than the ingest process (``nice``): the process
#: that hashes files, hands them out and writes the store is the one every result waits on;
#: three processes on two cores gave it two thirds of a core
WORKER_NICENESS = 10


def _start_worker(parent: int) -> None:
    """A pool worker's initializer: killed with the ingest's process ``parent``
    (:func:`die_with`), Ctrl-C left to the ingest (:func:`leave_ctrl_c_to_the_ingest`), a
    lower priority (:data:`WORKER_NICENESS`), then the compiled kernels."""
    die_with(parent)
    leave_ctrl_c_to_the_ingest()
    if hasattr(os, "nice"):
        with contextlib.suppress(OSError):  # not permitted: the same priority then
            os.nice(WORKER_NICENESS)
    load_compiled()


def load_compiled() -> None:
    """Import the compiled kernels, so that from now on every input takes them.

    Small inputs take numpy paths (:mod:`mdb.dppla.small`, :mod:`mdb.capture.small`) only
    while these are not imported: a one-file ingest is spared numba's start-up (~1 s) for
    milliseconds of work. A run of several files, in any runner, takes the compiled paths for
    all its files, so that what it stores (the ``solver`` of each track, the last bits of its
    SSE, which of equally good targets) does not depend on the order of the files or on
    which worker had loaded what.
    """
    import mdb.capture._kernels  # noqa: F401
    import mdb.dppla._kernels  # noqa: F401


def _warm_up(options: IngestOptions, describe: DescriptorOptions) -> None:
    """Import the readers and run DPPLA and the descriptors once on a small synthetic path,
    so that forked workers inherit loaded kernels."""
    import numpy as np

    import mdb.capture  # noqa: F401  (the readers)
    from mdb.retrieval.descriptors import track_descriptors

    load_compiled()  # else this small path would take the numpy solver and load nothing

    t = np.linspace(0.0, 1.0, 64)
    path = np.column_stack([np.sin(6 * t), np.cos(5 * t), t])
    try:
        a = options.approximate(path)
        track_descriptors(t[a.indices], a.points, describe)
    except MdbError as exc:  # options this path cannot satisfy: the workers load on demand
        log.debug("warm-up skipped: %s", exc)
