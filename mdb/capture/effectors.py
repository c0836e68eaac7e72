"""From a Capture to the Tracks DPPLA compresses: choose the end-effector, fill short gaps,
split at long ones.

Effector choice: ``markers=`` names the points explicitly (exact label, else ignoring case,
else ignoring a ``Subject:`` prefix; ``"A+B"`` is the midpoint of A and B). Without it, the
first alias of :data:`WRIST_ALIASES` present in the capture is used (a capture with a single
point uses that point). If several subjects carry the alias (``Derrick:RWRA``,
``Other:RWRA``), the first in label order is used.

Gaps: inside a track, a run of missing frames lasting at most ``max_gap`` seconds (frames
missing / rate) is filled by PCHIP interpolation through all valid frames of the part.
PCHIP (piecewise cubic Hermite, shape-preserving) keeps velocity continuous, unlike linear
filling, whose corners DPPLA would mistake for targets, and never overshoots the neighbouring
samples, unlike a cubic spline. Longer gaps split the track into parts; leading and trailing
gaps are trimmed; parts shorter than :data:`MIN_PART_FRAMES` frames are dropped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mdb.capture.base import Capture, Track
from mdb.errors import InvalidInputError, TrackError

#: Parts with fewer frames than this are dropped.
MIN_PART_FRAMES = 2

#: Right-wrist aliases, most preferred first; each entry's points are averaged (a midpoint).
#: Matching ignores case and any ``Subject:`` prefix. The left aliases mirror them.
WRIST_ALIASES: tuple[tuple[str, ...], ...] = (
    ("RWRA", "RWRB"),
    ("R.Wrist.Rad", "R.Wrist.Ulna"),
    ("R.Wrist.Rad", "R.Wrist.Uln"),
    ("RWRI",),
    ("RWR",),
    ("RWRA",),
    ("RWRB",),
    ("R.Wrist",),
    ("R.Wrist.Rad",),
    ("R.Wrist.Ulna",),
    ("R_Wrist",),
    ("RWrist",),
    ("RightWrist",),
    ("Right_Wrist",),
    ("RightHand",),
    ("RHand",),
    ("R_Hand",),
)

_MAX_LISTED = 12


def _mirror(name: str) -> str:
    """The left-side name of a right-side alias."""
    if name.startswith("Right"):
        return "Left" + name[5:]
    return "L" + name[1:]


LEFT_WRIST_ALIASES: tuple[tuple[str, ...], ...] = tuple(
    tuple(_mirror(n) for n in entry) for entry in WRIST_ALIASES
)


def _bare(label: str) -> str:
    return label.rsplit(":", 1)[-1].strip().lower()


def _label_list(capture: Capture) -> str:
    shown = list(capture.labels[:_MAX_LISTED])
    more = len(capture.labels) - len(shown)
    return ", ".join(shown) + (f", ... ({more} more)" if more > 0 else "")


def _find(capture: Capture, name: str) -> int | None:
    """Index of ``name`` in the capture: exact, else case-insensitive, else without prefix."""
    labels = capture.labels
    if name in labels:
        return labels.index(name)
    low = name.lower()
    for i, lab in enumerate(labels):
        if lab.lower() == low:
            return i
    bare = _bare(name)
    for i, lab in enumerate(labels):
        if _bare(lab) == bare:
            return i
    return None


def _resolve_marker(capture: Capture, spec: str) -> tuple[str, list[int]]:
    """``(point name, indices to average)`` for one ``markers=`` item, or raise TrackError."""
    indices = []
    for part in spec.split("+"):
        index = _find(capture, part.strip())
        if index is None:
            raise TrackError(
                f"no marker {part.strip()!r} in {capture.path.name}; "
                f"markers: {_label_list(capture)}"
            )
        indices.append(index)
    return "+".join(capture.labels[i] for i in indices), indices


def _resolve_alias(
    capture: Capture, aliases: tuple[tuple[str, ...], ...], side: str
) -> tuple[str, list[int]]:
    bare = [_bare(lab) for lab in capture.labels]
    for entry in aliases:
        try:
            indices = [bare.index(name.lower()) for name in entry]
        except ValueError:
            continue
        return "+".join(capture.labels[i] for i in indices), indices
    tried = ", ".join("+".join(e) for e in aliases[:6])
    raise TrackError(
        f"no {side} wrist marker in {capture.path.name} (tried {tried}, ...); "
        f"markers: {_label_list(capture)}; choose with markers="
    )


def _point_samples(capture: Capture, indices: list[int]) -> NDArray[np.float64]:
    """``(n_frames, 3)`` mean of the given points, NaN where any of them is missing."""
    return np.asarray(capture.positions[:, indices, :].mean(axis=1), dtype=np.float64)


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Half-open ``(start, stop)`` runs where ``mask`` is True."""
    padded = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def split_and_fill(
    samples: NDArray[np.float64], times: NDArray[np.float64], rate: float, max_gap: float
) -> list[tuple[int, NDArray[np.float64], NDArray[np.bool_]]]:
    """Cut a sampled trajectory into gap-free parts.

    Args:
        samples: ``(n, p)`` values, NaN rows (any NaN) are missing frames.
        times: ``(n,)`` seconds.
        rate: frame rate, Hz.
        max_gap: longest gap (seconds of missing frames) that is filled.

    Returns:
        ``(start, values, filled)`` per part: the first frame index, ``(k, p)`` values without
        NaN and the ``(k,)`` mask of interpolated frames.
    """
    valid: NDArray[np.bool_] = np.asarray(np.isfinite(samples).all(axis=1), dtype=bool)
    parts: list[tuple[int, NDArray[np.float64], NDArray[np.bool_]]] = []
    good_runs = _runs(valid)
    if not good_runs:
        return parts
    # Group valid runs whose separating gaps are short enough to fill.
    groups: list[list[tuple[int, int]]] = [[good_runs[0]]]
    for run in good_runs[1:]:
        missing = run[0] - groups[-1][-1][1]
        if missing / rate <= max_gap:
            groups[-1].append(run)
        else:
            groups.append([run])
    for group in groups:
        start, stop = group[0][0], group[-1][1]
        if stop - start < MIN_PART_FRAMES:
            continue
        values = samples[start:stop].copy()
        ok = valid[start:stop]
        filled = ~ok
        if filled.any():
            t = times[start:stop]
            if ok.sum() >= 2:
                from scipy.interpolate import PchipInterpolator  # 0.45 s to import: only here

                interp = PchipInterpolator(t[ok], values[ok], axis=0)
                values[filled] = interp(t[filled])
            else:  # pragma: no cover - a group always has two valid ends
                values[filled] = values[ok][0]
        parts.append((start, values, filled))
    return parts


def _tracks_for(
    capture: Capture,
    name_suffix: str,
    points: tuple[str, ...],
    samples: NDArray[np.float64],
    max_gap: float,
) -> list[Track]:
    parts = split_and_fill(samples, capture.times, capture.rate, max_gap)
    if not parts:
        raise TrackError(
            f"no usable frames of {'+'.join(points) or 'the effector'} in {capture.path.name} "
            f"(all {capture.n_frames} frames are gaps, or no {MIN_PART_FRAMES} in a row)"
        )
    tracks = []
    for k, (start, values, filled) in enumerate(parts, start=1):
        suffix = name_suffix + (f".part{k}" if len(parts) > 1 else "")
        tracks.append(
            Track(
                suffix=suffix,
                points=points,
                rate=capture.rate,
                start_frame=start,
                times=capture.times[start : start + values.shape[0]].copy(),
                samples=values,
                filled=filled,
            )
        )
    return tracks


def extract_tracks(
    capture: Capture,
    *,
    markers: Sequence[str] | None = None,
    effector: str = "right",
    max_gap: float = 0.1,
) -> list[Track]:
    """Build the tracks of a capture (see the module docstring for the rules).

    Args:
        capture: the capture.
        markers: points to stack into the columns, ``m`` of them (``"A+B"`` is a midpoint);
            None chooses the wrist by alias.
        effector: ``"right"``, ``"left"`` or ``"both"`` (two tracks, suffixes ``.R``, ``.L``);
            ignored when ``markers`` is given.
        max_gap: gaps up to this long (seconds) are filled by PCHIP, longer ones split.

    Returns:
        Tracks with ``samples`` ``(n, 3 * m)`` in metres, no NaN, and their ``filled`` masks.

    Raises:
        TrackError: a marker is missing (the message lists the capture's markers), or no
            frame is usable.
        InvalidInputError: an unknown ``effector`` or a negative ``max_gap``.
    """
    if not max_gap >= 0.0:
        raise InvalidInputError(f"max_gap must be >= 0 seconds, not {max_gap!r}")
    if effector not in ("right", "left", "both"):
        raise InvalidInputError(f"effector must be 'right', 'left' or 'both', not {effector!r}")
    if markers is not None:
        if isinstance(markers, str):
            markers = [markers]
        if not markers:
            raise InvalidInputError("markers= is empty")
        resolved = [_resolve_marker(capture, m) for m in markers]
        samples = np.concatenate([_point_samples(capture, ix) for _, ix in resolved], axis=1)
        return _tracks_for(capture, "", tuple(n for n, _ in resolved), samples, max_gap)
    if capture.n_points == 1:
        return _tracks_for(capture, "", capture.labels, _point_samples(capture, [0]), max_gap)
    sides = {"right": [("", WRIST_ALIASES, "right")], "left": [("", LEFT_WRIST_ALIASES, "left")]}
    sides["both"] = [(".R", WRIST_ALIASES, "right"), (".L", LEFT_WRIST_ALIASES, "left")]
    tracks: list[Track] = []
    for suffix, aliases, side in sides[effector]:
        name, indices = _resolve_alias(capture, aliases, side)
        tracks += _tracks_for(capture, suffix, (name,), _point_samples(capture, indices), max_gap)
    return tracks
