"""Clip names: the file stem, qualified by parent folders only where stems clash."""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable
from pathlib import PurePath


def qualified(path: PurePath, depth: int, *, suffix: bool = False) -> str:
    """The stem (or with ``suffix``, the file name) with ``depth`` parent folders in front:
    ``sample01/Eb015pr`` for depth 1."""
    parents = path.parent.parts[len(path.parent.parts) - depth :] if depth else ()
    return "/".join([*parents, path.name if suffix else path.stem])


def stem_key(path: PurePath) -> str:
    """What clip naming groups paths by: the stem, ignoring case."""
    return path.stem.casefold()


class Namer:
    """Names for new capture paths, given in groups, after the names already stored.

    :meth:`name` gives the names :func:`assign_names` gives, for one or several groups of
    paths at a time, where a group is every new path of a stem: an ingest names each stem's
    files as soon as it has hashed all of them, and stores their captures from then on, instead
    of waiting for the whole collection. Paths named here count as stored for later groups.
    """

    def __init__(self, taken: dict[PurePath, str]) -> None:
        self._by_stem: dict[str, list[PurePath]] = defaultdict(list)
        for p in taken:
            self._by_stem[stem_key(p)].append(p)
        self._taken = set(taken)
        self._used = {name.casefold() for name in taken.values()}

    def name(self, paths: Iterable[PurePath]) -> dict[PurePath, str]:
        """Names for ``paths`` (those not named before), which must hold every new path of
        each of their stems."""
        new = sorted(set(paths) - self._taken)
        stems = {stem_key(p) for p in new}
        for p in new:
            self._by_stem[stem_key(p)].append(p)
        shortest: dict[PurePath, str] = {}
        for stem in stems:
            shortest.update(_shortest_unique(self._by_stem[stem], set(new)))
        out: dict[PurePath, str] = {}
        for p in new:
            name = shortest[p]
            base, i = name, 2
            while name.casefold() in self._used:  # paths equal up to case, or a stored clash
                name = f"{base}~{i}"
                i += 1
            self._used.add(name.casefold())
            out[p] = name
        self._taken.update(new)
        return out


def assign_names(paths: Iterable[PurePath], taken: dict[PurePath, str]) -> dict[PurePath, str]:
    """Names for new capture paths, given the names already stored for other paths.

    A path whose stem is unique (among the new and the stored paths) is named by its stem.
    Otherwise it takes the fewest parent folders that make it unique among the paths
    sharing its stem (``sample01/Eb015pr``); files that differ only by their extension in one
    folder keep it (``serve.c3d``, ``serve.csv``). Stored names never change, so a name once
    given stays valid; the rule depends only on the set of paths, so an interrupted ingest
    rerun gives the names a clean run gives.
    """
    return Namer(taken).name(paths)


def _shortest_unique(group: list[PurePath], wanted: set[PurePath]) -> dict[PurePath, str]:
    """For each path of ``group`` (paths sharing a stem) that is in ``wanted``: its name with
    the fewest parent folders (first without, then with the extension) that no other path of
    the group shares, counted once per depth so that a folder of many same-stem files stays
    linear."""
    todo = [p for p in group if p in wanted]
    out: dict[PurePath, str] = {}
    deepest = max((len(p.parent.parts) for p in todo), default=0)
    for suffix in (False, True):
        for depth in range(deepest + 1):
            left = [p for p in todo if p not in out and depth <= len(p.parent.parts)]
            if not left:
                continue
            counts = Counter(qualified(q, depth, suffix=suffix).casefold() for q in group)
            for p in left:
                name = qualified(p, depth, suffix=suffix)
                if counts[name.casefold()] == 1:
                    out[p] = name
    for p in todo:
        out.setdefault(p, qualified(p, len(p.parent.parts), suffix=True))
    return out


#: Name suffixes of the two wrists of a capture ingested with both (``X.R``, ``X.L``).
RIGHT, LEFT = "R", "L"


def wrist_side(name: str) -> tuple[str, str | None]:
    """The side a clip name plays (``"R"`` or ``"L"``) and the name of the other wrist of
    the same capture, if the name is one of a pair: ``X.R`` pairs with ``X.L`` and the other
    way round; any other name is a right wrist with no partner.

    This is the one place the pairing rule lives; whether the partner is stored is for the
    caller to ask the store.
    """
    stem, _, suffix = name.rpartition(".")
    if stem and suffix in (RIGHT, LEFT):
        return suffix, f"{stem}.{LEFT if suffix == RIGHT else RIGHT}"
    return RIGHT, None


def wrist_names(name: str) -> tuple[str, str]:
    """The names the two wrists of a capture called ``name`` are stored under."""
    return f"{name}.{RIGHT}", f"{name}.{LEFT}"
