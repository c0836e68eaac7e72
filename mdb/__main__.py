"""``python -m mdb``: the command line."""

from mdb.cli import run

run()
