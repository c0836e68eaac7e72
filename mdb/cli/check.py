"""``mdb check``: verify the store, and rebuild what can be rebuilt."""

from __future__ import annotations

import sys

import click

from mdb.cli._common import Settings, echo_json, reports_errors


@click.command()
@click.option(
    "--repair", is_flag=True, help="Recompute descriptors and rebuild the index files where needed."
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.pass_obj
@reports_errors
def check(settings: Settings, repair: bool, as_json: bool) -> None:
    """Verify SQLite integrity, the schema version, every clip's targets, samples and
    descriptors, and the index files. Exit code 1 if anything is (still) wrong."""
    from mdb.check import check as run
    from mdb.store import open_store

    with open_store(settings.db) as store:
        report = run(store, repair=repair)
    if as_json:
        echo_json(report.to_json())
    else:
        for p in report.problems:
            click.echo(f"problem: {p}")
        for n in report.notes:
            click.echo(f"note: {n}")
        for r in report.repaired:
            click.echo(f"repaired: {r}")
        for u in report.unrepaired:
            click.echo(f"not repaired: {u}")
        click.echo(f"{report.clips} clips: " + ("ok" if report.ok else "problems found"))
    if not report.ok:
        sys.exit(1)
