"""``mdb analyze``: every reading of the paper's target density, each with its evenly timed
control, per rate; the one-third law; Figs. 4 and 5."""

from __future__ import annotations

from pathlib import Path

import click

from mdb.cli._common import Settings, echo_json, reports_errors

_DEFAULT_RATES = "0.65,0.75,0.85"
# kept here (not imported from mdb.analysis) so that `mdb --help` loads no scipy
_READINGS = ("time", "length", "spacing", "at-targets")
_CURVATURE = ("raw", "log", "smoothed")
_CORRELATIONS = ("pearson", "spearman", "loglog")


def _parse_rates(ctx: click.Context, param: click.Parameter, value: str) -> tuple[float, ...]:
    """``"0.65,0.75"`` -> ``(0.65, 0.75)``; anything else is a usage error (exit 2)."""
    parts = [p.strip() for p in value.split(",")]
    try:
        rates = tuple(float(p) for p in parts)
    except ValueError:
        raise click.BadParameter(
            f"{value!r} is not a comma-separated list of numbers, e.g. {_DEFAULT_RATES}"
        ) from None
    bad = [p for p, r in zip(parts, rates, strict=True) if not 0.0 <= r < 1.0]
    if bad:
        raise click.BadParameter(f"compression rates must be in [0, 1); got {', '.join(bad)}")
    if len(set(rates)) != len(rates):
        raise click.BadParameter(f"{value!r} repeats a rate")
    return rates


def _unique(ctx: click.Context, param: click.Parameter, value: tuple[str, ...]) -> tuple[str, ...]:
    """Repeated choices once each, in the order given."""
    return tuple(dict.fromkeys(value))


@click.command()
@click.argument("clip")
@click.option(
    "--rates",
    default=_DEFAULT_RATES,
    show_default=True,
    callback=_parse_rates,
    help="Compression rates rho to re-approximate the clip at, comma-separated, each in [0, 1).",
)
@click.option(
    "--density",
    "readings",
    type=click.Choice(_READINGS),
    multiple=True,
    default=("time", "length"),
    show_default=True,
    callback=_unique,
    help="Readings of target density (repeat for several): per second, per metre of path, "
    "1/spacing, or the per-second density at the targets only.",
)
@click.option(
    "--curvature",
    type=click.Choice(_CURVATURE),
    default="raw",
    show_default=True,
    help="Compare density with curvature as is, its logarithm, or smoothed like the density.",
)
@click.option(
    "--corr",
    "correlations",
    type=click.Choice(_CORRELATIONS),
    multiple=True,
    default=("pearson", "spearman"),
    show_default=True,
    callback=_unique,
    help="Correlations to compute (repeat for several); loglog: Pearson of the logarithms.",
)
@click.option(
    "--window",
    type=click.FloatRange(min=0, min_open=True),
    default=0.1,
    show_default=True,
    help="Savitzky-Golay window of the derivatives, seconds.",
)
@click.option(
    "--trim-still",
    type=click.FloatRange(min=0, max=1, max_open=True),
    default=0.05,
    show_default=True,
    help="Leave out samples slower than this fraction of the median speed (0: keep all).",
)
@click.option(
    "--bandwidth",
    type=click.FloatRange(min=0, min_open=True),
    default=2.0,
    show_default=True,
    help="Kernel bandwidth of the densities, in mean target spacings.",
)
@click.option(
    "--resamples",
    type=click.IntRange(min=0),
    default=500,
    show_default=True,
    help="Moving-block bootstrap resamples per interval (0: no intervals).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the bootstrap.")
@click.option(
    "--frame",
    type=click.Choice(["body", "world"]),
    default="body",
    show_default=True,
    help="The path analysed: as stored (the body frame), or the room's path kept beside it.",
)
@click.option(
    "--plot",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the paper's Figs. 4 and 5 for the first reading, with its control.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.pass_obj
@reports_errors
def analyze(
    settings: Settings,
    clip: str,
    rates: tuple[float, ...],
    readings: tuple[str, ...],
    curvature: str,
    correlations: tuple[str, ...],
    window: float,
    trim_still: float,
    bandwidth: float,
    resamples: int,
    seed: int,
    frame: str,
    plot: Path | None,
    as_json: bool,
) -> None:
    """Analyze CLIP: each reading of target density against curvature and |x''|^(2/5), with
    evenly timed targets as the control, per rate; the power laws beta and gamma."""
    from mdb.analysis import Settings as AnalysisSettings
    from mdb.analysis import Uncertainty, analyze_clip
    from mdb.analysis.report import format_analysis
    from mdb.store import open_store

    options = AnalysisSettings(
        window=window,
        mask_speed=trim_still,
        bandwidth=bandwidth,
        readings=readings,  # type: ignore[arg-type]
        curvature=curvature,  # type: ignore[arg-type]
        correlations=correlations,  # type: ignore[arg-type]
    )
    uncertainty = Uncertainty(resamples=resamples, seed=seed)
    with open_store(settings.db) as store:
        result = analyze_clip(
            store, clip, rates=rates, settings=options, uncertainty=uncertainty, frame=frame
        )
    if plot is not None:
        from mdb.analysis.figures import plot_analysis

        plot_analysis(plot, result)
    if as_json:
        echo_json(result.to_json())
        return
    for line in format_analysis(result):
        click.echo(line)
    if plot is not None:
        click.echo(f"  figure {plot}")
