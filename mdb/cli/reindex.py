"""``mdb reindex``: recompute descriptors and rebuild the index files."""

from __future__ import annotations

import click

from mdb.cli._common import Settings, reports_errors


@click.command()
@click.option(
    "--scale/--no-scale",
    default=None,
    help="Size-invariant descriptors (divide by the path's RMS radius).",
)
@click.option(
    "--rotation/--no-rotation",
    default=None,
    help="Heading-invariant descriptors (turn about the vertical axis).",
)
@click.option(
    "--vertical",
    type=click.Choice(["x", "y", "z"]),
    default=None,
    help="The vertical axis for --rotation (z in most C3D labs, y in BVH).",
)
@click.pass_obj
@reports_errors
def reindex(
    settings: Settings, scale: bool | None, rotation: bool | None, vertical: str | None
) -> None:
    """Recompute every descriptor from the stored targets and rebuild the faiss index files.

    Options given here become the database's descriptor options for later ingests and
    queries; options not given keep their stored values.
    """
    from dataclasses import replace

    from mdb.retrieval.descriptors import stored_options
    from mdb.retrieval.index import reindex as run
    from mdb.store import open_store

    with open_store(settings.db) as store:
        old = stored_options(store)
        new = replace(
            old,
            scale=old.scale if scale is None else scale,
            rotation=old.rotation if rotation is None else rotation,
            vertical=old.vertical if vertical is None else vertical,
        )
        for loaded in run(store, new):
            click.echo(f"{loaded.kind} index: {loaded.count} vectors ({loaded.factory})")
