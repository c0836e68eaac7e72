"""``mdb compose``: chain clips, parts and nearest neighbours into one smooth target sequence."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from mdb.cli._common import Settings, echo_json, reports_errors

_FILE = click.Path(dir_okay=False, path_type=Path)


@click.command()
@click.argument("items", nargs=-1, required=True)
@click.option("--out", type=_FILE, default=None, help="Write the result: .json, .csv or .c3d.")
@click.option("--render", type=_FILE, default=None, help="Play it on the arm; write a video.")
@click.option("--plot", type=_FILE, default=None, help="Draw the path with its joins marked.")
@click.option("--save", "save_as", default=None, metavar="NAME", help="Store it as clip NAME.")
@click.option("--rotate", is_flag=True, help="Turn each next piece so the heading continues.")
@click.option("--no-smooth", is_flag=True, help="Translate only; do not blend the joins.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.pass_obj
@reports_errors
def compose(
    settings: Settings,
    items: tuple[str, ...],
    out: Path | None,
    render: Path | None,
    plot: Path | None,
    save_as: str | None,
    rotate: bool,
    no_smooth: bool,
    as_json: bool,
) -> None:
    """Chain ITEMs into one target sequence, continuous in position and velocity.

    An ITEM is a clip name, a part CLIP:START-END (seconds), or like:ITEM, the nearest
    other clip (or span) by the index. Each piece starts where the previous one ends.
    """
    from mdb.compose import compose as compose_items
    from mdb.compose.output import save, write
    from mdb.store import open_store

    with open_store(settings.db) as store:
        comp = compose_items(store, list(items), smooth=not no_smooth, rotate=rotate)
        if save_as is not None:
            save(store, comp, save_as)
    report = comp.to_json()
    if out is not None:
        write(comp, out)
        report["out"] = str(out)
    if save_as is not None:
        report["saved"] = save_as
    if plot is not None:
        from mdb.compose.figure import plot_composition

        plot_composition(plot, comp)
        report["figure"] = str(plot)
    if render is not None:
        from mdb.compose.figure import render_composition

        report["video"] = render_composition(comp, render)
    if as_json:
        echo_json(report)
        return
    _print(report)


def _print(report: dict[str, Any]) -> None:
    pieces, joins = report["pieces"], report["joins"]
    click.echo(
        f"{' + '.join(p['clip'] for p in pieces)}: {report['duration']:.2f} s, "
        f"{report['targets']} targets at {report['rate']:g} Hz"
    )
    for k, j in enumerate(joins, start=1):
        click.echo(
            f"  join {k} at {j['time']:.2f} s: gap {j['gap_before'] * 1000:.0f} mm -> "
            f"{j['gap_after'] * 1000:.0f} mm, velocity jump {j['velocity_jump_before']:.3f} -> "
            f"{j['velocity_jump_after']:.3f} m/s (clips' p99 {j['clip_dv_p99']:.3f})"
        )
    for key in ("out", "saved", "figure"):
        if key in report:
            click.echo(f"  {key:<8} {report[key]}")
    video = report.get("video")
    if isinstance(video, dict):
        click.echo(f"  video    {video['path']} (tracking rms {video['rms_mm']:.1f} mm)")
