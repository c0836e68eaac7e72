"""``mdb query``: clips, or parts of clips, that move like a given one."""

from __future__ import annotations

from pathlib import Path

import click

from mdb.cli._common import Settings, echo_json, reports_errors


@click.command()
@click.option(
    "--like",
    "like",
    metavar="CLIP[:START-END]",
    default=None,
    help="A stored clip, or a part of it in seconds for matching segments.",
)
@click.option(
    "--file",
    "file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="A capture not in the database (read, compressed, not stored).",
)
@click.option(
    "--marker",
    "markers",
    multiple=True,
    metavar="LABEL",
    help="With --file: the point(s) to track (default: the right wrist).",
)
@click.option(
    "-k", "k", type=click.IntRange(1, 1000), default=10, show_default=True, help="How many results."
)
@click.option(
    "--rerank",
    type=click.Choice(["dtw", "none"]),
    default="dtw",
    show_default=True,
    help="Whole clips: re-order the index's candidates by warping-penalised DTW between "
    "target paths, or keep the index's order (none).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.pass_obj
@reports_errors
def query(
    settings: Settings,
    like: str | None,
    file: Path | None,
    markers: tuple[str, ...],
    k: int,
    rerank: str | None,
    as_json: bool,
) -> None:
    """The k clips nearest to --like CLIP (itself left out), or the segments of other clips
    nearest to --like CLIP:START-END, or the clips nearest to a capture --file."""
    from mdb.items import Part, parse_clip
    from mdb.retrieval.query import query as run
    from mdb.store import open_store

    if (like is None) == (file is None):
        raise click.UsageError("give --like CLIP or --file PATH")
    item = parse_clip(like) if like is not None else None
    with open_store(settings.db) as store:
        if item is not None:
            result = run(store, item, k=k, rerank="dtw" if rerank == "dtw" else None)
        else:
            from mdb.ingest import options_of, read_targets

            path = read_targets(Path(str(file)), options_of(store, markers=markers))
            result = run(
                store, path, k=k, rerank="dtw" if rerank == "dtw" else None, label=str(file)
            )
    if as_json:
        echo_json(result.to_json())
        return
    for note in result.rebuilt:
        click.echo(f"note: rebuilt the {note}", err=True)
    if not result.results:
        click.echo("no results")
        return
    segment = isinstance(item, Part)
    click.echo("rank    distance" + ("     start-end      " if segment else "  ") + "clip")
    for m in result.results:
        span = f"  {m.start:8.2f}-{m.end:<8.2f}" if segment else ""
        copies = f"  (copies: {', '.join(m.copies)})" if m.copies else ""
        click.echo(f"{m.rank:>3}  {m.distance:10.4f}{span}  {m.name}{copies}")
