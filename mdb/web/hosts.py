"""The ``Host`` header allow-list of the service: a guard against DNS rebinding.

A web page elsewhere can make a browser send requests to ``127.0.0.1:PORT`` under its own
name (``evil.example`` resolved to 127.0.0.1); the browser then lets that page read the
answers. The request still says ``Host: evil.example``, so the service answers only requests
whose ``Host`` names loopback (``127.0.0.1``, ``localhost``, ``[::1]``) or one of the names it
was told to serve under (``mdb serve --host``, ``--allow-host``), with or without a port.
Anything else, a missing header included, is 421 with a JSON error.
"""

from __future__ import annotations

import json
import re
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from typing import Any

#: The names a loopback client may use, lower case, IPv6 without brackets.
LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})

_BRACKETED = re.compile(r"\[([0-9A-Fa-f:.]+)\](?::(\d{1,5}))?")
_PLAIN = re.compile(r"([A-Za-z0-9._-]+)(?::(\d{1,5}))?")

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


def host_name(value: str) -> str | None:
    """The name of a ``Host`` header value, lower case, IPv6 without brackets; ``None`` when
    the value is not ``NAME``, ``NAME:PORT``, ``[IPV6]`` or ``[IPV6]:PORT``.

    >>> host_name("LocalHost:8765"), host_name("[::1]:80"), host_name("a.b:x")
    ('localhost', '::1', None)
    """
    match = _BRACKETED.fullmatch(value) or _PLAIN.fullmatch(value)
    if match is None or (match.group(2) is not None and int(match.group(2)) > 65535):
        return None
    return match.group(1).lower()


def allowed_names(extra: Iterable[str] = ()) -> frozenset[str]:
    """Loopback names and ``extra`` (as given to ``--host``: ``::1`` or ``[::1]``), in the
    form :func:`host_name` returns. The wildcard addresses (``0.0.0.0``, ``::``) are not
    names a client sends, so they add nothing."""
    names = set(LOOPBACK_NAMES)
    for name in extra:
        name = name.strip().lower()
        if name.startswith("[") and name.endswith("]"):
            name = name[1:-1]
        if name and name not in ("0.0.0.0", "::"):
            names.add(name)
    return frozenset(names)


class HostCheck:
    """ASGI middleware answering 421 to a request whose ``Host`` is not allowed.

    Args:
        app: the application it guards.
        names: the allowed names (:func:`allowed_names`).
    """

    def __init__(self, app: ASGIApp, *, names: frozenset[str]) -> None:
        self.app = app
        self.names = names

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        hosts = [v for k, v in scope.get("headers", ()) if k == b"host"]
        name = host_name(hosts[0].decode("latin-1")) if len(hosts) == 1 else None
        if name is not None and name in self.names:
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":  # no route takes one; close it all the same
            await send({"type": "websocket.close", "code": 1008})
            return
        body = json.dumps(
            {
                "error": "this service answers only requests to 127.0.0.1, localhost, [::1] "
                "or the name given with mdb serve --host/--allow-host (Host header refused)"
            }
        ).encode("ascii")
        await send(
            {
                "type": "http.response.start",
                "status": 421,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode("ascii")),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


__all__ = ["LOOPBACK_NAMES", "HostCheck", "allowed_names", "host_name"]
