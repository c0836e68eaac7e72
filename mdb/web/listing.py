"""The clip list: filters, facet counts and keyset paging over an in-memory catalogue.

Counting facets in SQL costs a scan of every clip per request (1.8 s at 100 000 clips with
the folder computed from the capture path; docs/web.md). Instead, the names, formats, rates
and folders of all clips are read once (~0.8 s at 100 000) into arrays, and kept while the
database is unchanged; a filter is then a boolean mask (kept per filter), facets are
``bincount`` of its codes, and a page is the next ``limit`` set bits after the cursor's
place in the listing's order (name, or a column sorted with name as the tie-break). The
page's clips are then read from the store by name.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.store import CatalogueRow, Store, catalogue, sort_key
from mdb.web.names import display
from mdb.web.params import BadParameter

#: The columns a listing can be sorted by (``sort=``); ties are in name order.
SORTS = ("name", "format", "rate", "duration", "targets", "rms", "folder")


@dataclass(frozen=True)
class ClipFilter:
    """Which clips a listing holds (None: any).

    Attributes:
        q: a substring of the name, case-insensitive.
        format: the capture format (``c3d``, ``bvh``, ...).
        rate: the clip's rate, Hz (exactly as listed in the facets).
        folder: the capture file's parent folder name.
    """

    q: str | None = None
    format: str | None = None
    rate: float | None = None
    folder: str | None = None


def folder_of(path: str) -> str:
    """The parent folder name of a capture path (``/data/cmu/01.bvh`` -> ``cmu``)."""
    parent = path.rsplit("/", 1)[0] if "/" in path else ""
    return parent.rsplit("/", 1)[-1]


def _codes(values: list[Any]) -> tuple[list[Any], NDArray[np.int64]]:
    uniq = sorted(set(values), key=lambda v: (str(type(v)), v))
    where = {v: i for i, v in enumerate(uniq)}
    return uniq, np.fromiter((where[v] for v in values), np.int64, len(values))


class Catalogue:
    """Every clip's name, format, rate and folder, in the store's name order."""

    FACETS = ("format", "rate", "folder")

    def __init__(self, rows: list[CatalogueRow]) -> None:
        self.names = [r.name for r in rows]
        self.keys = [sort_key(n) for n in self.names]
        self._lower = [n.lower() for n in self.names]
        self.values: dict[str, list[Any]] = {}
        self.codes: dict[str, NDArray[np.int64]] = {}
        self.values["format"], self.codes["format"] = _codes([r.format for r in rows])
        self.values["rate"], self.codes["rate"] = _codes([r.rate for r in rows])
        self.values["folder"], self.codes["folder"] = _codes([folder_of(r.path) for r in rows])
        self._columns: dict[str, NDArray[Any]] = {
            "duration": np.array([r.duration for r in rows], np.float64),
            "targets": np.array([r.targets for r in rows], np.int64),
            "rms": np.array([r.rms for r in rows], np.float64),
        }
        self._masks: dict[ClipFilter, tuple[NDArray[np.bool_], int, dict[str, Any]]] = {}
        self._orders: dict[tuple[str, bool], tuple[NDArray[np.int64], NDArray[np.int64]]] = {}

    @classmethod
    def of(cls, store: Store) -> Catalogue:
        return cls(catalogue(store))

    def folder(self, i: int) -> str:
        return str(self.values["folder"][self.codes["folder"][i]])

    def _mask(self, f: ClipFilter) -> tuple[NDArray[np.bool_], int, dict[str, Any]]:
        held = self._masks.get(f)
        if held is not None:
            return held
        mask = np.ones(len(self.names), bool)
        if f.q:
            q = f.q.lower()
            mask &= np.fromiter((q in n for n in self._lower), bool, len(self.names))
        for facet, wanted in (("format", f.format), ("rate", f.rate), ("folder", f.folder)):
            if wanted is None:
                continue
            try:
                code = self.values[facet].index(wanted)
            except ValueError:
                mask[:] = False
                continue
            mask &= self.codes[facet] == code
        facets = {}
        for facet in self.FACETS:
            counts = np.bincount(self.codes[facet][mask], minlength=len(self.values[facet]))
            order = sorted(
                (i for i in range(len(counts)) if counts[i]),
                key=lambda i: (-counts[i], str(self.values[facet][i])),
            )
            facets[facet] = [
                {
                    "value": display(v) if isinstance(v := self.values[facet][i], str) else v,
                    "count": int(counts[i]),
                }
                for i in order
            ]
        held = (mask, int(mask.sum()), facets)
        if len(self._masks) >= 64:
            self._masks.clear()
        self._masks[f] = held
        return held

    def counts(self, f: ClipFilter) -> tuple[int, dict[str, Any]]:
        """How many clips match, and the facet counts over them (value, count; most first)."""
        _, total, facets = self._mask(f)
        return total, facets

    def _order(self, sort: str, descending: bool) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The clips' indices in the listing's order, and each clip's place in it."""
        held = self._orders.get((sort, descending))
        if held is not None:
            return held
        n = len(self.names)
        if sort == "name":  # the rows are in name order
            column: NDArray[Any] = np.arange(n, dtype=np.int64)
        elif sort in self.codes:  # codes follow the values' sorted order
            column = self.codes[sort]
        else:
            column = self._columns[sort]
        # stable sorts keep name order among equal values, in both directions
        perm = np.argsort(-column if descending else column, kind="stable")
        rank = np.empty(n, np.int64)
        rank[perm] = np.arange(n, dtype=np.int64)
        self._orders[(sort, descending)] = (perm, rank)
        return perm, rank

    def page(
        self,
        f: ClipFilter,
        *,
        after: str | None,
        limit: int,
        sort: str = "name",
        descending: bool = False,
    ) -> list[int]:
        """Indices of up to ``limit`` matching clips after the clip named ``after``, in the
        order of ``sort`` (one of :data:`SORTS`; ties by name).

        Raises:
            BadParameter: an unknown ``sort``, or (sorted by a column) ``after`` names a clip
                that is no longer stored.
        """
        if sort not in SORTS:
            raise BadParameter(f"sort must be one of {', '.join(SORTS)}, not {sort!r}")
        mask = self._mask(f)[0]
        if sort == "name" and not descending:
            start = 0 if after is None else bisect.bisect_right(self.keys, sort_key(after))
            hits = np.flatnonzero(mask[start:])[:limit] + start
            return [int(i) for i in hits]
        perm, rank = self._order(sort, descending)
        start = 0
        if after is not None:
            at = bisect.bisect_left(self.keys, sort_key(after))
            if at >= len(self.names) or self.names[at] != after:
                raise BadParameter("the page cursor names a clip no longer stored: reload the list")
            start = int(rank[at]) + 1
        rest = perm[start:]
        return [int(i) for i in rest[mask[rest]][:limit]]
