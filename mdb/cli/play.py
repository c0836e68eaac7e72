"""``mdb play``: a stored clip drives the simulated humanoid arm (the sensory-motor model)."""

from __future__ import annotations

from pathlib import Path

import click

from mdb.cli._common import Settings, echo_json, reports_errors

_FILE = click.Path(dir_okay=False, path_type=Path)


@click.command()
@click.argument("clip")
@click.option(
    "--controller",
    type=click.Choice(["knn", "dls"]),
    default="knn",
    show_default=True,
    help="Learned nearest-neighbour inverse, or the exact Jacobian (damped least squares).",
)
@click.option(
    "--profile",
    type=click.Choice(["linear", "minjerk"]),
    default="linear",
    show_default=True,
    help="The path between targets.",
)
@click.option(
    "--feedforward",
    is_flag=True,
    help="Softer, human-like PID gains (the inverse-dynamics feed-forward carries the motion).",
)
@click.option(
    "--inverse-dynamics/--no-inverse-dynamics",
    default=True,
    show_default=True,
    help="Feed the model's inverse dynamics of the joint reference forward (off: the PID alone).",
)
@click.option("--one-arm", is_flag=True, help="Play only CLIP, not the other wrist of its capture.")
@click.option(
    "--hand",
    is_flag=True,
    help="Point the hand as the capture's hand marker does (body-frame clips keep it); "
    "costs the wrist a little precision.",
)
@click.option("--render", type=_FILE, default=None, help="Write a video (.mp4, or .gif), 640x480.")
@click.option("--plot", type=_FILE, default=None, help="Write the paper's Fig. 3.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.pass_obj
@reports_errors
def play(
    settings: Settings,
    clip: str,
    controller: str,
    profile: str,
    feedforward: bool,
    inverse_dynamics: bool,
    one_arm: bool,
    hand: bool,
    render: Path | None,
    plot: Path | None,
    as_json: bool,
) -> None:
    """Simulate CLIP's wrist path on the humanoid arm and report the tracking error."""
    from mdb.smm.report import play_report, text_lines
    from mdb.store import open_store

    with open_store(settings.db) as store:
        report = play_report(
            store,
            clip,
            controller=controller,
            profile=profile,
            feedforward=feedforward,
            inverse_dynamics=inverse_dynamics,
            both=not one_arm,
            hand=hand,
            video=render,
            figure=plot,
        )
    if as_json:
        echo_json(report)
        return
    for line in text_lines(report):
        click.echo(line)
