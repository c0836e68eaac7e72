"""TRC header versus data (#21 item 2, #16 item 2) and the compiled number parser (#19 item 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb.capture import read_capture
from mdb.capture._common import parse_table
from mdb.errors import CaptureError


def _trc(rows: list[str], *, frames: int, delim: str = "\t", markers: int = 2) -> str:
    names = delim.join(f"M{i}{delim}{delim}" for i in range(markers))
    axes = delim.join(f"X{i + 1}{delim}Y{i + 1}{delim}Z{i + 1}" for i in range(markers))
    head = [
        f"PathFileType{delim}4{delim}(X/Y/Z){delim}x.trc",
        delim.join(["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units"]),
        delim.join(["100", "100", str(frames), str(markers), "mm"]),
        f"Frame#{delim}Time{delim}{names}",
        f"{delim}{delim}{axes}",
        "",
    ]
    return "\n".join(head + [r.replace("\t", delim) for r in rows]) + "\n"


ROWS = ["1\t0.00\t1\t2\t3\t4\t5\t6", "2\t0.01\t7\t8\t9\t10\t11\t12"]


def test_numframes_larger_than_rows_reads_the_rows(tmp_path: Path) -> None:
    path = tmp_path / "long.trc"
    path.write_text(_trc(ROWS, frames=1149))
    capture = read_capture(path)
    assert capture.n_frames == 2
    assert "header says 1149 frames, 2 rows found: read the rows present" in capture.notes
    np.testing.assert_allclose(capture.positions[1, 1], [0.010, 0.011, 0.012])


def test_comma_delimited(tmp_path: Path) -> None:
    path = tmp_path / "comma.trc"
    path.write_text(_trc(ROWS + [",,,,,,,"], frames=2, delim=","))
    capture = read_capture(path)
    tab = tmp_path / "tab.trc"
    tab.write_text(_trc(ROWS, frames=2))
    np.testing.assert_array_equal(capture.positions, read_capture(tab).positions)
    assert capture.labels == ("M0", "M1") and capture.rate == 100.0
    assert "comma-separated TRC" in capture.notes


def test_zero_triplets_are_gaps(tmp_path: Path) -> None:
    # A missing marker written as 0 0 0: a midpoint with it would jump toward the origin.
    rows = ["1\t0.00\t1\t2\t3\t0\t0\t0", "2\t0.01\t0\t5\t0\t0\t0.000\t-0"]
    path = tmp_path / "zeros.trc"
    path.write_text(_trc(rows, frames=2))
    capture = read_capture(path)
    assert capture.gaps.tolist() == [[False, True], [False, True]]
    assert np.isnan(capture.positions[:, 1]).all()
    np.testing.assert_allclose(capture.positions[1, 0], [0.0, 0.005, 0.0])  # one zero is data
    assert "2 marker positions of exactly 0 0 0 read as gaps" in capture.notes


def test_bad_cell_error_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.trc"
    path.write_text(_trc(["1\t0.00\t1\t2\t3\t4\t5\t6", "2\t0.01\t7\tx8\t9\t10\t11\t12"], frames=2))
    with pytest.raises(CaptureError, match=r"bad\.trc: line 8: 'x8' is not a number"):
        read_capture(path)


_CELLS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr),
    st.floats(min_value=-1e4, max_value=1e4, allow_nan=False).map(lambda v: f"{v:.5f}"),
    st.floats(min_value=-1e4, max_value=1e4, allow_nan=False).map(lambda v: f"{v:.3e}"),
    st.integers(min_value=-(10**20), max_value=10**20).map(str),
    st.sampled_from(["", " ", "nan", "NaN", "-nan", "inf", "-Infinity", "1.", ".5", "+3", "0e0"]),
    st.sampled_from(["007", "1e-400", "1e400", "0.000000000000000000001", "  12.5 "]),
)


def _python(cell: str) -> float:
    return float(cell) if cell.strip() else np.nan


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(_CELLS, min_size=1, max_size=6), min_size=1, max_size=8))
def test_parse_table_equals_float(rows: list[list[str]]) -> None:
    """The compiled parser gives exactly what ``float()`` gives, cell by cell."""
    lines = ["\t".join(r) for r in rows]
    table = parse_table(lines, delimiter="\t", n_cols=4)
    assert table is not None
    for r, row in enumerate(rows):
        assert table.fields[r] == len(row)
        for c in range(4):
            want = _python(row[c]) if c < len(row) else np.nan
            got = table.values[r, c]
            same = got == want and np.signbit(got) == np.signbit(want)
            assert (np.isnan(want) and np.isnan(got)) or same, (row[c], got, want)
        assert table.extra[r] == any(v.strip() for v in row[4:])


def test_parse_table_refuses_text() -> None:
    assert parse_table(["1\t2", "3\tabc"], delimiter="\t", n_cols=2) is None
    assert parse_table(["1\tNA"], delimiter="\t", n_cols=2, empty=frozenset({"NA"})) is not None


@pytest.mark.parametrize(
    "variant",
    [
        lambda t: t.replace("\n", "\r\n").encode(),  # CRLF: the bytes path
        lambda t: b"\xef\xbb\xbf" + t.encode(),  # a UTF-8 BOM
        lambda t: t.replace("\n", "\r").encode(),  # CR only: the decoded-lines path
        lambda t: t.replace("M0", "M\u00e9").encode("latin-1"),  # Latin-1, 0xe9 in a name
        lambda t: (t + "\n\n").encode(),
    ],
)
def test_line_ends_and_encodings(tmp_path: Path, variant) -> None:
    plain = tmp_path / "plain.trc"
    text = _trc(ROWS + ["3\t0.02\t\t\t\t1e3\t-2.5E-1\t7"], frames=3)
    plain.write_text(text)
    other = tmp_path / "other.trc"
    other.write_bytes(variant(text))
    a, b = read_capture(plain), read_capture(other)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.times, b.times)
    assert len(b.labels) == 2 and a.notes == b.notes
