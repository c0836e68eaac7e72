"""The ``mdb`` command line: a thin layer over the library.

Each command lives in its own module and is imported only when it runs (or when ``--help``
lists it); command modules import heavy libraries inside their functions, so ``mdb --help``
loads neither numba, faiss nor MuJoCo.
"""

from __future__ import annotations

import atexit
import gc
import importlib
import os
from pathlib import Path

import click

from mdb.cli._common import Settings, verbatim_streams

#: command name -> "module:function"
COMMANDS: dict[str, str] = {
    "ingest": "mdb.cli.ingest:ingest",
    "ls": "mdb.cli.ls:ls",
    "show": "mdb.cli.show:show",
    "rm": "mdb.cli.rm:rm",
    "query": "mdb.cli.query:query",
    "reindex": "mdb.cli.reindex:reindex",
    "check": "mdb.cli.check:check",
    "analyze": "mdb.cli.analyze:analyze",
    "play": "mdb.cli.play:play",
    "compose": "mdb.cli.compose:compose",
    "serve": "mdb.cli.serve:serve",
}


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module, attr = target.split(":")
        command = getattr(importlib.import_module(module), attr)
        if not isinstance(command, click.Command):
            raise TypeError(f"{target} is not a click command")
        return command


def _version() -> str:
    from mdb import __version__

    return __version__


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(_version(), "--version", prog_name="mdb")
@click.option(
    "--db",
    "db",
    type=click.Path(dir_okay=False, path_type=Path),
    default=lambda: os.environ.get("MDB_DB", "mdb.sqlite"),
    show_default="./mdb.sqlite, or $MDB_DB",
    help="The SQLite database file.",
)
@click.pass_context
def main(ctx: click.Context, db: Path) -> None:
    """mdb: a motion-capture database indexed by DPPLA target sequences.

    Ingest captures (C3D, TRC, BVH, CSV) into an SQLite database of compressed target
    sequences; list, show and remove clips; find clips that move alike; analyse them; play
    them on a simulated arm. See docs/cli.md.
    """
    verbatim_streams()
    ctx.obj = Settings(db=Path(db))


def run() -> None:
    """The ``mdb`` executable (and ``python -m mdb``): :func:`main`, with a quick exit.

    Once the command is done, the interpreter's last garbage collections are skipped
    (:func:`gc.freeze`, registered first so that it runs after every other exit handler):
    after a command that loaded numba's kernels they took 0.1-0.2 s, freeing, one by one,
    objects the operating system frees at once. Every file and database is closed by the
    command itself; exit handlers, and freeing by reference count, run as usual.
    """
    atexit.register(gc.freeze)
    main()
