"""The child side of :func:`mdb.capture.read_capture_isolated`.

:func:`serve_forever` is the loop of the long-lived child: length-prefixed pickled requests
in, replies out, until the parent closes its end; the child is forked, or, where the parent
runs threads, started as a fresh interpreter that runs :func:`serve_pipes`.
``python -m mdb.capture._worker`` serves one request read from stdin and writes the reply to
stdout (the spawn method). A reply is a dict:
the capture's fields, or ``{"error": message}`` for an MdbError.
"""

from __future__ import annotations

import os
import pickle
import resource
import struct
import sys
from typing import Any, NoReturn

from mdb.capture.read import read_capture
from mdb.errors import MdbError

#: Address space the child may use: a hostile header can make a parser allocate without
#: bound, and the child must fail with MemoryError rather than take the machine's memory.
MEMORY_LIMIT = 8 << 30


def limit_memory(limit: int) -> None:
    """Lower this process's address-space limit (RLIMIT_AS) to ``limit`` bytes."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    if soft == resource.RLIM_INFINITY or soft > limit:
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def serve(request: dict[str, Any]) -> dict[str, Any]:
    """Read the capture a request names; return the reply."""
    try:
        capture = read_capture(
            request["path"],
            units=request["units"],
            rate=request["rate"],
            max_frames=request["max_frames"],
            lenient=request["lenient"],
        )
    except MdbError as exc:
        return {"error": str(exc)}
    except MemoryError:
        return {"error": f"{request['path']}: reading it needs more than {MEMORY_LIMIT >> 30} GiB"}
    return {"capture": capture}


def _read(fd: int, n: int) -> bytes | None:
    parts: list[bytes] = []
    while n:
        chunk = os.read(fd, min(n, 1 << 20))
        if not chunk:
            return None
        parts.append(chunk)
        n -= len(chunk)
    return b"".join(parts)


def send(fd: int, reply: dict[str, Any]) -> None:
    """Write ``reply`` to ``fd`` as frames: a count, their lengths, the pickle, then the
    arrays' own memory (pickle protocol 5, out of band: nothing is copied)."""
    buffers: list[pickle.PickleBuffer] = []
    meta = pickle.dumps(reply, protocol=5, buffer_callback=buffers.append)
    frames = [memoryview(meta), *(b.raw() for b in buffers)]
    head = struct.pack(f"<Q{len(frames)}Q", len(frames), *(f.nbytes for f in frames))
    pending = [memoryview(head), *frames]
    while pending:
        written = os.writev(fd, pending)
        while pending and written >= pending[0].nbytes:
            written -= pending[0].nbytes
            pending.pop(0)
        if pending and written:
            pending[0] = pending[0][written:]


def serve_forever(requests: int, replies: int) -> None:
    """Answer requests from the pipe ``requests`` on the pipe ``replies`` until end of file."""
    while (head := _read(requests, 8)) is not None:
        body = _read(requests, struct.unpack("<Q", head)[0])
        if body is None:
            return
        try:
            reply = serve(pickle.loads(body))
        except MemoryError:
            reply = {"error": "out of memory while reading"}
        send(replies, reply)


def serve_pipes(requests: int, replies: int, parent: int) -> NoReturn:
    """The long-lived reader child, forked or started as a fresh interpreter (in a session of
    its own, where the parent runs threads): :func:`serve_forever` on the pipe descriptors
    ``requests`` and ``replies``, killed with ``parent``, the address space capped; never
    returns."""
    import faulthandler

    from mdb._children import die_with

    code = 0
    try:
        die_with(parent)
        faulthandler.disable()  # a crash is reported by the parent, not dumped here
        limit_memory(MEMORY_LIMIT)
        serve_forever(requests, replies)
    except BaseException:  # as the forked child: the parent reports what it sees
        code = 1
    os._exit(code)


def main() -> int:
    """Serve the request pickled on stdin; write the reply, pickled, to stdout."""
    limit_memory(MEMORY_LIMIT)
    reply = serve(pickle.loads(sys.stdin.buffer.read()))
    sys.stdout.buffer.write(pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
