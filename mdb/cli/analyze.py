"""``mdb analyze``: the paper's Table 1 and power laws for one clip, and Figs. 4 and 5."""

from __future__ import annotations

from pathlib import Path

import click

from mdb.cli._common import Settings, echo_json, reports_errors

_DEFAULT_RATES = "0.65,0.75,0.85"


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
    "--plot",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the paper's Figs. 4 and 5 (density and curvature; the two power laws).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.pass_obj
@reports_errors
def analyze(
    settings: Settings, clip: str, rates: tuple[float, ...], plot: Path | None, as_json: bool
) -> None:
    """Analyze CLIP: target density against curvature per rate, and the power laws."""
    from mdb.analysis import analyze_clip
    from mdb.store import open_store

    with open_store(settings.db) as store:
        result = analyze_clip(store, clip, rates=rates)
    if plot is not None:
        from mdb.analysis.figures import plot_analysis

        plot_analysis(plot, result)
    if as_json:
        echo_json(result.to_json())
        return
    click.echo(f"{result.name}: {result.n_frames} frames at {result.rate_hz:g} Hz")
    click.echo("  rate  targets  r(density, curvature)  slope    p        gamma")
    for r in result.rates:
        c, g = r.correlation, r.gamma
        click.echo(
            f"  {r.rate:<5g} {r.n_targets:>7}  {c.r:>21.3f}  {c.slope:>7.3f}  {c.p_value:<7.1e}"
            f"  {g.exponent:.2f} [{g.ci[0]:.2f}, {g.ci[1]:.2f}]"
        )
    b = result.beta
    click.echo(f"  beta   {b.exponent:.3f} [{b.ci[0]:.3f}, {b.ci[1]:.3f}] on {b.fit.n} samples")
    click.echo(f"  gamma  {result.gamma.exponent:.3f} at rate {result.gamma_rate.rate:g}")
    if plot is not None:
        click.echo(f"  figure {plot}")
