"""What the page's browser tests share (``test_e2e.py``, ``test_e2e_share.py``): Debian's
chromium driven by Playwright for Python (never ``playwright install``), the app served by a
real uvicorn on a free loopback port, and small helpers. The fixtures built on these
(``server``, ``browser``, ``page``) are in ``conftest.py``.

Without ``/usr/bin/chromium`` a browser module skips (:func:`require_chromium`), except in
CI (``CI`` set), where ``.ci/run`` installs it and its absence is a failure.
"""

from __future__ import annotations

import io
import json
import os
import socket
import threading
import time
import urllib.parse
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
SHORT = "gait"  # 1.93 s: its video renders in a few seconds
OTHER = "pig_motion"  # 2.54 s


def require_chromium() -> None:
    """Skip the calling test module without a browser (fail instead in CI)."""
    if CHROMIUM.exists():
        return
    if os.environ.get("CI"):
        pytest.fail(
            f"{CHROMIUM} is missing in CI: .ci/run installs it (apt-get install chromium)",
            pytrace=False,
        )
    pytest.skip(
        f"no browser at {CHROMIUM}: install Debian's chromium (apt-get install chromium)",
        allow_module_level=True,
    )


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@contextmanager
def serving(app: Any) -> Iterator[str]:
    """``app`` in a real uvicorn on a free loopback port, in a background thread: its base
    URL, e.g. ``"http://127.0.0.1:40123"``, until the block ends."""
    import uvicorn

    port = free_port()
    config = uvicorn.Config(
        app, host="127.0.0.1", port=port, log_level="warning", lifespan="off", ws="none"
    )
    uv = uvicorn.Server(config)
    thread = threading.Thread(target=uv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not uv.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        uv.should_exit = True
        thread.join(timeout=10)


def json_at(server: str, path: str) -> Any:
    """The JSON a route answers."""
    with urllib.request.urlopen(server + path, timeout=30) as r:
        return json.load(r)


def key_of(name: str) -> str:
    """A clip's URL key, as the service makes it."""
    return urllib.parse.quote(os.fsencode(name), safe="")


def colour_pixels(png: bytes, rgb: tuple[int, int, int], tol: int = 40) -> int:
    """Pixels within ``tol`` (per channel) of ``rgb`` in a PNG screenshot."""
    from PIL import Image

    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    return int(np.all(np.abs(a - np.array(rgb, dtype=np.int16)) <= tol, axis=-1).sum())
