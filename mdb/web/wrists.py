"""The other wrist of a two-wrist clip, in this clip's frame, for the clip page.

A capture stored with both wrists has clips ``X.R`` and ``X.L`` (``mdb.store.wrist_side``).
The page draws the other wrist's path beside this one, so it must be in this clip's frame:

* room frame (``Clip.frame == "world"``): both are room coordinates; nothing to do.
* body frame: each wrist is relative to **its own** shoulder, in the same torso axes
  (:mod:`mdb.capture.body`). So the other wrist in this clip's frame is its samples plus the
  other shoulder in this frame: the torso axes applied to ``other_shoulder - shoulder`` (the
  two room shoulders the store keeps with the clip, ``Store.track_points``), frame by frame.

The other wrist is given only when it is stored, starts at the same time and has as many
frames as this clip (then frame ``i`` of one is frame ``i`` of the other), and, in the body
frame, when both shoulders are kept.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.store import Clip, Store, has_clip, wrist_side
from mdb.web.names import display, key_of


def partner_json(store: Store, clip: Clip, idx: NDArray[np.int64]) -> dict[str, Any] | None:
    """``{"key", "name", "side", "points"}``: the other wrist at this clip's sample indices
    ``idx`` (``(m, 3)`` metres in this clip's frame), or ``None`` (see the module)."""
    from mdb.capture.body import other_shoulder_in_body

    side, other = wrist_side(clip.name)
    if other is None or not has_clip(store, other):
        return None
    mate = store.clip(other)
    if mate.frames != clip.frames or abs(mate.start_time - clip.start_time) > 1e-9:
        return None
    if mate.frame != clip.frame:
        return None
    points = store.clip_data(other).samples[:, :3]
    if clip.frame == "body":
        offset = other_shoulder_in_body(store.track_points(clip.name), side, clip.up)
        if offset is None:
            return None
        points = points + offset
    rows = [None if not np.all(np.isfinite(p)) else [float(v) for v in p] for p in points[idx]]
    return {
        "key": key_of(other),
        "name": display(other),
        "side": "L" if side == "R" else "R",
        "points": rows,
    }


__all__ = ["partner_json"]
