"""``mdb serve``: a local read-only web service and page over the database."""

from __future__ import annotations

import click

from mdb.cli._common import Settings, reports_errors


@click.command()
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to bind.")
@click.option("--port", type=click.IntRange(0, 65535), default=8765, show_default=True)
@click.option(
    "--max-render-seconds",
    type=click.FloatRange(min=0, min_open=True),
    default=60.0,
    show_default=True,
    help="Longest clip or composition the service renders as video.",
)
@click.option(
    "--allow-host",
    multiple=True,
    metavar="NAME",
    help="Another name the service may be reached under (a request's Host header); "
    "loopback names and --host are always allowed. Repeatable.",
)
@click.option(
    "--cache-limit",
    type=click.IntRange(min=0),
    default=2 * 2**30,
    show_default=True,
    metavar="BYTES",
    help="Bytes the render cache (<db>.cache/) may hold; the least recently used videos "
    "and figures are removed first.",
)
@click.pass_obj
@reports_errors
def serve(
    settings: Settings,
    host: str,
    port: int,
    max_render_seconds: float,
    allow_host: tuple[str, ...],
    cache_limit: int,
) -> None:
    """Serve the database read-only over HTTP: clip list, clip view, similar clips,
    figures, playback videos, composition (see docs/web.md). Ctrl-C stops it."""
    import errno
    import socket

    from mdb.web.app import create_app
    from mdb.web.hosts import LOOPBACK_NAMES

    app = create_app(
        settings.db,
        max_render_seconds=max_render_seconds,
        allowed_hosts=(host, *allow_host),
        cache_limit=cache_limit,
    )
    if host not in LOOPBACK_NAMES:
        click.echo(
            f"warning: serving on {host}, not loopback: anyone who can reach this address "
            "can read the whole database (there is no authentication); requests must name "
            f"{host}, a loopback name or an --allow-host name in their Host header",
            err=True,
        )
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    try:  # a clear message for a taken port, before uvicorn logs its own
        with socket.socket(family) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn does
            probe.bind((host, port))
    except OSError as exc:
        reason = "the port is already in use" if exc.errno == errno.EADDRINUSE else exc.strerror
        raise click.ClickException(f"cannot listen on {host}:{port}: {reason}") from None
    import uvicorn

    click.echo(f"mdb serve: http://{host}:{port}/ ({settings.db})", err=True)
    uvicorn.run(app, host=host, port=port, log_level="warning", access_log=False)
