"""Helpers shared by the readers: unit names, the unit guess, resource limits, building a
:class:`~mdb.capture.base.Capture` from raw arrays."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mdb.capture.base import Capture
from mdb.errors import CaptureError

#: Ceiling on the frames of one capture; readers accept ``max_frames=`` to change it.
MAX_FRAMES = 2_000_000

#: Metres per unit, for the units a reader understands. ``"cmu"`` is the CMU BVH unit
#: (1/0.45 inch, see http://mocap.cs.cmu.edu/faqs.php).
UNIT_SCALE: dict[str, float] = {
    "mm": 1e-3,
    "cm": 1e-2,
    "m": 1.0,
    "in": 0.0254,
    "cmu": 0.0254 / 0.45,
}

# Bounding-box diagonal (file units) below which data is taken as metres; see guess_units.
_METRES_BELOW = 50.0
# Points (rows of coordinates) that guess_units looks at, at most.
_GUESS_SAMPLE = 100_000


def all_xyz(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``mask[..., 0] & mask[..., 1] & mask[..., 2]``: numpy's ``all(axis=-1)`` over an axis
    of 3 is ten times slower."""
    out: NDArray[np.bool_] = mask[..., 0] & mask[..., 1] & mask[..., 2]
    return out


def fail(display: str, message: str) -> CaptureError:
    """Return a one-line :class:`CaptureError` that starts with the path as the caller gave it."""
    text = " ".join(f"{display}: {message}".split())
    return CaptureError(text)


def normalise_unit(text: str) -> str | None:
    """Map a unit string from a file or a caller to a key of :data:`UNIT_SCALE`.

    Accepts the usual spellings and truncations ("millimeters", "mete", "Meters", "inch");
    returns None when the text names no length unit.
    """
    t = text.strip().lower().rstrip(".")
    if not t:
        return None
    if t in UNIT_SCALE:
        return t
    if t.startswith(("milli", "mm")):
        return "mm"
    if t.startswith(("centi", "cm")):
        return "cm"
    if t.startswith(("inch", "in")):
        return "in"
    if t.startswith(("met", "mèt")):
        return "m"
    return None


def checked_unit(display: str, units: str) -> str:
    """Normalise a caller's ``units=`` argument, or raise a CaptureError listing the choices."""
    unit = normalise_unit(units)
    if unit is None:
        choices = ", ".join(UNIT_SCALE)
        raise fail(display, f"unknown units {units!r}; choose one of {choices}")
    return unit


def guess_units(positions: NDArray[np.float64]) -> tuple[str, str]:
    """Guess whether raw positions are millimetres or metres from their spread.

    The rule: take the diagonal of the bounding box of all finite coordinates (between the 1st
    and 99th percentile on each axis, so that one wild point does not decide). A capture volume
    spans 0.2 m to 20 m, so a diagonal under 50 means metres, otherwise millimetres. Centimetres
    are never guessed (their range overlaps both); pass ``units="cm"`` for such files.

    Args:
        positions: ``(n_frames, n_points, 3)`` raw coordinates, NaN at gaps.

    Returns:
        ``(unit, note)``: the guessed unit and a sentence for ``Capture.notes``.
    """
    n_rows = math.prod(positions.shape[:-1])
    step = n_rows // _GUESS_SAMPLE if n_rows > _GUESS_SAMPLE else 1  # an even sample decides
    if positions.ndim == 3 and not positions.flags.c_contiguous:  # a view: no whole copy
        index = np.arange(0, n_rows, step)
        flat = positions[index // positions.shape[1], index % positions.shape[1]]
    else:
        flat = positions.reshape(-1, 3)[::step]
    flat = flat[all_xyz(np.isfinite(flat))]
    if flat.shape[0] == 0:
        return "mm", "units unknown and no valid data; assumed mm"
    lo = np.percentile(flat, 1.0, axis=0)
    hi = np.percentile(flat, 99.0, axis=0)
    diag = float(np.linalg.norm(hi - lo))
    if diag == 0.0:
        diag = float(np.abs(flat).max())
    unit = "m" if diag < _METRES_BELOW else "mm"
    return unit, f"units guessed as {unit} from the data spread ({diag:.3g} file units)"


def check_frame_count(display: str, n_frames: int, max_frames: int) -> None:
    """Raise a CaptureError when a capture has more frames than ``max_frames`` allows."""
    if n_frames > max_frames:
        raise fail(
            display,
            f"{n_frames} frames is more than the limit of {max_frames} (max_frames=)",
        )


def check_rate(display: str, rate: float) -> float:
    """Return ``rate`` as float, or raise if it is not a positive finite number of Hz."""
    if not (math.isfinite(rate) and rate > 0.0):
        raise fail(display, f"frame rate {rate!r} Hz is not positive; pass rate= to set it")
    return float(rate)


def unique_labels(labels: Sequence[str], n_points: int) -> tuple[tuple[str, ...], list[str]]:
    """Make ``n_points`` usable labels: pad missing or empty ones with ``P<i>``, suffix
    duplicates with ``#2``, ``#3``...; return the labels and notes on what was changed."""
    out: list[str] = []
    notes: list[str] = []
    seen: dict[str, int] = {}
    padded = 0
    dupes = 0
    for i in range(n_points):
        label = labels[i].strip() if i < len(labels) else ""
        if not label:
            label = f"P{i + 1}"
            padded += 1
        if label in seen:
            seen[label] += 1
            label = f"{label}#{seen[label]}"
            dupes += 1
        seen.setdefault(label, 1)
        out.append(label)
    if padded:
        notes.append(f"{padded} unnamed points labelled P<i>")
    if dupes:
        notes.append(f"{dupes} duplicate labels suffixed with #<n>")
    return tuple(out), notes


def build_capture(
    *,
    path: Path,
    fmt: str,
    rate: float,
    labels: tuple[str, ...],
    raw: NDArray[np.float64],
    gaps: NDArray[np.bool_],
    scale: float,
    units: str,
    notes: Sequence[str],
    times: NDArray[np.float64] | None = None,
    parents: Sequence[int] | None = None,
) -> Capture:
    """Scale raw positions to metres, put NaN at the gaps and wrap everything in a Capture.

    Args:
        raw: ``(n_frames, n_points, 3)`` coordinates in the file's units; an array that owns
            its float64 data becomes the positions (scaled and NaN-filled in place), else it
            is copied (a view, e.g. of a reader's table, in the same pass).
        gaps: ``(n_frames, n_points)`` True where a point is missing; non-finite values are
            added to it here.
        scale: metres per file unit.
        times: ``(n_frames,)`` seconds from the first frame; default ``arange(n) / rate``.
        parents: skeleton formats: each point's parent point index, -1 for a root.
    """
    from mdb.capture import small

    own = raw.dtype == np.float64 and raw.flags.owndata and raw.flags.writeable
    fits = raw.ndim == 3 and gaps.shape == raw.shape[:2] and gaps.dtype == bool
    if raw.dtype == np.float64 and fits and small.compiled_loaded():
        from mdb.capture._kernels import finish_positions

        # the same values as below, in one pass over the points (a view copied as it goes)
        positions = raw if own else np.empty(raw.shape)
        found = np.empty(gaps.shape, dtype=bool)
        finish_positions(raw, gaps, scale, found, positions, not own)
        gaps = found
    else:
        gaps = gaps | ~all_xyz(np.isfinite(raw))
        if own:
            positions = raw  # no copy: a reader's own array, not a view of something kept
            if scale != 1.0:
                positions *= scale
        else:
            positions = raw * scale
        np.copyto(positions, np.nan, where=gaps[..., None])  # faster than positions[gaps] = nan
    if gaps.all():
        notes = [*notes, "every point is a gap in every frame"]
    if times is None:
        times = np.arange(raw.shape[0], dtype=np.float64) / rate
    return Capture(
        name=path.stem,
        path=path,
        format=fmt,
        rate=float(rate),
        times=times,
        labels=labels,
        positions=positions,
        gaps=gaps,
        units=units,
        notes=tuple(notes),
        parents=None if parents is None else tuple(parents),
    )


def resolve_units(
    display: str,
    declared: str | None,
    requested: str | None,
    raw: NDArray[np.float64],
    *,
    what: str = "the file",
) -> tuple[str, list[str]]:
    """Decide the unit of raw positions: the caller's ``units=`` wins, then the unit the file
    declares, then :func:`guess_units`. Returns the unit and notes explaining the choice."""
    notes: list[str] = []
    if requested is not None:
        unit = checked_unit(display, requested)
        if declared is not None and normalise_unit(declared) not in (None, unit):
            notes.append(f"units={unit} overrides {declared!r} declared by {what}")
        return unit, notes
    if declared is not None:
        unit_or_none = normalise_unit(declared)
        if unit_or_none is not None:
            if declared.strip().lower() not in UNIT_SCALE:
                notes.append(f"units {declared!r} read as {unit_or_none}")
            return unit_or_none, notes
    unit, note = guess_units(raw)
    if declared is not None and declared.strip():
        note = f"unrecognised units {declared!r}; {note}"
    notes.append(note)
    return unit, notes


def file_size(path: Path, display: str) -> int:
    """Return the size of ``path`` in bytes; raise a CaptureError if missing or empty."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise fail(display, "no such file") from None
    except OSError as exc:
        raise fail(display, f"cannot open the file ({exc.strerror or exc})") from None
    if path.is_dir():
        raise fail(display, "is a folder, not a capture file")
    if size == 0:
        raise fail(display, "the file is empty")
    return size


def is_number(text: str) -> bool:
    """Whether ``text`` reads as a float (a header line from a data line)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_bytes(path: Path, display: str) -> bytes:
    """The bytes of a text file; raise a CaptureError if missing, empty or binary."""
    file_size(path, display)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise fail(display, f"cannot read the file ({exc.strerror or exc})") from None
    if b"\x00" in data[:4096]:
        raise fail(display, "is a binary file, not text")
    return data


def read_buffer(path: Path, display: str) -> NDArray[np.uint8]:
    """The bytes of a text file as a ``(n_bytes,)`` uint8 array, read straight into it (no
    ``bytes`` object in between: a large array is backed by huge pages, so a 60 MB file takes
    0.03 s here instead of 0.04); raise a CaptureError if missing, empty or binary."""
    size = file_size(path, display)
    buf = np.empty(size, dtype=np.uint8)
    try:
        with path.open("rb", buffering=0) as f:
            view, got = buf.data, 0
            while got < size and (step := f.readinto(view[got:])):
                got += step
            rest = f.read()  # the file grew since its size was taken
    except OSError as exc:
        raise fail(display, f"cannot read the file ({exc.strerror or exc})") from None
    if got < size or rest:  # it changed while it was read: what it holds now
        buf = np.frombuffer(bytearray(buf[:got].tobytes() + rest), dtype=np.uint8)  # writable
    if not np.all(buf[:4096]):
        raise fail(display, "is a binary file, not text")
    return buf


def decode(data: bytes) -> str:
    """UTF-8 (a BOM dropped), falling back to Latin-1."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_lines(path: Path, display: str) -> list[str]:
    """Read a text file as lines without their line ends (UTF-8, falling back to Latin-1)."""
    return decode(read_bytes(path, display)).splitlines()


@dataclass(frozen=True)
class TextTable:
    """The numbers of delimited text lines, as :func:`parse_table` reads them.

    Attributes:
        values: ``(n_lines, n_cols)`` float64; NaN for empty, missing and NaN cells.
        fields: ``(n_lines,)`` int64, the number of fields of each line.
        blank: ``(n_lines,)`` bool, True where every field of the line is empty.
        extra: ``(n_lines,)`` bool, True where a field beyond the first ``n_cols`` is not empty.
    """

    values: NDArray[np.float64]
    fields: NDArray[np.int64]
    blank: NDArray[np.bool_]
    extra: NDArray[np.bool_]


class TextFile:
    """A text file read once: its first lines decoded, the rest kept as bytes for
    :meth:`table`, so that a large numeric body is never decoded, split and re-encoded.

    ``lines`` (all of them, as :func:`read_lines` gives them) is decoded only when asked for.
    ``data`` is the file's bytes, a ``(n_bytes,)`` uint8 array (:func:`read_buffer`).
    """

    def __init__(self, path: Path, display: str) -> None:
        from mdb.capture import small

        self.data = read_buffer(path, display)
        self._lines: list[str] | None = None
        if small.use_small(len(self.data)):
            scan_lines = small.scan_lines
        else:
            from mdb.capture._kernels import scan_lines
        # Where lines end in LF or CRLF only, the byte lines are those of splitlines().
        plain, self._starts = scan_lines(self.data)
        self.plain = bool(plain)

    def has(self, byte: bytes) -> bool:
        """Whether the file holds ``byte`` (one byte) anywhere."""
        from mdb.capture import small

        if small.use_small(len(self.data)):
            return bool(np.any(self.data == byte[0]))
        from mdb.capture._kernels import has_byte

        return bool(has_byte(self.data, byte[0]))

    @property
    def lines(self) -> list[str]:
        if self._lines is None:
            self._lines = decode(self.data.tobytes()).splitlines()
        return self._lines

    def head(self, n: int) -> list[str]:
        """The first ``n`` lines (fewer in a shorter file)."""
        if not self.plain:
            return self.lines[:n]
        end = int(self._starts[min(n, len(self._starts) - 1)])
        return decode(self.data[:end].tobytes()).splitlines()[:n]

    def body(self, first_line: int) -> NDArray[np.uint8]:
        """The bytes from line ``first_line`` on, as a uint8 view (the file must be plain)."""
        start = int(self._starts[min(first_line, len(self._starts) - 1)])
        return self.data[start:]

    def line_at(self, offset: int) -> int:
        """The index of the line holding byte ``offset`` (the file must be plain)."""
        return int(np.searchsorted(self._starts, offset, side="right")) - 1

    def table(
        self,
        first_line: int,
        *,
        delimiter: str,
        n_cols: int,
        empty: frozenset[str] = frozenset(),
    ) -> TextTable | None:
        """:func:`parse_table` of the lines from ``first_line`` on (read from the bytes
        themselves where the file is plain)."""
        if not self.plain:
            return parse_table(
                self.lines[first_line:], delimiter=delimiter, n_cols=n_cols, empty=empty
            )
        starts = self._starts[min(first_line, len(self._starts) - 1) :]
        return _parse_bytes(self.data, starts, delimiter=delimiter, n_cols=n_cols, empty=empty)


def parse_table(
    lines: Sequence[str], *, delimiter: str, n_cols: int, empty: frozenset[str] = frozenset()
) -> TextTable | None:
    """Read the leading ``n_cols`` numbers of each delimited line in one compiled pass.

    Decimal numbers are converted exactly as ``float()`` converts them; cells the compiled
    parser does not take (``inf``, very long mantissas, the ``empty`` spellings) go through
    ``float()`` one by one. Returns None where a cell is neither a number nor in ``empty``, so
    that the caller's per-cell path can name the line and the cell in its error.
    """
    if not lines:
        return TextTable(
            values=np.zeros((0, n_cols)),
            fields=np.zeros(0, dtype=np.int64),
            blank=np.zeros(0, dtype=bool),
            extra=np.zeros(0, dtype=bool),
        )
    data = "\n".join(lines).encode("utf-8")
    buf = np.frombuffer(data, dtype=np.uint8)
    starts = np.empty(len(lines) + 1, dtype=np.int64)
    starts[0], starts[-1] = 0, len(data)
    starts[1:-1] = np.flatnonzero(buf == 10) + 1  # lines from splitlines() hold no LF
    return _parse_bytes(buf, starts, delimiter=delimiter, n_cols=n_cols, empty=empty)


def _parse_bytes(
    buf: NDArray[np.uint8],
    starts: NDArray[np.int64],
    *,
    delimiter: str,
    n_cols: int,
    empty: frozenset[str],
) -> TextTable | None:
    """:func:`parse_table` of the lines of ``buf`` that start at ``starts`` (then the end)."""
    from mdb.capture import small

    n_lines = len(starts) - 1
    size = int(starts[-1] - starts[0])
    if small.use_small(size) and small.empty_is_safe(empty):
        parsed = small.parse_table(buf, starts, ord(delimiter), n_cols, empty)
        if parsed is None:
            return None
        return TextTable(values=parsed[0], fields=parsed[1], blank=parsed[2], extra=parsed[3])
    from mdb.capture._kernels import parse_table as compiled

    values, fields, blank, extra, hard, n_hard = compiled(
        buf, np.ascontiguousarray(starts), ord(delimiter), n_cols, max(1024, n_lines)
    )
    if n_hard > hard.shape[0]:
        return None
    for row, col, lo, hi in hard.tolist():
        cell = decode(buf[lo:hi].tobytes())
        if cell in empty:
            values[row, col] = np.nan
            continue
        try:
            values[row, col] = float(cell)
        except ValueError:
            return None
    return TextTable(values=values, fields=fields, blank=blank, extra=extra)
