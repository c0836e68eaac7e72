"""Schema versions of the store, applied forward with ``PRAGMA user_version``."""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from importlib import resources

from mdb.errors import StoreError


def statements(script: str) -> list[str]:
    """Split an SQL script into statements (``executescript`` would commit mid-migration)."""
    out, buf = [], ""
    for line in script.splitlines(keepends=True):
        buf += line
        if sqlite3.complete_statement(buf):
            out.append(buf.strip())
            buf = ""
    if buf.strip() and not all(
        ln.strip().startswith("--") or not ln.strip() for ln in buf.splitlines()
    ):
        raise ValueError("the SQL script ends inside a statement")
    return out


def _script(name: str) -> Callable[[sqlite3.Connection], None]:
    def step(conn: sqlite3.Connection) -> None:
        script = resources.files("mdb.store").joinpath(name).read_text("utf-8")
        for statement in statements(script):
            conn.execute(statement)

    return step


#: version -> the step that brings version - 1 to it. Append; never edit a released step.
MIGRATIONS: dict[int, Callable[[sqlite3.Connection], None]] = {
    1: _script("store.sql"),
    2: _script("store-2.sql"),
    3: _script("store-3.sql"),
    4: _script("store-4.sql"),
    5: _script("store-5.sql"),
    6: _script("store-6.sql"),
    7: _script("store-7.sql"),
}
SCHEMA_VERSION = max(MIGRATIONS)


def migrate(conn: sqlite3.Connection, where: str) -> None:
    """Bring the database to ``SCHEMA_VERSION``, each step in its own transaction."""
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    if version > SCHEMA_VERSION:
        raise StoreError(
            f"{where}: schema version {version} is newer than this mdb supports "
            f"({SCHEMA_VERSION}); upgrade mdb"
        )
    for target in range(version + 1, SCHEMA_VERSION + 1):
        conn.execute("BEGIN IMMEDIATE")
        try:
            # re-check inside the write lock: another process may have migrated meanwhile
            if conn.execute("PRAGMA user_version").fetchone()[0] >= target:
                conn.execute("ROLLBACK")
                continue
            MIGRATIONS[target](conn)
            conn.execute(f"PRAGMA user_version = {target}")
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
