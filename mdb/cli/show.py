"""``mdb show``: one clip's metadata and targets, and the paper's Fig. 2."""

from __future__ import annotations

from pathlib import Path

import click

from mdb.cli._common import Settings, echo_json, reports_errors


@click.command()
@click.argument("clip")
@click.option("--json", "as_json", is_flag=True, help="Print metadata and targets as JSON.")
@click.option(
    "--plot",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the paper's Fig. 2 (coordinates, reconstruction, targets, error).",
)
@click.pass_obj
@reports_errors
def show(settings: Settings, clip: str, as_json: bool, plot: Path | None) -> None:
    """Show CLIP: where it came from, how it was compressed, and its targets."""
    from mdb.store import open_store
    from mdb.targets import target_times

    with open_store(settings.db) as store:
        data = store.clip_data(clip)
        notes = store.capture_notes(data.clip.path)
    c = data.clip
    if plot is not None:
        from mdb.dppla.figure import plot_approximation

        plot_approximation(plot, data.samples, data.target_frames, title=c.name)
    if as_json:
        echo_json(
            {
                "name": c.name,
                "path": c.path,
                "format": c.format,
                "points": list(c.points),
                "found": c.found,
                "frame": c.frame,
                "frame_note": c.frame_note,
                "vertical": c.vertical,
                "frames": c.frames,
                "rate": c.rate,
                "duration": c.duration,
                "targets": c.n_targets,
                "band": c.band,
                "compression": c.compression,
                "tolerance_mm": None if c.tolerance is None else c.tolerance * 1000,
                "rms_mm": c.rms * 1000,
                "solver": c.solver,
                "filled_frames": c.filled,
                "notes": list(notes),
                "target_frames": data.target_frames.tolist(),
                "target_times": target_times(c.start_time, data.target_frames, c.rate).tolist(),
                "target_coords": data.targets.tolist(),
            }
        )
        return
    click.echo(f"{c.name}: {c.path}")
    click.echo(f"  points   {', '.join(c.points)} ({c.format})")
    if c.found:
        click.echo(f"  found    {c.found}")
    click.echo(f"  frame    {c.frame}" + (f" ({c.frame_note})" if c.frame_note else ""))
    click.echo(
        f"  frames   {c.frames} at {c.rate:g} Hz ({c.duration:.2f} s), "
        f"{c.filled} filled across gaps"
    )
    how = (
        f"rate {c.compression:g}"
        if c.compression is not None
        else (f"tolerance {c.tolerance * 1000:g} mm" if c.tolerance is not None else "")
    )
    click.echo(f"  targets  {c.n_targets} ({how}, band {c.band}, {c.solver})")
    click.echo(f"  rms      {c.rms * 1000:.3f} mm")
    for note in notes:
        click.echo(f"  note     {note}")
    if plot is not None:
        click.echo(f"  figure   {plot}")
