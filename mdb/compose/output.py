"""Writing a composition: JSON, CSV or C3D files, and new clips in the store."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.compose.records import Composition
from mdb.errors import InvalidInputError, MdbError
from mdb.retrieval.descriptors import stored_options
from mdb.targets import path_at

if TYPE_CHECKING:
    from mdb.store import Clip, Store

#: The point label of a one-wrist composition in CSV and C3D files.
LABEL = "composed"
#: The point labels of a two-wrist composition: a subject prefix and the wrist markers that
#: ``mdb ingest --effector both`` finds (``RWR``, ``LWR``).
SIDE_LABELS = {"R": f"{LABEL}:RWR", "L": f"{LABEL}:LWR"}
SUFFIXES = (".json", ".csv", ".c3d")


def labels(comp: Composition) -> list[str]:
    """The point label of each side in files: ``["composed"]`` for one wrist, else
    ``["composed:RWR", "composed:LWR"]``."""
    if len(comp.sides) == 1:
        return [LABEL]
    return [SIDE_LABELS[s.side] for s in comp.sides]


def on_grid(
    comp: Composition, rate: float | None = None, *, side: str | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """One side of the composition as frames: targets moved to their nearest frame, the path
    between them.

    Args:
        comp: the composition.
        rate: frames per second (default: the composition's rate).
        side: ``"R"`` or ``"L"`` (default: the first side). Every side has the same frames.

    Returns:
        ``times`` ``(n,)`` seconds from 0, ``samples`` ``(n, 3)`` metres (the piecewise-linear
        path through the moved targets) and ``frames`` ``(K',)`` int64, the target frames,
        increasing, first 0 and last ``n - 1``; targets that fall on a frame already taken
        are dropped, each kept target's position is exact (``samples[frames]``).
    """
    r = comp.rate if rate is None else float(rate)
    t_all, coords_all = comp.path(side)
    t0 = float(comp.times[0])
    n = int(round((float(comp.times[-1]) - t0) * r)) + 1
    times = np.arange(n, dtype=np.float64) / r
    frames = np.clip(np.rint((t_all - t0) * r).astype(np.int64), 0, n - 1)
    frames[-1] = n - 1
    keep = np.concatenate([[True], np.diff(frames) > 0])
    frames, coords = frames[keep], coords_all[keep]
    samples = path_at(times[frames], coords, times)
    return times, samples, frames


def grid_samples(comp: Composition) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Every side on the output frames: ``(n,)`` seconds and ``(n, sides, 3)`` metres."""
    times = on_grid(comp)[0]
    samples = np.stack([on_grid(comp, side=s.side)[1] for s in comp.sides], axis=1)
    return times, samples


def write_json(comp: Composition, path: Path) -> None:
    """The summary and every side's targets (``schemas/compose.schema.json``)."""
    path.write_text(json.dumps(comp.to_json(with_targets=True), indent=2) + "\n")


def write_csv(comp: Composition, path: Path) -> None:
    """``time,<label>_x,<label>_y,<label>_z`` per side: the path at the output rate, mm."""
    times, samples = grid_samples(comp)
    table = np.column_stack([times, samples.reshape(len(times), -1) * 1000.0])
    header = ",".join(["time"] + [f"{lab}_{a}" for lab in labels(comp) for a in "xyz"])
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.6f")


def write_c3d(comp: Composition, path: Path) -> None:
    """One point per side (:func:`labels`) at the output rate, millimetres."""
    _, samples = grid_samples(comp)
    names = labels(comp)
    try:
        _write_c3d_points(str(path), samples, comp.rate, names)
    except TypeError:
        # ezc3d's SWIG vector types clash with faiss's when faiss was imported first (as a
        # like: item does); a fresh Python has no faiss
        import subprocess
        import sys
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            data = Path(tmp) / "samples.npy"
            np.save(data, samples)
            code = (
                "import sys, numpy; from mdb.compose.output import _write_c3d_points; "
                "_write_c3d_points(sys.argv[1], numpy.load(sys.argv[2]), float(sys.argv[3]), "
                "sys.argv[4].split(','))"
            )
            done = subprocess.run(
                [
                    sys.executable,
                    "-c",
                    code,
                    str(path),
                    str(data),
                    repr(comp.rate),
                    ",".join(names),
                ],
                capture_output=True,
                text=True,
            )
        if done.returncode != 0:
            lines = done.stderr.strip().splitlines() or ["unknown error"]
            raise MdbError(f"could not write {path}: {lines[-1]}") from None


def _write_c3d_points(
    path: str, samples: NDArray[np.float64], rate: float, names: list[str]
) -> None:
    """``samples``: ``(n, m, 3)`` metres, one point per name."""
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(names)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    n, m, _ = samples.shape
    points = np.ones((4, m, n))
    points[:3] = np.transpose(samples, (2, 1, 0)) * 1000.0
    c["data"]["points"] = points
    try:
        c.write(path)
    except (OSError, RuntimeError) as exc:
        raise MdbError(f"could not write {path}: {exc}") from None


def write(comp: Composition, path: Path) -> None:
    """Write ``comp`` to ``path`` in the format its suffix names (.json, .csv, .c3d)."""
    writers = {".json": write_json, ".csv": write_csv, ".c3d": write_c3d}
    writer = writers.get(path.suffix.lower())
    if writer is None:
        raise InvalidInputError(
            f"{path}: unknown output format {path.suffix!r}; choose {', '.join(SUFFIXES)}"
        )
    try:
        writer(comp, path)
    except OSError as exc:
        raise MdbError(f"could not write {path}: {exc.strerror or exc}") from None


def content_hash(comp: Composition) -> str:
    """SHA-256 of every side's target times and positions (little-endian float64)."""
    h = hashlib.sha256()
    for s in comp.sides:
        h.update(np.ascontiguousarray(s.times, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(s.coords, dtype="<f8").tobytes())
    return h.hexdigest()


def saved_names(comp: Composition, name: str) -> list[str]:
    """The clips :func:`save` writes: ``[NAME]`` for one wrist, ``[NAME.R, NAME.L]`` for two."""
    if len(comp.sides) == 1:
        return [name]
    return [f"{name}.{s.side}" for s in comp.sides]


def save(store: Store, comp: Composition, name: str) -> Clip:
    """Store ``comp`` (capture path ``composed:NAME``) and refresh the index: one clip
    ``NAME``, or for two wrists ``NAME.R`` and ``NAME.L``.

    The samples are :func:`on_grid`'s path at the output rate; the targets are the
    composition's, each at its nearest frame. Saving again under the same name replaces it.

    Returns:
        The (first) stored clip.

    Raises:
        StoreError: a clip name is taken by a clip that is not a composition of that name.
    """
    from mdb.retrieval import index
    from mdb.retrieval.descriptors import track_descriptors
    from mdb.store import CaptureInfo, TrackRecord

    if not name or name != name.strip():
        raise InvalidInputError(f"{name!r} is not a usable clip name")
    options = stored_options(store)
    records: list[TrackRecord] = []
    for s in comp.sides:
        times, samples, frames = on_grid(comp, side=s.side)
        records.append(
            TrackRecord(
                suffix="" if len(comp.sides) == 1 else f".{s.side}",
                points=(labels(comp)[len(records)],),
                start_frame=0,
                rate=comp.rate,
                start_time=0.0,
                samples=samples,
                filled=np.zeros(times.shape[0], dtype=bool),
                indices=frames,
                compression=None,
                tolerance=None,
                band=0,
                sse=0.0,
                solver="compose",
                descriptors=track_descriptors(times[frames], samples[frames], options),
                frame="body" if comp.placement == "body" else "world",
                frame_note="composed of body-frame pieces" if comp.placement == "body" else "",
            )
        )
    info = CaptureInfo(
        path=f"composed:{name}",
        sha256=content_hash(comp),
        size=int(sum(s.times.nbytes + s.coords.nbytes for s in comp.sides)),
        format="composed",
        rate=comp.rate,
        frames=int(records[0].samples.shape[0]),
        points=len(comp.sides),
        units="m",
        notes=(f"composed from {' '.join(comp.items)}",),
        vertical=comp.up,
    )
    store.write_capture(info, name, records)
    index.refresh(store)
    return store.clip(saved_names(comp, name)[0])
