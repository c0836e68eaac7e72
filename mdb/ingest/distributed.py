"""Scale-out ingest: parse and compress on a Dask cluster, write SQLite here.

:class:`DaskRunner` is an :class:`mdb.ingest.Runner`: it sends the files of an ingest to
Dask workers in batches (one task per batch, which returns the per-file results) and hands
each result back to the ingest, which alone writes the store, one transaction per capture,
in input order. Workers read the files from a shared file system, or, with ``ship=True``,
get their bytes from the client.

``dask[distributed]`` is an optional extra (``pip install 'mdb[dask]'``), imported only
when :func:`connect` is called.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import tempfile
import uuid
from collections import deque
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mdb.errors import InvalidInputError, MdbError, one_line
from mdb.ingest.options import IngestOptions, Recorder, Result, WorkItem
from mdb.ingest.work import safe_process
from mdb.ingest.workers import load_compiled
from mdb.retrieval.descriptors import DescriptorOptions

if TYPE_CHECKING:
    from distributed import Client, Future

log = logging.getLogger(__name__)

#: the error when the extra is missing, as the CLI shows it
MISSING = "--scheduler needs dask: pip install 'mdb[dask]'"
#: with ``ship``, a batch closes before its files' bytes pass this (unless it has only one)
SHIP_BATCH_BYTES = 64 << 20
#: the scheduler of ``connect("local")``: a worker's death fails its task at once (the
#: runner retries it once), and only the task it runs is on it, so only that task is blamed
LOCAL_SCHEDULER = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.scheduler.worker-saturation": 1.0,
}


class DistributedError(MdbError):
    """Dask is missing, or the scheduler or its workers cannot be used."""


@dataclass(frozen=True)
class CrashHook:
    """For tests only: kill the worker process that reaches ``path`` in a batch.

    The worker calls ``os._exit(1)`` just before processing ``path``, the first ``times``
    times any worker gets there; attempts are counted in the file ``counter``, which every
    worker must see (a LocalCluster's workers share this machine's disk). Nothing in mdb
    builds one: a test constructs it and passes it to :class:`DaskRunner`.

    Attributes:
        path: the file (as in the work items) whose batch dies.
        times: how many attempts die.
        counter: a file that counts attempts, one byte each.
    """

    path: str
    times: int
    counter: str

    def fire(self, path: str) -> None:
        """Kill this process if ``path`` is the one and it has not died ``times`` yet."""
        if path != self.path:
            return
        with open(self.counter, "ab") as f:
            attempts = f.tell()
            f.write(b"x")
        if attempts < self.times:
            os._exit(1)


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise DistributedError(MISSING) from None
    return distributed


def _mdb_version() -> str:
    import mdb

    return mdb.__version__


@contextmanager
def connect(
    scheduler: str, *, workers: int | None = None, timeout: float = 30.0
) -> Iterator[Client]:
    """A Dask client for ``scheduler``, closed (with its LocalCluster, if any) on exit.

    Args:
        scheduler: a scheduler address (``tcp://host:8786``), or ``"local"`` to start a
            LocalCluster of worker processes on this machine, one thread each, whose
            scheduler fails a task at the first death of its worker (see
            ``LOCAL_SCHEDULER``; :class:`DaskRunner` retries it once).
        workers: worker processes of the LocalCluster (default 2); only with ``"local"``.
        timeout: seconds to wait for the scheduler, and for its first worker.

    Raises:
        DistributedError: dask is not installed, the scheduler cannot be reached, no worker
            joined it within ``timeout``, or a worker runs another version of mdb (or none).
        InvalidInputError: ``workers`` with a remote scheduler.
    """
    distributed = _import_distributed()
    import dask

    with ExitStack() as stack:  # closes the client, then the LocalCluster
        if scheduler == "local":
            with dask.config.set(LOCAL_SCHEDULER):
                cluster = distributed.LocalCluster(
                    n_workers=workers or 2,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
            stack.enter_context(cluster)
            client = stack.enter_context(distributed.Client(cluster))
        else:
            if workers is not None:
                raise InvalidInputError(
                    "workers applies to a LocalCluster only; a remote cluster has the workers "
                    "started with 'dask worker'"
                )
            try:
                client = distributed.Client(scheduler, timeout=timeout)
            except (OSError, ValueError) as exc:
                raise DistributedError(
                    f"cannot reach the Dask scheduler at {scheduler}: {one_line(exc)}"
                ) from None
            stack.enter_context(client)
        _check_workers(client, scheduler, timeout)
        yield client


def _check_workers(client: Client, scheduler: str, timeout: float) -> None:
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        raise DistributedError(
            f"no Dask worker joined the scheduler at {scheduler} within {timeout:g} s"
        ) from None
    ours = _mdb_version()
    try:
        versions: dict[str, str] = client.run(_mdb_version)
    except Exception as exc:  # a worker without mdb cannot unpickle the function
        raise DistributedError(
            f"the Dask workers at {scheduler} cannot run mdb ({one_line(exc)}); install "
            f"mdb[dask]=={ours} on every worker"
        ) from None
    other = sorted(f"{w} has {v}" for w, v in versions.items() if v != ours)
    if other:
        raise DistributedError(
            f"the Dask workers must run mdb {ours}, as this client does: {', '.join(other)}"
        )


@dataclass
class DaskRunner:
    """An :class:`mdb.ingest.Runner` that processes files on a Dask cluster, in batches.

    Pass one to ``mdb.ingest.ingest(..., runner=DaskRunner(client))``. A batch task returns
    its files' results. A batch whose worker died (``KilledWorker``: the scheduler has rerun it
    ``distributed.scheduler.allowed-failures`` times, none on ``connect("local")``) is
    submitted once more, then each of its files is reported failed; other batches are not
    affected, and nothing of a lost batch reaches the store. At most two batches per worker
    thread are in flight, so shipped bytes do not pile up in memory.

    Attributes:
        client: a connected client, from :func:`connect`.
        batch: files per task at most (fewer when there are few files: every worker thread
            gets work).
        ship: send each file's bytes from here, for workers that cannot see this disk.
        crash_hook: for tests only, see :class:`CrashHook`.
    """

    client: Client
    batch: int = 20
    ship: bool = False
    crash_hook: CrashHook | None = None

    def __call__(
        self,
        todo: list[WorkItem],
        options: IngestOptions,
        describe: DescriptorOptions,
        record: Recorder,
    ) -> None:
        """Process ``todo`` on the cluster; ``record`` each result here, in input order."""
        if self.batch < 1:
            raise InvalidInputError(f"batch must be at least 1, not {self.batch}")
        threads = max(1, sum(self.client.nthreads().values()))
        batches = iter(self._batches(todo, threads))
        pending: deque[tuple[list[WorkItem], Future]] = deque()

        def submit_next() -> None:
            items = next(batches, None)
            if items is not None:
                pending.append((items, self._submit(items, options, describe)))

        for _ in range(2 * threads):
            submit_next()
        while pending:
            items, future = pending.popleft()
            results = self._results(items, future, options, describe)
            submit_next()  # keep the workers busy while this batch is written
            for (key, _, _), result in zip(items, results, strict=True):
                record(key, result)

    def _batches(self, todo: list[WorkItem], threads: int) -> list[list[WorkItem]]:
        size = max(1, min(self.batch, math.ceil(len(todo) / threads)))
        out: list[list[WorkItem]] = []
        nbytes = 0
        for item in todo:
            full = out and (
                len(out[-1]) >= size or (self.ship and nbytes + item[2] > SHIP_BATCH_BYTES)
            )
            if not out or full:
                out.append([])
                nbytes = 0
            out[-1].append(item)
            nbytes += item[2]
        return out

    def _submit(
        self, items: list[WorkItem], options: IngestOptions, describe: DescriptorOptions
    ) -> Future:
        import dask

        blobs: list[bytes | str] | None = None
        if self.ship:
            blobs = []
            for key, _, _ in items:
                try:
                    blobs.append(Path(key).read_bytes())
                except OSError as exc:
                    blobs.append(f"{key}: cannot read ({exc.strerror})")
        # shipped bytes make big tasks on purpose; batches are capped by SHIP_BATCH_BYTES
        with dask.config.set({"distributed.admin.large-graph-warning-threshold": "2GB"}):
            return self.client.submit(
                process_batch,
                items,
                options,
                describe,
                blobs,
                self.crash_hook,
                key=f"mdb-batch-{uuid.uuid4().hex}",
                pure=False,
                retries=1,  # an exception in the task (a full temporary disk): once more
            )

    def _results(
        self,
        items: list[WorkItem],
        future: Future,
        options: IngestOptions,
        describe: DescriptorOptions,
    ) -> list[Result]:
        """The batch's results; a batch whose worker died is submitted once more."""
        distributed = _import_distributed()
        deaths = 0
        for attempt in (1, 2):
            try:
                results: list[Result] = future.result()
                return results
            except distributed.KilledWorker as exc:
                # the scheduler has already rerun it allowed_failures times on other workers
                deaths += _allowed_failures(exc) + 1
            except Exception as exc:  # the batch task itself failed, after its retry
                return [
                    f"{k}: the Dask task of its batch failed: {one_line(exc)}" for k, _, _ in items
                ]
            finally:
                future.release()
            if attempt == 1:
                log.warning("a Dask worker died on a batch of %d files: retrying", len(items))
                future = self._submit(items, options, describe)
        return [
            f"{k}: the worker died while processing its batch ({_times(deaths)})"
            for k, _, _ in items
        ]


def _allowed_failures(exc: BaseException) -> int:
    value = getattr(exc, "allowed_failures", None)
    if value is None and len(exc.args) >= 3:
        value = exc.args[2]
    return int(value) if isinstance(value, int) else 0


def _times(n: int) -> str:
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def process_batch(
    items: list[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions,
    blobs: list[bytes | str] | None = None,
    crash_hook: CrashHook | None = None,
) -> list[Result]:
    """Process a batch of files on a worker: the task that :class:`DaskRunner` submits.

    Args:
        items: the files, as the client names them.
        options: as for the ingest.
        describe: the store's descriptor options.
        blobs: None to read each file at its path (a shared file system); or each file's
            bytes, which are written to a temporary file of the same name and processed
            there (a string instead: the client's one-line error for a file it could not
            read). Results and errors then name the client's path, not the temporary file.
        crash_hook: for tests only, see :class:`CrashHook`.

    Returns:
        One result per item, in order: ``(CaptureInfo, [TrackRecord])`` or a one-line error.
    """
    load_compiled()  # as a local run of several files: the same stored results
    if blobs is None:
        out: list[Result] = []
        for key, sha, size in items:
            if crash_hook is not None:
                crash_hook.fire(key)
            out.append(safe_process(key, sha, size, options, describe))
        return out
    if len(blobs) != len(items):
        raise InvalidInputError(f"{len(blobs)} file contents for {len(items)} files")
    out = []
    with tempfile.TemporaryDirectory(prefix="mdb-ship-") as tmp:
        for i, ((key, sha, size), blob) in enumerate(zip(items, blobs, strict=True)):
            if crash_hook is not None:
                crash_hook.fire(key)
            if isinstance(blob, str):
                out.append(blob)
                continue
            folder = Path(tmp) / str(i)  # one folder each: two files may share a name
            folder.mkdir()
            local = folder / Path(key).name
            local.write_bytes(blob)
            result = safe_process(str(local), sha, size, options, describe)
            out.append(_renamed(result, str(local), key))
            local.unlink()
    return out


def _renamed(result: Result, local: str, original: str) -> Result:
    """``result`` of the temporary file ``local``, told about ``original`` instead."""
    if isinstance(result, str):
        return result.replace(local, original)
    info, tracks = result
    notes = tuple(n.replace(local, original) for n in info.notes)
    return dataclasses.replace(info, path=original, notes=notes), tracks


@contextmanager
def dask_runner(
    scheduler: str,
    *,
    workers: int | None = None,
    batch: int = 20,
    ship: bool = False,
) -> Iterator[DaskRunner]:
    """:func:`connect` to ``scheduler`` and give a :class:`DaskRunner` on it (``mdb ingest
    --scheduler``); the client, and a LocalCluster it started, close on exit."""
    with connect(scheduler, workers=workers) as client:
        yield DaskRunner(client, batch=batch, ship=ship)
