"""The shared harness of the benchmark and evaluation scripts.

Every script in ``scripts/`` that measures something uses it for the same four things: what
machine it ran on (:func:`machine`, :func:`stamp`), timing a call several times
(:func:`repeat`, :func:`median`), markdown tables (:func:`table`), and rewriting its own
marked section of a page in ``docs/`` (:func:`write_section`), between
``<!-- NAME:start -->`` and ``<!-- NAME:end -->``.

Scripts run as ``python scripts/NAME.py`` (``make bench`` runs them all), so this module is
imported as ``harness`` from the scripts' own folder.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path

#: The repository's root folder.
ROOT = Path(__file__).resolve().parents[1]
#: docs/benchmarks.md, where speed is reported.
BENCHMARKS = ROOT / "docs" / "benchmarks.md"


def cpu_model() -> str:
    """The processor's model name (``/proc/cpuinfo``), or what the platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown processor"


def memory_gib() -> float:
    """Total memory, GiB (0 where unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return 0.0


def available_bytes() -> float:
    """Memory available now, bytes (``MemAvailable``; infinite where unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable"):
                return int(line.split()[1]) * 1024.0
    except OSError:
        pass
    return float("inf")


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, e.g. ``"1.02 0.85 0.60"``."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def version(package: str) -> str:
    """An installed package's version, or ``"not installed"``."""
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine() -> str:
    """One line: processor, cores, memory, Python and numpy."""
    return (
        f"{cpu_model()}, {os.cpu_count()} cores, {memory_gib():.0f} GiB, "
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}, "
        f"numpy {version('numpy')}"
    )


def today() -> str:
    """The date, UTC, ISO format."""
    return datetime.datetime.now(datetime.UTC).date().isoformat()


def stamp(command: str) -> str:
    """The line every report starts with: when, where, under which load, by which command."""
    return (
        f"Measured on {today()} on {machine()} (load average {load_average()} at the end), "
        f"with `{command}`."
    )


def repeat(call: Callable[[], object], *, runs: int = 5, warmup: int = 1) -> list[float]:
    """Wall seconds of ``runs`` calls of ``call`` after ``warmup`` uncounted ones."""
    for _ in range(warmup):
        call()
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        call()
        out.append(time.perf_counter() - t)
    return out


def median(values: Sequence[float]) -> float:
    """The median (NaN for no values)."""
    return float(statistics.median(values)) if values else float("nan")


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table; cells are written with ``str``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def markers(name: str) -> tuple[str, str]:
    """The start and end markers of section ``name``."""
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


def write_section(doc: Path, name: str, text: str, *, title: str = "# Benchmarks") -> None:
    """Put ``text`` between section ``name``'s markers in ``doc``: in place of what was
    there, else appended at the end (a new file starts with ``title``)."""
    start, end = markers(name)
    block = f"{start}\n{text.strip(chr(10))}\n{end}"
    old = doc.read_text() if doc.exists() else title + "\n"
    if start in old and end in old:
        head, rest = old.split(start, 1)
        new = head + block + rest.split(end, 1)[1]
    else:
        new = old.rstrip("\n") + "\n\n" + block + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(new)
