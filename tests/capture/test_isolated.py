"""The isolated reader: same result as in-process, crashes and hangs become CaptureErrors,
and the long-lived child is replaced after each.

Each test starts one child process; keep them few.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from mdb.capture import isolated, read_capture, read_capture_isolated
from mdb.errors import CaptureError

TENNIS = "kineticstoolkit/kinematics_tennis_serve_nan.c3d"
#: read by ezc3d (the numpy reader hands it over): it goes to the child
EZC3D_FILE = "BTKData/C3DSamples/c3d.org/sample28/type1.C3D"
SEGFAULT = "BTKData/C3DSamples/c3d.org/sample18/bad_parameter_section.c3d"


#: the real rule (the fixture below replaces it)
MAY_FORK = isolated._may_fork


@pytest.fixture(autouse=True)
def fresh_child(monkeypatch: pytest.MonkeyPatch):
    """Each test forks its own reader child, so that a monkeypatched worker is the one used
    (forked whatever threads an earlier test left running; the tests of the fresh
    interpreter say so)."""
    monkeypatch.setattr(isolated, "_may_fork", lambda: True)
    isolated.reset()
    yield
    isolated.reset()


def test_same_as_in_process(corpus: Path) -> None:
    path = corpus / TENNIS
    a = read_capture_isolated(path)
    b = read_capture(path)
    assert (a.name, a.labels, a.rate, a.units, a.notes, a.path) == (
        b.name,
        b.labels,
        b.rate,
        b.units,
        b.notes,
        b.path,
    )
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.gaps, b.gaps)


def test_same_as_in_process_through_the_child(corpus: Path) -> None:
    a = read_capture_isolated(corpus / EZC3D_FILE)
    b = read_capture(corpus / EZC3D_FILE)
    assert (a.labels, a.rate, a.units, a.notes) == (b.labels, b.rate, b.units, b.notes)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.gaps, b.gaps)


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_every_field_comes_back(method: str) -> None:
    """The child sends the whole Capture: a skeleton's ``parents`` and its times too."""
    path = Path(__file__).parents[1] / "data" / "asf" / "02_01.amc"
    a = read_capture_isolated(path, method=method)
    b = read_capture(path)
    assert b.parents is not None
    assert (a.name, a.format, a.labels, a.parents, a.units, a.notes, a.path) == (
        b.name,
        b.format,
        b.labels,
        b.parents,
        b.units,
        b.notes,
        b.path,
    )
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.positions, b.positions)


def test_bad_parameter_section(corpus: Path) -> None:
    with pytest.raises(CaptureError, match="corrupt parameter section"):
        read_capture_isolated(corpus / SEGFAULT, lenient=True)


def test_segfault_in_ezc3d_is_contained(corpus: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ezc3d dying with SIGSEGV where it parses: the error names the signal, and the next
    file gets a new child. (sample18 itself no longer reaches ezc3d: mdb's own check of the
    parameter chain refuses it, and under the child's memory cap ezc3d fails with bad_alloc.)"""
    from mdb.capture import c3d

    monkeypatch.setattr(c3d, "_parse", lambda *args: os.kill(os.getpid(), signal.SIGSEGV))
    isolated.reset()
    with pytest.raises(CaptureError, match=r"type1\.C3D: the C3D parser crashed \(signal 11"):
        read_capture_isolated(corpus / EZC3D_FILE)
    assert read_capture_isolated(corpus / TENNIS).n_frames == 1092  # numpy: no child needed
    monkeypatch.undo()
    assert read_capture_isolated(corpus / EZC3D_FILE).n_frames == 296


def test_memory_limit_in_the_child(corpus: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from mdb.capture import _worker

    def hog(request: dict[str, object]) -> dict[str, object]:
        try:
            np.ones(16 << 30, dtype=np.uint8)  # 16 GiB: past the 8 GiB limit
        except MemoryError:
            return {"error": "x.c3d: out of memory in the child"}
        return {"error": "x.c3d: allocated 16 GiB"}

    monkeypatch.setattr(_worker, "serve", hog)
    isolated.reset()
    with pytest.raises(CaptureError, match="out of memory in the child"):
        read_capture_isolated(corpus / EZC3D_FILE)


def test_crash_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    crash = "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"
    monkeypatch.setattr(isolated, "worker_command", lambda: [sys.executable, "-c", crash])
    with pytest.raises(CaptureError) as info:
        read_capture_isolated("c3d.org/sample18/bad_parameter_section.c3d", method="spawn")
    assert str(info.value) == (
        "c3d.org/sample18/bad_parameter_section.c3d: the C3D parser crashed (signal 11, SIGSEGV)"
    )


def test_hang_is_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    hang = "import time; time.sleep(30)"
    monkeypatch.setattr(isolated, "worker_command", lambda: [sys.executable, "-c", hang])
    with pytest.raises(CaptureError, match=r"x\.trc: the TRC parser ran past the 0\.5 s timeout"):
        read_capture_isolated("x.trc", timeout=0.5, method="spawn")


def test_crash_in_forked_child_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    from mdb.capture import _worker

    monkeypatch.setattr(_worker, "serve", lambda request: os.kill(os.getpid(), signal.SIGSEGV))
    with pytest.raises(CaptureError) as info:
        read_capture_isolated("sample18/bad.trc", method="fork")
    assert str(info.value) == "sample18/bad.trc: the TRC parser crashed (signal 11, SIGSEGV)"
    first = isolated._child_of_this_thread()
    monkeypatch.undo()
    isolated.reset()
    with pytest.raises(CaptureError, match="no such file"):  # a new child answers
        read_capture_isolated("sample18/bad.trc", method="fork")
    assert first is None


def test_child_serves_many_files(corpus: Path) -> None:
    read_capture_isolated(corpus / EZC3D_FILE)
    child = isolated._child_of_this_thread()
    assert child is not None
    for _ in range(3):
        read_capture_isolated(corpus / EZC3D_FILE)
    assert isolated._child_of_this_thread() is child  # one child, woken once per file


def test_hang_in_forked_child_is_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    from mdb.capture import _worker

    monkeypatch.setattr(_worker, "serve", lambda request: time.sleep(30))
    with pytest.raises(CaptureError, match=r"x\.trc: the TRC parser ran past the 0\.5 s timeout"):
        read_capture_isolated("x.trc", timeout=0.5, method="fork")
    assert isolated._child_of_this_thread() is None  # killed; the next request forks a new one


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_both_methods_read_the_same(corpus: Path, method: str) -> None:
    a = read_capture_isolated(corpus / EZC3D_FILE, method=method)
    b = read_capture(corpus / EZC3D_FILE)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.labels == b.labels and a.rate == b.rate


def _read_in_pool(path: str) -> int:
    return read_capture_isolated(path).n_frames


def test_works_from_a_pool_worker(corpus: Path) -> None:
    with ProcessPoolExecutor(max_workers=1) as pool:
        assert pool.submit(_read_in_pool, str(corpus / TENNIS)).result(timeout=60) == 1092
        assert pool.submit(_read_in_pool, str(corpus / EZC3D_FILE)).result(timeout=60) == 296


def test_a_child_is_forked_only_where_no_other_thread_runs() -> None:
    import threading

    assert MAY_FORK() == (threading.active_count() == 1)  # earlier tests may leave threads
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not MAY_FORK()
    finally:
        stop.set()
        other.join()


def test_where_threads_run_the_child_starts_fresh(
    corpus: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Not forked: a fresh interpreter serves the same pipes, one child for many files,
    with the same capture."""
    monkeypatch.setattr(isolated, "_may_fork", lambda: False)
    a = read_capture_isolated(corpus / EZC3D_FILE)
    child = isolated._child_of_this_thread()
    b = read_capture_isolated(corpus / EZC3D_FILE)
    assert child is not None and child.proc is not None  # started, not forked
    assert isolated._child_of_this_thread() is child
    want = read_capture(corpus / EZC3D_FILE)
    for got in (a, b):
        np.testing.assert_array_equal(got.positions, want.positions)
        assert got.labels == want.labels and got.rate == want.rate


def test_a_fresh_child_that_crashes_hangs_or_cannot_start_is_reported(
    corpus: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(isolated, "_may_fork", lambda: False)

    def child_running(*command: str) -> None:
        monkeypatch.setattr(isolated, "server_command", lambda r, w: list(command))

    child_running(sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)")
    with pytest.raises(CaptureError, match=r"type1\.C3D: the C3D parser crashed \(signal 11"):
        read_capture_isolated(corpus / EZC3D_FILE)
    assert isolated._child_of_this_thread() is None
    child_running(sys.executable, "-c", "import time; time.sleep(30)")
    with pytest.raises(CaptureError, match=r"the C3D parser ran past the 0\.5 s timeout"):
        read_capture_isolated(corpus / EZC3D_FILE, timeout=0.5)
    assert isolated._child_of_this_thread() is None  # killed; the next request starts anew
    child_running(str(corpus / "no-such-interpreter"))
    with pytest.raises(CaptureError, match=r"type1\.C3D: the reader process could not start"):
        read_capture_isolated(corpus / EZC3D_FILE)


def test_each_thread_has_its_own_child(corpus: Path) -> None:
    """Threads of one process (a Dask worker's, the web server's pool) read at once, each
    through its own child: every thread gets its own file's capture."""
    from concurrent.futures import ThreadPoolExecutor

    files = [corpus / EZC3D_FILE, corpus / "BTKData/TRCSamples/Knee.trc"] * 6
    want = {f: read_capture(f).positions for f in files}
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda f: read_capture_isolated(f, method="fork").positions, files))
    for f, positions in zip(files, got, strict=True):
        np.testing.assert_array_equal(positions, want[f])


def test_children_of_ended_threads_do_not_pile_up(corpus: Path) -> None:
    """Five threads, one after the other, each read a file through a child of its own (a
    thread reusing an ended one's id does not take its child, which on Linux died with its
    thread); the ended threads' children are stopped: one is left."""
    import threading

    started: list[isolated._Child] = []

    def read_once() -> None:
        read_capture_isolated(corpus / EZC3D_FILE)
        child = isolated._child_of_this_thread()
        assert child is not None
        started.append(child)

    for _ in range(5):
        t = threading.Thread(target=read_once)
        t.start()
        t.join()
    assert len({id(c) for c in started}) == 5
    assert [c.stopped for c in started] == [True] * 4 + [False]
    assert [c for _, c in isolated._CHILDREN.values()] == [started[-1]]
    # a thread that has ended, under an id no thread has (ids are reused too often to count
    # on a fresh one): stopped when this thread's child starts
    isolated._CHILDREN[-1] = isolated._CHILDREN.popitem()[1]
    read_capture_isolated(corpus / EZC3D_FILE)
    assert started[-1].stopped and -1 not in isolated._CHILDREN


def test_a_hang_in_one_thread_does_not_hold_another(
    corpus: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import threading

    from mdb.capture import _worker

    real = _worker.serve

    def hangs_on_x(request: dict[str, object]) -> dict[str, object]:
        if str(request["path"]).endswith("x.trc"):
            time.sleep(30)
        return real(request)

    monkeypatch.setattr(_worker, "serve", hangs_on_x)
    errors: list[Exception] = []

    def hang() -> None:
        try:
            read_capture_isolated("x.trc", timeout=3.0)
        except CaptureError as exc:
            errors.append(exc)

    stuck = threading.Thread(target=hang)
    stuck.start()
    try:
        time.sleep(0.3)  # the other thread's child is in its hang
        t0 = time.monotonic()
        assert read_capture_isolated(corpus / "BTKData/TRCSamples/Knee.trc").n_frames > 0
        assert time.monotonic() - t0 < 2.0, "waited for the other thread's hanging child"
    finally:
        stuck.join()
    assert len(errors) == 1 and "ran past the 3 s timeout" in str(errors[0])


def test_an_interrupted_request_does_not_answer_the_next(
    corpus: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A request cut short (Ctrl-C in a notebook, a MemoryError while the reply is read)
    leaves its reply in the pipe: the child is dropped, and the next file gets its own
    capture (it got the interrupted one's before 2026-12-22)."""
    real = isolated._receive
    calls = []

    def interrupted(fd: int, deadline: float):
        calls.append(fd)
        if len(calls) == 1:
            time.sleep(0.5)  # the child answers meanwhile; its reply waits in the pipe
            raise KeyboardInterrupt
        return real(fd, deadline)

    monkeypatch.setattr(isolated, "_receive", interrupted)
    with pytest.raises(KeyboardInterrupt):
        read_capture_isolated(corpus / EZC3D_FILE)
    assert isolated._child_of_this_thread() is None
    knee = corpus / "BTKData/TRCSamples/Knee.trc"
    got = read_capture_isolated(knee)
    np.testing.assert_array_equal(got.positions, read_capture(knee).positions)


def _gone(pid: int, seconds: float = 10.0) -> bool:
    """Whether process ``pid`` has ended (or is a zombie nobody reaped yet) within ``seconds``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
@pytest.mark.parametrize("fresh", [False, True])
def test_a_hanging_child_dies_with_its_parent(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fresh: bool
) -> None:
    """A worker killed (a second Ctrl-C, the OOM killer) while its reader child hangs in a
    read takes the child along, forked or fresh; the child used to live on until the read
    returned."""
    from mdb.capture import _worker

    monkeypatch.setattr(_worker, "serve", lambda request: time.sleep(600))  # the forked one
    fresh_hang = (
        "import os, time, mdb.capture._worker as w; w.serve = lambda request: time.sleep(600); "
        "w.serve_pipes({}, {}, os.getppid())"
    )
    monkeypatch.setattr(
        isolated, "server_command", lambda r, w: [sys.executable, "-c", fresh_hang.format(r, w)]
    )
    monkeypatch.setattr(isolated, "_may_fork", lambda: not fresh)
    note = tmp_path / "child.txt"
    worker = os.fork()
    if worker == 0:  # the worker: start its reader child, say which, then hang in a read
        try:
            note.write_text(str(isolated._server().pid))
            read_capture_isolated("x.trc", timeout=600)
        finally:
            os._exit(0)
    deadline = time.monotonic() + 30
    while not (note.exists() and note.read_text()) and time.monotonic() < deadline:
        time.sleep(0.02)
    child = int(note.read_text())
    try:
        time.sleep(0.5)  # the request is in the child
        os.kill(worker, signal.SIGKILL)
        os.waitpid(worker, 0)
        assert _gone(child), "the reader child outlived its parent"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(child, signal.SIGKILL)
