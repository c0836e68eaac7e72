"""``mdb ls``: the clips in the database, with the names other commands accept."""

from __future__ import annotations

import click

from mdb.cli._common import Settings, echo_json, reports_errors


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Print the clips as JSON.")
@click.pass_obj
@reports_errors
def ls(settings: Settings, as_json: bool) -> None:
    """List the clips: name, capture path, frames, rate, targets, RMS error (mm)."""
    from mdb.store import open_store

    with open_store(settings.db) as store:
        clips = store.clips()
    if as_json:
        echo_json(
            [
                {
                    "name": c.name,
                    "path": c.path,
                    "frames": c.frames,
                    "rate": c.rate,
                    "targets": c.n_targets,
                    "rms_mm": round(c.rms * 1000, 4),
                    "frame": c.frame,
                }
                for c in clips
            ]
        )
        return
    if not clips:
        click.echo(f"no clips in {settings.db}; add some with `mdb ingest PATH`")
        return
    width = max(4, *(len(c.name) for c in clips))
    click.echo(
        f"{'name':<{width}}  {'frames':>7}  {'rate':>6}  {'targets':>7}  {'rms_mm':>7}  "
        f"{'frame':<5}  path"
    )
    for c in clips:
        click.echo(
            f"{c.name:<{width}}  {c.frames:>7}  {c.rate:>6g}  {c.n_targets:>7}  "
            f"{c.rms * 1000:>7.3f}  {c.frame:<5}  {c.path}"
        )
