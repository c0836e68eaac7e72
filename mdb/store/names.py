"""Clip names: the file stem, qualified by parent folders only where stems clash."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from pathlib import PurePath


def qualified(path: PurePath, depth: int) -> str:
    """``stem`` with ``depth`` parent folders in front: ``sample01/Eb015pr`` for depth 1."""
    parts = [*path.parent.parts[len(path.parent.parts) - depth :], path.stem] if depth else []
    return "/".join(parts) if depth else path.stem


def assign_names(paths: Iterable[PurePath], taken: dict[PurePath, str]) -> dict[PurePath, str]:
    """Names for new capture paths, given the names already stored for other paths.

    Paths whose stems clash (among the new and the stored ones) are qualified by the fewest
    parent folders that make them distinct. Stored names never change, so a name once
    given stays valid; the rule depends only on the set of paths, so an interrupted ingest
    rerun gives the names a clean run gives.
    """
    new = sorted(set(paths) - set(taken))
    by_stem: dict[str, list[PurePath]] = defaultdict(list)
    for p in [*new, *taken]:
        by_stem[p.stem.casefold()].append(p)
    used = {name.casefold() for name in taken.values()}
    out: dict[PurePath, str] = {}
    for p in new:
        group = by_stem[p.stem.casefold()]
        depth = 0
        if len(group) > 1:
            depth = 1
            while depth < len(p.parts) and len(
                {qualified(q, depth).casefold() for q in group}
            ) < len(group):
                depth += 1
        name = qualified(p, depth)
        base, i = name, 2
        while name.casefold() in used:  # identical paths up to case, or a stored clash
            name = f"{base}~{i}"
            i += 1
        used.add(name.casefold())
        out[p] = name
    return out
