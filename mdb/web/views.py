"""The JSON payloads of the service, built from a :class:`~mdb.store.Store` (no HTTP here).

Each function returns what one JSON route answers (``schemas/web-*.schema.json``); bad
input raises an :class:`~mdb.errors.MdbError` subclass that ``mdb.web.app`` maps to a status.
"""

from __future__ import annotations

import difflib
import hashlib
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError, UnknownClipError
from mdb.items import Item, Part, clip_of
from mdb.store import (
    Clip,
    ClipData,
    Store,
    clips_named,
    has_clip,
    neighbour_names,
    wrist_names,
    wrist_side,
)
from mdb.targets import target_times
from mdb.web.listing import Catalogue, ClipFilter, folder_of
from mdb.web.names import display, key_of
from mdb.web.params import BadParameter

#: Up to this many clips, an unknown name is compared with every name (as the CLI does);
#: above, only with the names next to it in sort order (difflib over 100 000 names: ~8 s).
FULL_SUGGESTIONS = 5000


def close_names(store: Store, name: str, n: int = 3) -> list[str]:
    """Up to ``n`` stored clip names close to ``name`` (difflib), closest first."""
    count = store.conn.execute("SELECT COUNT(*) FROM tracks").fetchone()[0]
    if not count:
        return []
    pool = store.names() if count <= FULL_SUGGESTIONS else neighbour_names(store, name, 25)
    return difflib.get_close_matches(name, pool, n=n, cutoff=0.5)


def check_clip(store: Store, name: str) -> None:
    """Raise :class:`UnknownClipError` (suggesting close names) unless ``name`` is stored;
    cheap in a large store, unlike the suggestions of :meth:`Store.clip`."""
    if has_clip(store, name):
        return
    shown = repr(name) if display(name) == name else f"'{display(name)}'"
    if not store.conn.execute("SELECT 1 FROM tracks LIMIT 1").fetchone():
        raise UnknownClipError(f"no clip {shown}: the database is empty")
    close = close_names(store, name)
    hint = f"; did you mean {', '.join(display(c) for c in close)}?" if close else "; see /clips"
    raise UnknownClipError(f"no clip {shown}{hint}")


def item_check(store: Store, text: str) -> dict[str, Any]:
    """``/compose/check.json``: whether a composition item (``NAME``, ``NAME:S-E``,
    ``like:NAME``) names stored clips, before it is added: ``{"item", "ok", "message",
    "suggestions": [the item with a close clip name instead, ...]}``."""
    from mdb.items import LIKE, Like, item_text, parse_item

    try:
        item = parse_item(text)
    except InvalidInputError as exc:
        return {"item": text, "ok": False, "message": str(exc), "suggestions": []}
    name = clip_of(item)
    known = [n for n in (name, *wrist_names(name)) if has_clip(store, n)]
    if not known:
        close = close_names(store, name)
        prefix = LIKE if isinstance(item, Like) else ""
        span = text[len(prefix) + len(name) :] if text.startswith(prefix + name) else ""
        hint = f"; did you mean {', '.join(display(c) for c in close)}?" if close else ""
        return {
            "item": text,
            "ok": False,
            "message": f"no clip {display(name)!r}{hint}",
            "suggestions": [display(prefix + c + span) for c in close],
        }
    part = item.of if isinstance(item, Like) else item
    if isinstance(part, Part):
        clip = store.clip(known[0])
        first, last = clip.start_time, clip.start_time + clip.duration
        if part.start < first - 1e-9 or part.end > last + 1e-9:
            return {
                "item": text,
                "ok": False,
                "message": f"{display(item_text(item))}: the part is outside the clip "
                f"({first:g}-{last:g} s)",
                "suggestions": [],
            }
    return {"item": text, "ok": True, "message": "", "suggestions": []}


def check_item(store: Store, item: Item) -> None:
    """:func:`check_clip` of the clip a composition item names; ``X`` also stands for ``X.R``
    or ``X.L`` (a capture stored with both wrists), as :func:`mdb.compose.items.wrists` takes
    it."""
    name = clip_of(item)
    if not any(has_clip(store, n) for n in (name, *wrist_names(name))):
        check_clip(store, name)  # raises, suggesting close names


def clip_json(clip: Clip, folder: str) -> dict[str, Any]:
    """The clip object of every listing (rate Hz, duration s, rms in mm)."""
    return {
        "name": display(clip.name),
        "key": key_of(clip.name),
        "format": clip.format,
        "rate": clip.rate,
        "frames": clip.frames,
        "duration": clip.duration,
        "targets": clip.n_targets,
        "rms_mm": clip.rms * 1000.0,
        "folder": display(folder),
        "dims": clip.dims,
        "points": [display(p) for p in clip.points],
    }


def listing(
    store: Store,
    cat: Catalogue,
    filters: ClipFilter,
    *,
    after: str | None,
    limit: int,
    sort: str = "name",
    descending: bool = False,
) -> dict[str, Any]:
    """``/clips.json``: a page of clips (by name, or by the column ``sort``), the cursor of
    the next, totals and facets."""
    total, counts = cat.counts(filters)
    hits = cat.page(filters, after=after, limit=limit + 1, sort=sort, descending=descending)
    more = len(hits) > limit
    hits = hits[:limit]
    clips = clips_named(store, [cat.names[i] for i in hits])
    folders = {cat.names[i]: cat.folder(i) for i in hits}
    return {
        "clips": [clip_json(c, folders[c.name]) for c in clips],
        "next": key_of(cat.names[hits[-1]]) if more and hits else None,
        "total": total,
        "facets": counts,
    }


def thin(n: int, max_samples: int) -> NDArray[np.int64]:
    """Every ``step``-th index of ``n`` and the last, at most ``max_samples`` of them."""
    if n <= max_samples:
        return np.arange(n, dtype=np.int64)
    step = math.ceil((n - 1) / (max_samples - 1))
    idx = np.arange(0, n, step, dtype=np.int64)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def clip_detail(store: Store, data: ClipData, *, max_samples: int) -> dict[str, Any]:
    """``/clips/{key}.json``: the clip, its targets and its samples thinned."""
    c = data.clip
    out = clip_json(c, folder_of(c.path))
    idx = thin(len(data.times), max_samples)
    step = int(idx[1] - idx[0]) if len(idx) > 1 else 1
    out.update(
        {
            "start_time": c.start_time,
            "vertical": c.vertical,
            "targets_data": {
                "times": target_times(c.start_time, data.target_frames, c.rate).tolist(),
                "points": data.targets[:, :3].tolist(),
            },
            "samples": {
                "times": data.times[idx].tolist(),
                "points": data.samples[idx, :3].tolist(),
                "step": step,
            },
        }
    )
    from mdb.web.wrists import partner_json

    out["side"] = wrist_side(c.name)[0]
    out["partner"] = partner_json(store, c, idx)
    return out


def query_json(result: Any) -> dict[str, Any]:
    """A :class:`mdb.retrieval.query.QueryResult` as ``mdb query --json`` prints it, with keys."""
    out: dict[str, Any] = result.to_json()
    out["query"] = display(out["query"])
    for r, m in zip(out["results"], result.results, strict=True):
        r["name"] = display(m.name)
        r["key"] = key_of(m.name)
        r["copies"] = [{"name": display(c), "key": key_of(c)} for c in m.copies]
    return out


def similar(store: Store, name: str, *, k: int, rerank: str | None) -> dict[str, Any]:
    """``/clips/{key}/similar.json``: ``mdb query --like NAME`` (the whole clip, whatever
    characters its name holds)."""
    from mdb.retrieval.query import query

    return query_json(query(store, name, k=k, rerank="dtw" if rerank == "dtw" else None))


def segments(
    store: Store, clip: Clip, *, start: float, end: float, k: int, rerank: str | None
) -> dict[str, Any]:
    """``/clips/{key}/segments.json``: ``mdb query --like NAME:START-END``, seconds on the
    clip's time line."""
    from mdb.retrieval.query import query

    first, last = clip.start_time, clip.start_time + clip.duration
    if not start < end:
        raise BadParameter(f"start must be before end ({start:g} >= {end:g})")
    if start < first - 1e-9 or end > last + 1e-9:
        raise BadParameter(
            f"the part {start:g}-{end:g} s is outside the clip ({first:g}-{last:g} s)"
        )
    result = query(
        store, Part(clip.name, start, end), k=k, rerank="dtw" if rerank == "dtw" else None
    )
    return query_json(result)


def sketch(
    store: Store,
    points: Any,
    times: Any,
    *,
    plane: str,
    size: float,
    parts: bool,
    k: int,
) -> dict[str, Any]:
    """``POST /sketch.json``: the clips (or, with ``parts``, the spans of clips) that move
    like a drawn stroke (:mod:`mdb.retrieval.sketch`), as ``mdb query --json`` answers, with
    the drawing's targets (``"drawn"``: times s from 0, points m)."""
    from mdb.retrieval.query import QueryResult, search_targets
    from mdb.retrieval.sketch import sketch_targets

    path = sketch_targets(store, points, times, plane=plane, size=size)
    matches, rebuilt = search_targets(store, path.times, path.coords, part=parts, k=k)
    out = query_json(QueryResult("(drawing)", matches, rebuilt))
    out["drawn"] = {"times": path.times.tolist(), "points": path.coords.tolist()}
    return out


def composition_json(comp: Any) -> dict[str, Any]:
    """``/compose.json``: ``mdb compose --json`` plus the composed path (times s from 0,
    points m) of the first wrist (``path``) and of every wrist (``paths``)."""
    out: dict[str, Any] = comp.to_json()
    out["items"] = [display(i) for i in comp.items]
    for p in out["pieces"]:
        p["item"], p["clip"] = display(p["item"]), display(p["clip"])
    for p, clip in zip(out["pieces"], comp.clips, strict=True):
        p["key"] = key_of(clip)
    out["path"] = {"times": comp.times.tolist(), "points": comp.coords[:, :3].tolist()}
    out["paths"] = [  # every wrist's, the first being "path" (two-wrist compositions)
        {"side": s.side, "times": s.times.tolist(), "points": s.coords[:, :3].tolist()}
        for s in comp.sides
    ]
    return out


def content_hash(*arrays: NDArray[Any], extra: object = ()) -> str:
    """SHA-256 of arrays' bytes (and a repr of ``extra``): what a cached render shows."""
    h = hashlib.sha256(repr(extra).encode("utf-8", "surrogateescape"))
    for a in arrays:
        b = np.ascontiguousarray(a)
        h.update(str((b.dtype.str, b.shape)).encode())
        h.update(b.tobytes())
    return h.hexdigest()
