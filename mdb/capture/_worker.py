"""The child process of :func:`mdb.capture.read_capture_isolated`.

Usage: ``python -m mdb.capture._worker REQUEST.json``. The request names the file, the
options and the ``.npz`` to write; an MdbError is written there too, as ``meta["error"]``.
"""

from __future__ import annotations

import json
import resource
import sys
from pathlib import Path
from typing import Any

import numpy as np

from mdb.capture.read import read_capture
from mdb.errors import MdbError

#: Address space the child may use: a hostile header can make a parser allocate without
#: bound, and the child must fail with MemoryError rather than take the machine's memory.
MEMORY_LIMIT = 8 << 30


def limit_memory(limit: int) -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    if soft == resource.RLIM_INFINITY or soft > limit:
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def main(argv: list[str]) -> int:
    """Run one request file; return the exit status (0 also when the file was unreadable)."""
    limit_memory(MEMORY_LIMIT)
    serve(json.loads(Path(argv[0]).read_text(encoding="utf-8")))
    return 0


def serve(request: dict[str, Any]) -> None:
    """Read the capture a request names and write the result ``.npz`` it names."""
    result = Path(request["result"])
    try:
        capture = read_capture(
            request["path"],
            units=request["units"],
            rate=request["rate"],
            max_frames=request["max_frames"],
            lenient=request["lenient"],
        )
    except MdbError as exc:
        np.savez(result, meta=np.array(json.dumps({"error": str(exc)})))
        return
    except MemoryError:
        message = f"{request['path']}: reading it needs more than {MEMORY_LIMIT >> 30} GiB"
        np.savez(result, meta=np.array(json.dumps({"error": message})))
        return
    meta = {
        "name": capture.name,
        "format": capture.format,
        "rate": capture.rate,
        "labels": list(capture.labels),
        "units": capture.units,
        "notes": list(capture.notes),
    }
    tmp = result.with_suffix(".part.npz")
    np.savez(
        tmp,
        meta=np.array(json.dumps(meta)),
        positions=capture.positions,
        gaps=capture.gaps,
        times=capture.times,
    )
    tmp.replace(result)  # the parent never sees a half-written result


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
