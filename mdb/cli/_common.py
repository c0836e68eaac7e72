"""Shared pieces of the CLI: settings, error translation, JSON output."""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import click

from mdb.errors import MdbError

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class Settings:
    """What the ``mdb`` group passes to every command."""

    db: Path


def reports_errors(func: F) -> F:
    """Turn an :class:`MdbError` into a one-line click error (exit code 1)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except MdbError as exc:
            raise click.ClickException(str(exc)) from None

    return wrapper  # type: ignore[return-value]


def echo_json(data: Any) -> None:
    """Print ``data`` as indented JSON on stdout.

    Text is written as UTF-8; a file name holding bytes that are not UTF-8 is written with
    JSON escapes instead (``\\udcff``), which ``json.loads`` turns back into the same name.
    """
    text = json.dumps(data, indent=2, ensure_ascii=False)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        text = json.dumps(data, indent=2)
    click.echo(text)


def verbatim_streams() -> None:
    """Let stdout and stderr write file names that are not UTF-8 as their own bytes."""
    import sys

    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(errors="surrogateescape")
