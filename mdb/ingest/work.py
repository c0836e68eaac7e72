"""One file's work, done in a worker: read the capture, pick its tracks, compress and
describe each (or say, in one line naming the file, why not)."""

from __future__ import annotations

import logging
from pathlib import Path

from mdb.errors import MdbError, one_line
from mdb.ingest.options import IngestOptions
from mdb.retrieval.descriptors import DescriptorOptions
from mdb.store import CaptureInfo, TrackRecord
from mdb.targets import TargetPath, target_times

log = logging.getLogger(__name__)


def process_file(
    path: str,
    sha256: str,
    size: int,
    options: IngestOptions,
    describe: DescriptorOptions | None = None,
) -> tuple[CaptureInfo, list[TrackRecord]]:
    """Read one capture, pick its tracks, compress and describe each: runs in a worker."""
    from mdb.capture import extract_tracks, read_capture, read_capture_isolated, vertical_axis
    from mdb.retrieval.descriptors import track_descriptors

    p = Path(path)
    # ezc3d can crash the process on hostile files: parse C3D in a child of the worker
    reader = read_capture_isolated if p.suffix.lower() == ".c3d" else read_capture
    capture = reader(p, units=options.units, rate=options.frame_rate, max_frames=options.max_frames)
    tracks = extract_tracks(
        capture,
        markers=list(options.markers) or None,
        effector=options.effector,
        max_gap=options.max_gap,
        frame=options.frame,
    )
    records = []
    for tr in tracks:
        a = options.approximate(tr.samples)
        times = target_times(float(tr.times[0]), a.indices, tr.rate)
        records.append(
            TrackRecord(
                suffix=tr.suffix,
                points=tr.points,
                start_frame=tr.start_frame,
                rate=tr.rate,
                start_time=float(tr.times[0]),
                samples=tr.samples,
                filled=tr.filled,
                indices=a.indices,
                compression=None if options.tolerance is not None else options.rate,
                tolerance=options.tolerance,
                band=a.band,
                sse=a.sse,
                solver=a.solver,
                descriptors=track_descriptors(times, a.points, describe),
                found=tr.found,
                frame=tr.frame,
                frame_note=tr.frame_note,
                up=tr.up,
                extras=tr.extras,
            )
        )
    info = CaptureInfo(
        path=path,
        sha256=sha256,
        size=size,
        format=capture.format,
        rate=capture.rate,
        frames=capture.n_frames,
        points=capture.n_points,
        units=capture.units,
        notes=capture.notes,
        vertical=tracks[0].up[-1:] or vertical_axis(capture),
        options=options.fingerprint(),
    )
    return info, records


def read_targets(path: Path, options: IngestOptions) -> TargetPath:
    """The targets of a capture file's first track, made exactly as :func:`mdb.ingest.ingest` would
    make them with ``options``; nothing is stored (``mdb query --file``).

    Raises:
        MdbError: the file cannot be read or has no track (one line, naming the file).
    """
    _, records = process_file(str(path), "", 0, options)
    tr = records[0]
    return TargetPath(target_times(tr.start_time, tr.indices, tr.rate), tr.samples[tr.indices])


def safe_process(
    path: str,
    sha256: str,
    size: int,
    options: IngestOptions,
    describe: DescriptorOptions | None = None,
) -> tuple[CaptureInfo, list[TrackRecord]] | str:
    """``process_file``, with any failure turned into a one-line message naming the file."""
    try:
        return process_file(path, sha256, size, options, describe)
    except MdbError as exc:
        msg = one_line(exc)
        return msg if path in msg or Path(path).name in msg else f"{path}: {msg}"
    except MemoryError:
        return f"{path}: out of memory while reading"
    except Exception as exc:  # an unexpected reader bug must not stop the ingest
        log.exception("unexpected error on %s", path)
        return f"{path}: unexpected {type(exc).__name__}: {one_line(exc)}"
