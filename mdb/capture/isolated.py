"""Reading a capture in a child process, so that a crash or a hang in a parser (ezc3d is C++)
cannot take the caller down.

C3D files that the numpy reader handles (:func:`mdb.capture.c3d.read_c3d_fast`: pure numpy,
nothing to isolate) are read in this process. Everything else goes to a long-lived child:
forked once per process on the first request (the readers already imported, ~1 ms), it
waits on a pipe, reads one file per request under an address-space limit and sends the
arrays back through the pipe (pickled, no temporary file). A child that crashes or runs
past the timeout, or whose request is interrupted, is killed; the next request starts a new
one. Each thread of a process (a Dask worker's, the web server's) has its own child. Where
other threads run when a child is started, it is not forked (a lock one of them holds would
stay held in the child) but started as a fresh interpreter serving the same pipes (~0.2 s,
once; it counts against that first request's timeout). Where the OS has no
fork a fresh interpreter (``python -m mdb.capture._worker``) serves each request the same way.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mdb
from mdb.capture import _worker
from mdb.capture._common import MAX_FRAMES, fail
from mdb.capture.base import Capture
from mdb.capture.registry import reader_for
from mdb.errors import CaptureError

_WORKER = "mdb.capture._worker"
#: How the child is started by default: a forked child that serves many requests, or a
#: fresh interpreter per request (~0.5 s each).
METHOD = "fork" if hasattr(os, "fork") else "spawn"
#: C3D files up to this size are read in-process by the numpy reader, which allocates about
#: 6 times the file's size; larger ones go to the memory-capped child.
FAST_C3D_BYTES = _worker.MEMORY_LIMIT // 8


def _signal_name(number: int) -> str:
    try:
        return f"signal {number}, {signal.Signals(number).name}"
    except ValueError:
        return f"signal {number}"


def worker_command() -> list[str]:
    """The command line of a spawned worker (tests replace it): request on stdin, result
    on stdout, both pickled."""
    return [sys.executable, "-m", _WORKER]


def server_command(requests: int, replies: int) -> list[str]:
    """The command line of a long-lived child started where threads run (tests replace
    it): it serves the inherited pipe descriptors ``requests`` and ``replies``."""
    code = f"from {_WORKER} import serve_pipes; serve_pipes({requests}, {replies}, {os.getpid()})"
    return [sys.executable, "-c", code]


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    root = str(Path(mdb.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    env["PYTHONIOENCODING"] = "utf-8"
    return env


def read_capture_isolated(
    path: str | os.PathLike[str],
    *,
    units: str | None = None,
    rate: float | None = None,
    timeout: float = 60.0,
    max_frames: int = MAX_FRAMES,
    lenient: bool = False,
    method: str | None = None,
) -> Capture:
    """Read a capture file like :func:`mdb.capture.read_capture`, but in a child process.

    Args:
        path: the capture file.
        units: as for ``read_capture``.
        rate: as for ``read_capture``.
        timeout: seconds the child may take before it is killed.
        max_frames: as for ``read_capture``.
        lenient: as for ``read_capture``; safe here, since a crash only ends the child.
        method: "fork" (the long-lived forked child; the default where the OS has fork) or
            "spawn" (a fresh interpreter for this request); see :data:`METHOD`.

    Returns:
        The Capture, identical to what ``read_capture`` returns.

    Raises:
        CaptureError: the file cannot be read, the parser crashed (the message names the
            signal), or it ran past ``timeout``.
    """
    display = os.fspath(path)
    file = Path(display)
    reader = reader_for(file, display)  # unknown suffixes fail fast, no child
    if reader.name == "c3d":
        from mdb.capture.c3d import read_c3d_fast

        try:
            small = file.stat().st_size <= FAST_C3D_BYTES
        except OSError:
            small = False  # the child reports the error, as the reader words it
        if small:
            fast = read_c3d_fast(
                file, display=display, units=units, rate=rate, max_frames=max_frames
            )
            if fast is not None:
                return fast
    request = {
        "path": display,
        "units": units,
        "rate": rate,
        "max_frames": max_frames,
        "lenient": lenient,
    }
    kind = reader.name.upper()
    if (method or METHOD) == "fork":
        try:
            child = _server()
        except OSError as exc:  # no process to be had (EAGAIN, ENOMEM, no interpreter)
            raise fail(
                display, f"the reader process could not start ({exc.strerror or exc})"
            ) from None
        reply = child.call(request, display, kind, timeout)
    else:
        reply = _run_spawned(request, display, kind, timeout)
    return _capture(reply, display)


@dataclass
class _Child:
    """A long-lived reader child: its pid, this side's ends of its two pipes and, where it
    was started as a fresh interpreter, its ``Popen``."""

    pid: int
    requests: int  # write end
    replies: int  # read end
    proc: subprocess.Popen[bytes] | None = None
    stopped: bool = False

    def call(self, request: dict[str, Any], display: str, kind: str, timeout: float) -> Any:
        """Send one request and wait for its reply; on a crash or a timeout the child is
        gone (reaped) and the error raised. Interrupted any other way (Ctrl-C, a
        MemoryError), the child is stopped too: its reply must not answer the next request."""
        payload = pickle.dumps(request, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            _write_all(self.requests, struct.pack("<Q", len(payload)) + payload)
            reply = _receive(self.replies, time.monotonic() + timeout)
            if reply is not None:
                return reply
        except TimeoutError:
            _forget(self)
            self.stop()
            raise fail(display, f"the {kind} parser ran past the {timeout:g} s timeout") from None
        except OSError:  # a broken pipe: the child had died
            pass
        except BaseException:
            _forget(self)
            self.stop()
            raise
        _forget(self)
        killed_by, code = self.stop()
        if killed_by is not None:
            raise fail(display, f"the {kind} parser crashed ({_signal_name(killed_by)})")
        raise fail(display, f"the reader process failed (exit code {code})")

    def stop(self) -> tuple[int | None, int]:
        """Kill the child if it still runs, reap it, close the pipes (once); return the
        signal that ended it (None if it exited) and its exit code (-1 if killed)."""
        if not self.stopped:
            self.stopped = True
            for fd in (self.requests, self.replies):
                with contextlib.suppress(OSError):
                    os.close(fd)
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            code = self.proc.wait()
            return (-code, -1) if code < 0 else (None, code)
        try:
            done, status = os.waitpid(self.pid, os.WNOHANG)
            if not done:
                os.kill(self.pid, signal.SIGKILL)
                _, status = os.waitpid(self.pid, 0)
        except ChildProcessError:
            return None, 0
        if os.WIFSIGNALED(status):
            return os.WTERMSIG(status), -1
        return None, os.WEXITSTATUS(status) if os.WIFEXITED(status) else -1


#: Each thread's reader child, by thread id: the threads of a process (a Dask worker's, the
#: web server's pool) each have their own, so that one's request never waits for, or reads,
#: another's reply.
_CHILDREN: dict[int, tuple[threading.Thread, _Child]] = {}
_OWNER = 0  # the pid of the process the children belong to (a forked process starts its own)
_REGISTRY = threading.Lock()  # guards _CHILDREN and _OWNER, never held during a request


def _renew_registry() -> None:
    """In a forked process: a fresh lock (another thread may have held the parent's)."""
    global _REGISTRY
    _REGISTRY = threading.Lock()


os.register_at_fork(after_in_child=_renew_registry)


def _server() -> _Child:
    """This thread's reader child, started on first use (when the children of threads that
    have ended are stopped: on Linux they were killed as their thread ended, ``die_with``
    being bound to the thread that started them)."""
    global _OWNER
    me = threading.current_thread()
    with _REGISTRY:
        if os.getpid() != _OWNER:  # a forked process: the parent's children are not its own
            _CHILDREN.clear()
            _OWNER = os.getpid()
        entry = _CHILDREN.get(me.ident or 0)
    if entry is not None and entry[0] is me:
        return entry[1]
    child = _start_child()
    alive = set(threading.enumerate())
    with _REGISTRY:
        old = _CHILDREN.get(me.ident or 0)  # a thread gone whose id this one reuses
        _CHILDREN[me.ident or 0] = (me, child)
        gone = [k for k, (t, _) in _CHILDREN.items() if t not in alive]
        orphans = [_CHILDREN.pop(k)[1] for k in gone]
    if old is not None and old[0] is not me:
        orphans.append(old[1])
    for orphan in orphans:
        orphan.stop()
    return child


def _child_of_this_thread() -> _Child | None:
    me = threading.current_thread()
    with _REGISTRY:
        entry = _CHILDREN.get(me.ident or 0) if os.getpid() == _OWNER else None
    return entry[1] if entry is not None and entry[0] is me else None


def _forget(child: _Child) -> None:
    """Drop ``child`` (stopped, or about to be): the next request starts a new one."""
    with _REGISTRY:
        for key in [k for k, (_, c) in _CHILDREN.items() if c is child]:
            del _CHILDREN[key]


def reset() -> None:
    """Stop this process's reader children, if any; the next request starts a new one."""
    with _REGISTRY:
        children = [c for _, c in _CHILDREN.values()] if os.getpid() == _OWNER else []
        _CHILDREN.clear()
    for child in children:
        child.stop()


atexit.register(reset)


def _may_fork() -> bool:
    """Whether the reader child may be forked: no other Python thread runs here (one may hold
    a lock that would stay held in the child; threads of native libraries are not seen)."""
    return threading.active_count() == 1


#: Bytes the reply pipe may hold (Linux; up to ``/proc/sys/fs/pipe-max-size``): a typical
#: capture's arrays pass in one write instead of 64 KiB at a time, each a context switch.
PIPE_BYTES = 1 << 20


def _start_child() -> _Child:
    """The reader child, with its two pipes: forked where this process runs no other
    thread (:func:`_may_fork`), else a fresh interpreter that serves the same pipes."""
    req_r, req_w = os.pipe()
    rep_r, rep_w = os.pipe()
    set_size = getattr(fcntl, "F_SETPIPE_SZ", None)
    if set_size is not None:
        with contextlib.suppress(OSError):  # more than pipe-max-size: keep the default
            fcntl.fcntl(rep_w, set_size, PIPE_BYTES)
    if not _may_fork():
        try:
            proc = subprocess.Popen(
                server_command(req_r, rep_w),
                env=_child_env(),
                pass_fds=(req_r, rep_w),
                stdin=subprocess.DEVNULL,
                start_new_session=True,  # Ctrl-C is the parent's to handle
            )
        except BaseException:
            os.close(req_w)
            os.close(rep_r)
            raise
        finally:
            os.close(req_r)
            os.close(rep_w)
        return _Child(proc.pid, req_w, rep_r, proc)
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: serve requests until the parent closes its end, then leave
        try:
            os.close(req_w)
            os.close(rep_r)
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
        except BaseException:
            os._exit(1)
        _worker.serve_pipes(req_r, rep_w, parent)  # as the fresh child does; never returns
    os.close(req_r)
    os.close(rep_w)
    return _Child(pid, req_w, rep_r)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _wait(fd: int, deadline: float) -> None:
    left = deadline - time.monotonic()
    if left <= 0 or not select.select([fd], [], [], left)[0]:
        raise TimeoutError


def _read_into(fd: int, buf: memoryview, deadline: float) -> bool:
    """Fill ``buf`` from ``fd``; False at end of file; TimeoutError past ``deadline``."""
    while buf.nbytes:
        _wait(fd, deadline)
        n = os.readv(fd, [buf])
        if n == 0:
            return False
        buf = buf[n:]
    return True


def _receive(fd: int, deadline: float) -> Any:
    """One reply written by :func:`mdb.capture._worker.send`, or None at end of file. The
    arrays are read straight into one buffer and built on it (no further copy)."""
    count = bytearray(8)
    if not _read_into(fd, memoryview(count), deadline):
        return None
    n = struct.unpack("<Q", count)[0]
    if not 1 <= n <= 64:
        raise OSError("a malformed reply")
    sizes = bytearray(8 * n)
    if not _read_into(fd, memoryview(sizes), deadline):
        return None
    lengths = struct.unpack(f"<{n}Q", sizes)
    data = memoryview(bytearray(sum(lengths)))
    if not _read_into(fd, data, deadline):
        return None
    frames, at = [], 0
    for length in lengths:
        frames.append(data[at : at + length])
        at += length
    return pickle.loads(frames[0], buffers=frames[1:])


def _run_spawned(request: dict[str, Any], display: str, kind: str, timeout: float) -> Any:
    """Run the request in a fresh interpreter (``python -m mdb.capture._worker``)."""
    try:
        proc = subprocess.run(
            worker_command(),
            env=_child_env(),
            input=pickle.dumps(request, protocol=pickle.HIGHEST_PROTOCOL),
            capture_output=True,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise fail(display, f"the {kind} parser ran past the {timeout:g} s timeout") from None
    if proc.returncode < 0:
        raise fail(display, f"the {kind} parser crashed ({_signal_name(-proc.returncode)})")
    if proc.returncode != 0 or not proc.stdout:
        lines = proc.stderr.decode("utf-8", "replace").strip().splitlines()
        last = lines[-1] if lines else "no message"
        raise fail(display, f"the reader process failed (exit code {proc.returncode}): {last}")
    return pickle.loads(proc.stdout)


def _capture(reply: dict[str, Any], display: str) -> Capture:
    if "error" in reply:
        raise CaptureError(reply["error"])
    return replace(reply["capture"], path=Path(display))
