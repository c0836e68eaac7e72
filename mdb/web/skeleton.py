"""The skeleton or markers of a clip for the page's 3-D view (``/clips/{key}/skeleton.json``).

Two sources, and the answer says which (``source``):

* ``"capture"``: the capture file, when it is still where it was ingested from and its size
  and frame rate still match the clip. Skeleton formats (BVH, ASF/AMC: ``Capture.parents``)
  give every joint and a bone from each joint to its parent; marker sets (C3D, TRC, ...) give
  every marker, with segments between the landmarks :func:`mdb.capture.find_landmarks` can
  name on both sides (shoulder-elbow, elbow-wrist, wrist-hand, shoulder-shoulder, neck-head,
  chest-pelvis, ...). A landmark made of several markers (``RWRA+RWRB``) is added as one more
  point, labelled with its markers, and the segments join it. C3D files are read in a child
  process (:func:`mdb.capture.read_capture_isolated`), as ingest reads them.
* ``"store"``: otherwise, what the store keeps with the clip (``Store.track_points``): the
  shoulder, elbow, wrist (the clip's samples) and hand, and the other shoulder, where kept.

Every point is in **the clip's own frame**, the frame of its samples and targets: a body-frame
clip (``Clip.frame == "body"``) has its skeleton expressed in the body frame too (relative to
the played side's shoulder, in the torso's axes: :mod:`mdb.capture.body`), so the skeleton's
wrist is the path's point at the same time; a room-frame clip gets room coordinates. Frames
are those of the clip's samples (capture frame ``round(t * rate)`` for sample time ``t``),
thinned as the samples are (:func:`mdb.web.views.thin`) to at most ``max_frames`` and to at
most :data:`MAX_VALUES` points in all. Missing points are ``null``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.errors import MdbError
from mdb.store import Clip, Store, wrist_side
from mdb.web.views import thin

log = logging.getLogger(__name__)

#: Most points (frames x points) in one answer: 250 000 points are ~8 MB of JSON.
MAX_VALUES = 250_000
#: The landmark segments drawn for a marker set (each side's arm, then the torso).
ARM_SEGMENTS = (("shoulder", "elbow"), ("elbow", "wrist"), ("wrist", "hand"))
TORSO_SEGMENTS = (("neck", "head"), ("neck", "chest"), ("chest", "pelvis"))
#: Median distance (m) between the file's wrist and the clip's samples above which the file
#: is taken as changed since ingest (another file, other units, other markers chosen).
MATCH_METRES = 0.01


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Points of a clip over time, in the clip's frame.

    Attributes:
        labels: ``n`` point names.
        edges: segments as pairs of indices into ``labels``.
        times: ``(m,)`` seconds on the clip's time line.
        frames: ``(m, n, 3)`` float64 metres, NaN where a point is missing.
        source: ``"capture"`` or ``"store"``.
        note: one line on what was read (the file, the format) or why the store was used.
        frame: ``"body"`` or ``"world"``, as the clip's.
    """

    labels: tuple[str, ...]
    edges: tuple[tuple[int, int], ...]
    times: NDArray[np.float64]
    frames: NDArray[np.float64]
    source: str
    note: str
    frame: str

    def to_json(self) -> dict[str, Any]:
        frames = [
            [None if not np.all(np.isfinite(p)) else [round(float(v), 5) for v in p] for p in f]
            for f in self.frames
        ]
        return {
            "labels": list(self.labels),
            "edges": [list(e) for e in self.edges],
            "times": [float(t) for t in self.times],
            "frames": frames,
            "source": self.source,
            "note": self.note,
            "frame": self.frame,
        }


def _indices(clip: Clip, max_frames: int, n_points: int) -> NDArray[np.int64]:
    cap = max(2, min(max_frames, MAX_VALUES // max(n_points, 1)))
    return thin(clip.frames, cap)


def clip_skeleton(store: Store, clip: Clip, *, max_frames: int) -> Skeleton:
    """The skeleton of ``clip`` from its capture file if it can be read, else from the store."""
    why = "the capture file is gone"
    path = Path(clip.path)
    if path.is_file():
        try:
            found = _from_capture(store, clip, path, max_frames=max_frames)
        except MdbError as exc:
            found = None
            why = f"the capture file could not be read ({str(exc).splitlines()[0]})"
        if isinstance(found, Skeleton):
            return found
        if isinstance(found, str):
            why = found
    return _from_store(store, clip, max_frames=max_frames, why=why)


# --------------------------------------------------------------------- from the capture


def _read(path: Path) -> Any:
    from mdb.capture import read_capture, read_capture_isolated

    # as ingest reads it: ezc3d can crash on a hostile file, so C3D in a child process
    if path.suffix.lower() == ".c3d":
        return read_capture_isolated(path)
    return read_capture(path)


def _from_capture(store: Store, clip: Clip, path: Path, *, max_frames: int) -> Skeleton | str:
    from mdb.capture import find_landmarks
    from mdb.capture.body import BodyFrame, body_frame

    capture = _read(path)
    if abs(capture.rate - clip.rate) > 1e-6 * clip.rate:
        return f"the capture file no longer matches the clip (its rate is {capture.rate:g} Hz)"
    first = int(round(clip.start_time * capture.rate))
    if first < 0 or first + clip.frames > capture.n_frames:
        return "the capture file no longer matches the clip (it is shorter)"
    side, _ = wrist_side(clip.name)
    positions = capture.positions[first : first + clip.frames]
    labels = list(capture.labels)
    edges: list[tuple[int, int]] = []
    if capture.parents is not None:
        edges = [(p, i) for i, p in enumerate(capture.parents) if p >= 0]
        kind = f"{len(labels)} joints, {len(edges)} bones"
    else:
        extra, edges = _marker_segments(capture, labels)
        if extra:
            positions = np.concatenate(
                [positions, np.stack(extra, axis=1)[first:][: clip.frames]], axis=1
            )
        kind = f"{capture.n_points} markers, {len(edges)} segments between named landmarks"
    marks = find_landmarks(capture, side)
    if not marks.wrist:
        return "the capture file no longer matches the clip (no wrist found in it)"
    wrist = capture.positions[first : first + clip.frames][:, list(marks.wrist.indices)]
    wrist = wrist.mean(axis=1)
    if clip.frame == "body":
        frame = body_frame(capture, marks)
        if not isinstance(frame, BodyFrame):
            return f"no body frame from the capture file ({frame})"
        axes = frame.axes()[first : first + clip.frames]
        origin = frame.shoulder(side)[first : first + clip.frames]
        positions = np.einsum("nij,nkj->nki", axes, positions - origin[:, None, :])
        wrist = np.einsum("nij,nj->ni", axes, wrist - origin)
    # the file must still be what was ingested: its wrist is the clip's path
    off = np.linalg.norm(wrist - store.clip_data(clip.name).samples[:, :3], axis=1)
    off = off[np.isfinite(off)]
    if not len(off) or float(np.median(off)) > MATCH_METRES:
        return "the capture file no longer matches the clip (its wrist is not the clip's path)"
    idx = _indices(clip, max_frames, len(labels))
    return Skeleton(
        labels=tuple(labels),
        edges=tuple(edges),
        times=clip.start_time + idx / clip.rate,
        frames=np.asarray(positions[idx], dtype=np.float64),
        source="capture",
        note=f"read from {path.name} ({capture.format}: {kind})",
        frame=clip.frame,
    )


def _marker_segments(
    capture: Any, labels: list[str]
) -> tuple[list[NDArray[np.float64]], list[tuple[int, int]]]:
    """Points added for landmarks of several markers (``(n_frames, 3)`` each, appended to
    ``labels``) and the segments between the landmarks found on both sides."""
    from mdb.capture import find_landmarks

    extra: list[NDArray[np.float64]] = []
    point_of: dict[tuple[int, ...], int] = {}

    def point(mark: Any) -> int | None:
        if not mark:
            return None
        ids = tuple(int(i) for i in mark.indices)
        if len(ids) == 1:
            return ids[0]
        if ids not in point_of:
            point_of[ids] = len(labels)
            labels.append("+".join(capture.labels[i] for i in ids))
            extra.append(capture.positions[:, list(ids)].mean(axis=1))
        return point_of[ids]

    edges: list[tuple[int, int]] = []
    shoulders = []
    for side in ("R", "L"):
        marks = find_landmarks(capture, side)
        for a, b in (*ARM_SEGMENTS, *(TORSO_SEGMENTS if side == "R" else ())):
            i, j = point(getattr(marks, a)), point(getattr(marks, b))
            if i is not None and j is not None and i != j and (i, j) not in edges:
                edges.append((i, j))
        shoulders.append(point(marks.shoulder))
    if None not in shoulders and shoulders[0] != shoulders[1]:
        edges.append((int(shoulders[0]), int(shoulders[1])))  # type: ignore[arg-type]
    return extra, edges


# ------------------------------------------------------------------------ from the store


def _from_store(store: Store, clip: Clip, *, max_frames: int, why: str) -> Skeleton:
    from mdb.capture.body import other_shoulder_in_body

    data = store.clip_data(clip.name)
    kept = store.track_points(clip.name)
    side, _ = wrist_side(clip.name)
    wrist = data.samples[:, :3]
    series: dict[str, NDArray[np.float64]] = {}
    if clip.frame == "body":
        series["shoulder"] = np.zeros_like(wrist)
        other = other_shoulder_in_body(kept, side, clip.up)
        if other is not None:
            series["other_shoulder"] = other
    else:
        for name in ("shoulder", "other_shoulder"):
            if name in kept:
                series[name] = kept[name]
    if "elbow" in kept:
        series["elbow"] = kept["elbow"]
    series["wrist"] = wrist
    if "hand" in kept:
        series["hand"] = kept["hand"]
    order: tuple[str, ...] = ("other_shoulder", "shoulder", "elbow", "wrist", "hand")
    labels = [n for n in order if n in series]
    chain = [
        ("other_shoulder", "shoulder"),
        ("shoulder", "elbow"),
        ("elbow", "wrist"),
        ("wrist", "hand"),
    ]
    edges = [(labels.index(a), labels.index(b)) for a, b in chain if a in series and b in series]
    positions = np.stack([series[n] for n in labels], axis=1)
    idx = _indices(clip, max_frames, len(labels))
    kept_names = ", ".join(labels)
    return Skeleton(
        labels=tuple(labels),
        edges=tuple(edges),
        times=data.times[idx],
        frames=positions[idx],
        source="store",
        note=f"{why}: the {kept_names} the store keeps with the clip",
        frame=clip.frame,
    )


__all__ = ["MAX_VALUES", "Skeleton", "clip_skeleton"]
