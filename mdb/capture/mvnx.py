"""Xsens MVNX (``.mvnx``): the XML export of MVN, with segment positions already computed.

Read: the subject's ``frameRate``, the segment labels (``Pelvis``, ``T8``, ``RightUpperArm``,
``RightHand``...) in ``id`` order, and the ``<position>`` of every ``type="normal"`` frame (three
values per segment, metres, z up); the calibration frames (``identity``, ``tpose``...) are
skipped. A segment's position is its origin, the joint it hangs from: ``RightHand`` is at the
wrist, ``RightForeArm`` at the elbow, ``RightUpperArm`` at the shoulder. ``Capture.parents``
comes from the ``<joints>`` (``connector1`` is the parent segment of ``connector2``). Times from
the frames' ``time`` (ms). The XML is parsed incrementally (frames are not kept as elements);
files above :data:`MAX_MVNX_BYTES` are refused; entity declarations are refused (no XML bombs).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    build_capture,
    check_frame_count,
    check_rate,
    checked_unit,
    fail,
    file_size,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register
from mdb.capture.tables import rate_from_times

#: MVNX files larger than this are refused (an hour at 240 Hz is about 2 GB).
MAX_MVNX_BYTES = 4 << 30


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_mvnx(  # noqa: C901, PLR0915 - the XML is walked once, element by element
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read the segment positions of an MVNX file (module docstring).

    Returns:
        A Capture with ``positions`` ``(n_frames, n_segments, 3)`` metres and ``parents``.
    """
    size = file_size(path, display)
    if size > MAX_MVNX_BYTES:
        raise fail(display, f"MVNX of {size} bytes is above the {MAX_MVNX_BYTES}-byte limit")
    with path.open("rb") as f:
        if b"<!ENTITY" in f.read(65536):
            raise fail(display, "MVNX declares XML entities: refused")
    segments: list[tuple[int, str]] = []
    joints: list[tuple[str, str]] = []
    frames: list[np.ndarray] = []
    times: list[float] = []
    file_rate: float | None = None
    frame_type = ""
    frame_time = 0.0
    connectors: dict[str, str] = {}
    try:
        for event, elem in ET.iterparse(path, events=("start", "end")):
            tag = _local(elem.tag)
            if event == "start":
                if tag == "subject" and elem.get("frameRate"):
                    file_rate = float(elem.get("frameRate", "0"))
                elif tag == "frame":
                    frame_type = elem.get("type", "normal")
                    frame_time = float(elem.get("time", "nan"))
                continue
            if tag == "segment" and elem.get("label"):
                segments.append((int(elem.get("id", len(segments) + 1)), elem.get("label", "")))
                elem.clear()
            elif tag in ("connector1", "connector2"):
                connectors[tag] = (elem.text or "").split("/", 1)[0].strip()
            elif tag == "joint":
                if "connector1" in connectors and "connector2" in connectors:
                    joints.append((connectors["connector1"], connectors["connector2"]))
                connectors = {}
                elem.clear()
            elif tag == "position" and frame_type == "normal":
                frames.append(np.array((elem.text or "").split(), dtype=np.float64))
                times.append(frame_time / 1000.0)
                if len(frames) > max_frames:
                    check_frame_count(display, len(frames), max_frames)
            elif tag == "frame":
                elem.clear()
    except ET.ParseError as exc:
        raise fail(display, f"is not well-formed MVNX XML ({exc})") from None
    except ValueError:
        raise fail(display, "MVNX holds a value that is not a number") from None
    if not segments:
        raise fail(display, "MVNX has no <segments>")
    if not frames:
        raise fail(display, "MVNX has no normal frames with segment positions")
    segments.sort()
    labels = tuple(label for _, label in segments)
    n_seg = len(labels)
    bad = next((i for i, f in enumerate(frames) if f.size < 3 * n_seg), None)
    if bad is not None:
        raise fail(display, f"frame {bad}: {frames[bad].size} position values, not 3 x {n_seg}")
    raw = np.stack([f[: 3 * n_seg] for f in frames]).reshape(len(frames), n_seg, 3)
    index = {label: i for i, label in enumerate(labels)}
    parents = [-1] * n_seg
    for parent, child in joints:
        if parent in index and child in index and parents[index[child]] < 0:
            parents[index[child]] = index[parent]
    t = np.asarray(times)
    notes: list[str] = []
    if rate is not None:
        frame_rate = check_rate(display, rate)
    elif file_rate:
        frame_rate = check_rate(display, file_rate)
    else:
        guessed = rate_from_times(t)
        if guessed is None:
            raise fail(display, "MVNX states no frameRate and its times do not increase")
        frame_rate = guessed
    unit = checked_unit(display, units) if units is not None else "m"
    good = np.isfinite(t).all() and (len(t) < 2 or (np.diff(t) > 0).all())
    return build_capture(
        path=path,
        fmt="mvnx",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=np.zeros(raw.shape[:2], dtype=bool),
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=notes,
        times=(t - t[0]) if good else None,
        parents=parents,
    )


register(FunctionReader("mvnx", (".mvnx",), read_mvnx))
