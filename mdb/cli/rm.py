"""``mdb rm``: remove clips from the database."""

from __future__ import annotations

import click

from mdb.cli._common import Settings, reports_errors


@click.command()
@click.argument("clips", nargs=-1, required=True)
@click.pass_obj
@reports_errors
def rm(settings: Settings, clips: tuple[str, ...]) -> None:
    """Remove CLIPS (names as `mdb ls` shows them). A capture goes with its last clip."""
    from mdb.retrieval.index import refresh
    from mdb.store import open_store

    with open_store(settings.db) as store:
        for name in clips:
            store.clip(name)  # every name must exist before anything is removed
        for name in clips:
            store.remove(name)
            click.echo(f"removed {name}")
        refresh(store)
