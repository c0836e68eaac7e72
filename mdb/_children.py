"""What a child process of mdb's does first, whatever forked it: die with its parent."""

from __future__ import annotations

import os
import signal
import sys


def die_with(parent: int) -> None:
    """Where the OS offers it (Linux), this child is killed when its parent process
    ``parent`` dies, instead of waiting forever for work that will not come (an ingest killed
    alone, by the OOM killer or ``kill -9`` of its pid, left its workers behind; a worker
    killed while its reader child hung in a parser left the child)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # it died before the call
        os._exit(1)
