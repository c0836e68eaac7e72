"""Writing a composition: JSON, CSV or C3D files, and a new clip in the store."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.compose.core import Composition
from mdb.descriptors import path_at
from mdb.errors import InvalidInputError, MdbError

if TYPE_CHECKING:
    from mdb.store import Clip, Store

#: The point label in CSV and C3D files.
LABEL = "composed"
SUFFIXES = (".json", ".csv", ".c3d")


def on_grid(
    comp: Composition, rate: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The composition as frames: targets moved to their nearest frame, the path between them.

    Args:
        comp: the composition.
        rate: frames per second (default: the composition's rate).

    Returns:
        ``times`` ``(n,)`` seconds from 0, ``samples`` ``(n, 3)`` metres (the piecewise-linear
        path through the moved targets) and ``frames`` ``(K',)`` int64, the target frames,
        increasing, first 0 and last ``n - 1``; targets that fall on a frame already taken
        are dropped, each kept target's position is exact (``samples[frames]``).
    """
    r = comp.rate if rate is None else float(rate)
    t0 = float(comp.times[0])
    n = int(round((float(comp.times[-1]) - t0) * r)) + 1
    times = np.arange(n, dtype=np.float64) / r
    frames = np.clip(np.rint((comp.times - t0) * r).astype(np.int64), 0, n - 1)
    frames[-1] = n - 1
    keep = np.concatenate([[True], np.diff(frames) > 0])
    frames, coords = frames[keep], comp.coords[keep]
    samples = path_at(times[frames], coords, times)
    return times, samples, frames


def write_json(comp: Composition, path: Path) -> None:
    """The summary and every target (``schemas/compose.schema.json``)."""
    path.write_text(json.dumps(comp.to_json(with_targets=True), indent=2) + "\n")


def write_csv(comp: Composition, path: Path) -> None:
    """``time,composed_x,composed_y,composed_z``: the path at the output rate, millimetres."""
    times, samples, _ = on_grid(comp)
    table = np.column_stack([times, samples * 1000.0])
    header = f"time,{LABEL}_x,{LABEL}_y,{LABEL}_z"
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.6f")


def write_c3d(comp: Composition, path: Path) -> None:
    """One point, ``composed``, at the output rate, millimetres."""
    _, samples, _ = on_grid(comp)
    try:
        _write_c3d_points(str(path), samples, comp.rate)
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
                "_write_c3d_points(sys.argv[1], numpy.load(sys.argv[2]), float(sys.argv[3]))"
            )
            done = subprocess.run(
                [sys.executable, "-c", code, str(path), str(data), repr(comp.rate)],
                capture_output=True,
                text=True,
            )
        if done.returncode != 0:
            lines = done.stderr.strip().splitlines() or ["unknown error"]
            raise MdbError(f"could not write {path}: {lines[-1]}") from None


def _write_c3d_points(path: str, samples: NDArray[np.float64], rate: float) -> None:
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = [LABEL]
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points = np.ones((4, 1, samples.shape[0]))
    points[:3, 0, :] = samples.T * 1000.0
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
    """SHA-256 of the target times and positions (little-endian float64)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(comp.times, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(comp.coords, dtype="<f8").tobytes())
    return h.hexdigest()


def save(store: Store, comp: Composition, name: str) -> Clip:
    """Store ``comp`` as clip ``name`` (capture path ``composed:NAME``) and refresh the index.

    The samples are :func:`on_grid`'s path at the output rate; the targets are the
    composition's, each at its nearest frame. Saving again under the same name replaces it.

    Raises:
        StoreError: ``name`` is taken by a clip that is not a composition of that name.
    """
    from mdb import index
    from mdb.descriptors import track_descriptors
    from mdb.store import CaptureInfo, TrackRecord

    if not name or name != name.strip():
        raise InvalidInputError(f"{name!r} is not a usable clip name")
    times, samples, frames = on_grid(comp)
    info = CaptureInfo(
        path=f"composed:{name}",
        sha256=content_hash(comp),
        size=int(comp.times.nbytes + comp.coords.nbytes),
        format="composed",
        rate=comp.rate,
        frames=int(times.shape[0]),
        points=1,
        units="m",
        notes=(f"composed from {' '.join(comp.items)}",),
    )
    track = TrackRecord(
        suffix="",
        points=(LABEL,),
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
        descriptors=track_descriptors(times[frames], samples[frames], store.descriptor_options()),
    )
    store.write_capture(info, name, [track])
    index.refresh(store)
    return store.clip(name)
