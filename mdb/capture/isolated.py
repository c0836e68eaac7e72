"""Reading a capture in a child process, so that a crash or a hang in a parser (ezc3d is C++)
cannot take the caller down.

The child is ``python -m mdb.capture._worker``, started with :func:`subprocess.run`: unlike a
``multiprocessing`` child it may be started from a daemonic pool worker. It writes the arrays
to a temporary ``.npz`` file, or an error message, and the parent rebuilds the Capture.
"""

from __future__ import annotations

import faulthandler
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import mdb
from mdb.capture._common import MAX_FRAMES, fail
from mdb.capture.base import Capture
from mdb.capture.registry import reader_for

_WORKER = "mdb.capture._worker"
#: How the child is started by default: forking costs ~1 ms, a fresh interpreter ~0.5 s.
METHOD = "fork" if hasattr(os, "fork") else "spawn"


def _signal_name(number: int) -> str:
    try:
        return f"signal {number}, {signal.Signals(number).name}"
    except ValueError:
        return f"signal {number}"


def worker_command(request: Path) -> list[str]:
    """The command line that runs the worker on a request file (tests replace it)."""
    return [sys.executable, "-m", _WORKER, str(request)]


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
        method: "fork" (a copy of this process; the default where the OS has fork) or
            "spawn" (a fresh interpreter); see :data:`METHOD`.

    Returns:
        The Capture, identical to what ``read_capture`` returns.

    Raises:
        CaptureError: the file cannot be read, the parser crashed (the message names the
            signal), or it ran past ``timeout``.
    """
    display = os.fspath(path)
    reader = reader_for(Path(display), display)  # unknown suffixes fail fast, no child
    with tempfile.TemporaryDirectory(prefix="mdb-read-") as tmp:
        result = Path(tmp) / "result.npz"
        request = {
            "path": display,
            "units": units,
            "rate": rate,
            "max_frames": max_frames,
            "lenient": lenient,
            "result": str(result),
        }
        if (method or METHOD) == "fork":
            _run_forked(request, display, reader.name.upper(), timeout)
        else:
            _run_spawned(request, Path(tmp), display, reader.name.upper(), timeout)
        if not result.exists():
            raise fail(display, "the reader process ended without a result")
        return _load_result(result, display)


def _run_forked(request: dict[str, Any], display: str, kind: str, timeout: float) -> None:
    """Run the request in a forked copy of this process: no interpreter start-up, the
    readers already imported (about 1 ms instead of about 0.5 s for a fresh Python)."""
    from mdb.capture import _worker

    pid = os.fork()
    if pid == 0:  # the child: read, write the result, and leave without any clean-up
        code = 0
        try:
            faulthandler.disable()  # a crash is reported by the parent, not dumped here
            _worker.limit_memory(_worker.MEMORY_LIMIT)
            _worker.serve(request)
        except BaseException:
            code = 1
        os._exit(code)
    deadline = time.monotonic() + timeout
    delay = 0.0005
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            raise fail(display, f"the {kind} parser ran past the {timeout:g} s timeout")
        time.sleep(delay)
        delay = min(2 * delay, 0.02)
    if os.WIFSIGNALED(status):
        raise fail(display, f"the {kind} parser crashed ({_signal_name(os.WTERMSIG(status))})")
    if os.WEXITSTATUS(status) != 0:
        raise fail(display, f"the reader process failed (exit code {os.WEXITSTATUS(status)})")


def _run_spawned(
    request: dict[str, Any], tmp: Path, display: str, kind: str, timeout: float
) -> None:
    """Run the request in a fresh interpreter (``python -m mdb.capture._worker``)."""
    path = tmp / "request.json"
    path.write_text(json.dumps(request), encoding="utf-8")
    try:
        proc = subprocess.run(
            worker_command(path),
            env=_child_env(),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise fail(display, f"the {kind} parser ran past the {timeout:g} s timeout") from None
    if proc.returncode < 0:
        raise fail(display, f"the {kind} parser crashed ({_signal_name(-proc.returncode)})")
    if proc.returncode != 0:
        lines = proc.stderr.decode("utf-8", "replace").strip().splitlines()
        last = lines[-1] if lines else "no message"
        raise fail(display, f"the reader process failed (exit code {proc.returncode}): {last}")


def _load_result(result: Path, display: str) -> Capture:
    with np.load(result, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        if "error" in meta:
            from mdb.errors import CaptureError

            raise CaptureError(meta["error"])
        return Capture(
            name=meta["name"],
            path=Path(display),
            format=meta["format"],
            rate=float(meta["rate"]),
            times=data["times"],
            labels=tuple(meta["labels"]),
            positions=data["positions"],
            gaps=data["gaps"],
            units=meta["units"],
            notes=tuple(meta["notes"]),
        )
