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
@click.option("--render", type=_FILE, default=None, help="Play it on the arm(s); write a video.")
@click.option("--plot", type=_FILE, default=None, help="Draw the path with its joins marked.")
@click.option("--save", "save_as", default=None, metavar="NAME", help="Store it as clip NAME.")
@click.option("--rotate", is_flag=True, help="Turn each next piece so the heading continues.")
@click.option("--no-smooth", is_flag=True, help="Place only; do not blend the joins.")
@click.option(
    "--cut",
    type=click.FloatRange(min=0),
    default=None,
    metavar="SECONDS",
    help="Body-frame pieces: trim up to this much at each join to meet at closer postures "
    "(default 2; 0: keep the pieces whole).",
)
@click.option("--one-wrist", is_flag=True, help="Compose only the wrist each item names.")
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
    cut: float | None,
    one_wrist: bool,
    as_json: bool,
) -> None:
    """Chain ITEMs into one target sequence, continuous in position and velocity.

    An ITEM is a clip name, a part CLIP:START-END (seconds), or like:ITEM, the nearest
    other clip (or span) by the index. Each piece starts where the previous one ends;
    body-frame pieces may be trimmed at a join (--cut) to meet at closer arm postures.
    When every ITEM names a capture stored with both wrists (X, X.R, X.L), both are
    composed, moved together.
    """
    from mdb.compose import compose_items
    from mdb.compose.output import save, saved_names, write
    from mdb.items import parse_item
    from mdb.store import open_store

    parsed = [parse_item(text) for text in items]
    with open_store(settings.db) as store:
        options: dict[str, Any] = {"smooth": not no_smooth, "rotate": rotate}
        if cut is not None:  # else the library's default (mdb.compose.cuts.CUT_SPAN)
            options["cut"] = cut
        comp = compose_items(store, parsed, both=not one_wrist, **options)
        if save_as is not None:
            save(store, comp, save_as)
    report = comp.summary()
    if out is not None:
        write(comp, out)
        report["out"] = str(out)
    if save_as is not None:
        report["saved"] = saved_names(comp, save_as)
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
    tracks, joins = report["tracks"], report["joins"]
    wrists = " and ".join({"R": "right", "L": "left"}[t["side"]] for t in tracks)
    click.echo(
        f"{' + '.join(p['item'] for p in report['pieces'])}: {report['duration']:.2f} s, "
        f"{report['targets']} targets at {report['rate']:g} Hz ({wrists} wrist"
        f"{'s' if len(tracks) > 1 else ''})"
    )
    for notice in report["notices"]:
        click.echo(f"  note: {notice}")
    two = len(tracks) > 1
    for j in joins:
        side = f" {j['side']}" if two else ""
        if j["trim_before"] or j["trim_after"]:
            click.echo(
                f"  join {j['index']}{side}: cut {j['trim_before']:.2f} s from the end and "
                f"{j['trim_after']:.2f} s from the start, for closer postures (uncut gap "
                f"{j['gap_whole'] * 1000:.0f} mm)"
            )
        click.echo(
            f"  join {j['index']}{side} at {j['time']:.2f} s: gap {j['gap_before'] * 1000:.0f} mm "
            f"-> {j['gap_after'] * 1000:.0f} mm, velocity jump {j['velocity_jump_before']:.3f} "
            f"-> {j['velocity_jump_after']:.3f} m/s (clips' p99 {j['clip_dv_p99']:.3f})"
        )
    for key in ("out", "figure"):
        if key in report:
            click.echo(f"  {key:<8} {report[key]}")
    if "saved" in report:
        click.echo(f"  {'saved':<8} {', '.join(report['saved'])}")
    video = report.get("video")
    if isinstance(video, dict):
        click.echo(f"  video    {video['path']} (tracking rms {video['rms_mm']:.1f} mm)")
