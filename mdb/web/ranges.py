"""HTTP range requests (RFC 9110 section 14) for cached media files.

Starlette's ``FileResponse`` serves ``Range: bytes=...`` (206, ``Content-Range``, several
ranges as multipart) and answers 416 when no range starts inside the file. What it does not
do is ignore a malformed header, as the RFC asks: it answers 400 in plain text. So the
header is checked here first: a malformed one is dropped (the whole file, 200), an
unsatisfiable one gets a JSON 416 with ``Content-Range: bytes */SIZE``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Literal

from starlette.responses import FileResponse, JSONResponse, Response
from starlette.types import Receive, Scope, Send

_SPEC = re.compile(r"^\s*(\d*)\s*-\s*(\d*)\s*$")
#: More ranges than this in one header are served as the whole file.
MAX_RANGES = 16

Verdict = Literal["none", "ok", "malformed", "unsatisfiable"]


def classify(header: str | None, size: int) -> Verdict:
    """What a ``Range`` header asks of a file of ``size`` bytes."""
    if header is None:
        return "none"
    unit, _, specs = header.partition("=")
    if unit.strip().lower() != "bytes" or not specs.strip():
        return "malformed"
    parts = specs.split(",")
    if len(parts) > MAX_RANGES:
        return "malformed"
    satisfiable = False
    for part in parts:
        m = _SPEC.match(part)
        if m is None or (not m[1] and not m[2]):
            return "malformed"
        if m[1]:
            first = int(m[1])
            if m[2] and int(m[2]) < first:
                return "malformed"
            satisfiable |= first < size
        else:  # a suffix: the last N bytes
            satisfiable |= int(m[2]) > 0 and size > 0
    return "ok" if satisfiable else "unsatisfiable"


class _WithoutRange(FileResponse):
    """A ``FileResponse`` that ignores the request's ``Range`` header."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        headers = [(k, v) for k, v in scope["headers"] if k.lower() != b"range"]
        await super().__call__({**scope, "headers": headers}, receive, send)


def file_response(
    path: Path, range_header: str | None, media_type: str, *, cache_seconds: int = 3600
) -> Response:
    """The file at ``path`` (a cache file, never a path from the request), ranges honoured."""
    size = os.stat(path).st_size
    verdict = classify(range_header, size)
    headers = {"Cache-Control": f"private, max-age={cache_seconds}"}
    if verdict == "unsatisfiable":
        return JSONResponse(
            {"error": f"range not satisfiable: the file has {size} bytes"},
            status_code=416,
            headers={"Content-Range": f"bytes */{size}", "Accept-Ranges": "bytes"},
        )
    cls = _WithoutRange if verdict == "malformed" else FileResponse
    return cls(path, media_type=media_type, headers=headers)
