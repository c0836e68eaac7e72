"""The text readers' Python path for small files (``mdb.capture.small``) reads what the compiled
kernels read, to the bit; so do the numpy passes over a capture's points (C3D point words, the
positions of ``build_capture``) and their compiled kernels."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mdb.capture import _kernels as kr
from mdb.capture import bvh, read_capture, small
from mdb.capture._common import TextTable, _parse_bytes, build_capture
from mdb.capture.base import Capture
from mdb.capture.c3d import raw_and_gaps
from mdb.capture.csv import _EMPTY
from mdb.errors import CaptureError
from tests.capture.conftest import corpus_files, corpus_root

REPO = Path(__file__).resolve().parents[2]
TEXT = (".trc", ".csv", ".bvh")
POINTS = (*TEXT, ".c3d")
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@contextmanager
def forced(path: str) -> Iterator[None]:
    """Make the readers take the Python path (``"small"``) or the compiled kernels."""
    if path == "small":
        with (
            mock.patch.object(small, "SMALL_MAX_BYTES", 10**12),
            mock.patch.object(small, "SMALL_MAX_JOINT_FRAMES", 10**12),
            mock.patch.object(small, "_KERNELS", "mdb.capture.not-a-module"),
        ):
            yield
    else:
        with (
            mock.patch.object(small, "SMALL_MAX_BYTES", -1),
            mock.patch.object(small, "SMALL_MAX_JOINT_FRAMES", -1),
        ):
            yield


def _read(path: Path, how: str) -> Capture | str:
    with forced(how):
        try:
            return read_capture(path)
        except CaptureError as exc:
            return str(exc)


def _text_files(suffixes: tuple[str, ...] = TEXT) -> list[Path]:
    files = [corpus_root() / f for f in corpus_files() if Path(f).suffix.lower() in suffixes]
    files += sorted(p for p in (REPO / "examples" / "captures").iterdir() if p.suffix in suffixes)
    return files


@pytest.mark.parametrize("path", _text_files(POINTS), ids=lambda p: p.name)
def test_corpus_files_read_the_same(path: Path) -> None:
    a, b = _read(path, "small"), _read(path, "compiled")
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return
    for name in ("name", "format", "rate", "labels", "units", "notes", "parents"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("times", "positions", "gaps"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name, strict=True)


# A cell: the usual decimals, and every kind the compiled parser hands to float() or refuses.
CELLS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64).map(lambda x: f"{x:.6f}"),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(-(10**20), 10**20).map(str),
    st.builds(
        lambda m, e, s: f"{m}{s}{e}",
        st.sampled_from(["1", "-2.5", "0", "0.0", ".5", "5.", "+3", "123456789012345"]),
        st.integers(-30, 30),
        st.sampled_from(["e", "E", "e+", "e-", "e0"]),
    ),
    st.sampled_from(
        [
            "", " ", "nan", "NaN", "-nan", "+NAN", "NA", "null", "inf", "-Infinity", "1e", "1e+",
            ".", "-", "+", "1.2.3", "1 2", " 7 ", "\t8", "9\r", "1_0", "0x10", "abc", "\u00e9",
            "1\u00a0", "\ufeff4", "1\x0b", "\x1c5", "0e999999", "1e0000000022", "1e0000123456",
            "0.00000000000000000000001", "1234567890123456", "0000000000000000001", "-0",
            "1e400", "9" * 30,
        ]
    ),
)  # fmt: skip


@st.composite
def tables(draw) -> tuple[bytes, int, int, frozenset[str], int]:
    delim = draw(st.sampled_from([",", "\t", " ", ";"]))
    n_cols = draw(st.integers(1, 6))
    rows = draw(st.lists(st.lists(CELLS, max_size=8), max_size=12))
    ends = draw(st.lists(st.sampled_from(["\n", "\r\n"]), min_size=len(rows), max_size=len(rows)))
    text = "".join(delim.join(r) + e for r, e in zip(rows, ends, strict=True))
    if draw(st.booleans()):
        text = text.rstrip("\n")
    data = text.encode("utf-8") if draw(st.booleans()) else text.encode("latin-1", "replace")
    empty = draw(st.sampled_from([frozenset(), _EMPTY]))
    # bytes after the last line: the compiled parser reads 8 bytes at a time where 8 remain
    # in the buffer, so that its word path sees the cells at the end too
    pad = draw(st.sampled_from([0, 16]))
    return data, ord(delim), n_cols, empty, pad


def _parse(data: bytes, delim: int, n_cols: int, empty: frozenset[str], pad: int, how: str):
    buf = np.frombuffer(data + b"7" * pad, dtype=np.uint8)
    starts = kr.scan_lines(buf[: len(data)])[1]
    with forced(how):
        return _parse_bytes(buf, starts, delimiter=chr(delim), n_cols=n_cols, empty=empty)


@SETTINGS
@given(tables())
def test_table_cells_read_the_same(table: tuple[bytes, int, int, frozenset[str], int]) -> None:
    a, b = _parse(*table, how="small"), _parse(*table, how="compiled")
    assert (a is None) == (b is None)
    if isinstance(a, TextTable) and isinstance(b, TextTable):
        for name in ("values", "fields", "blank", "extra"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), strict=True)
        np.testing.assert_array_equal(np.signbit(a.values), np.signbit(b.values))


@SETTINGS
@given(CELLS)
def test_the_compiled_parsers_own_cells_are_those_it_takes(cell: str) -> None:
    data = cell.strip(" \t\r").encode("utf-8")
    if not data or b"," in data or b"\n" in data:
        return
    for pad in (b"", b"\n" * 16):  # the word path needs 8 bytes left in the buffer
        buf = np.frombuffer(data + pad, np.uint8)
        *_, n_hard = kr.parse_table(buf, np.array([0, len(data)]), 44, 1, 4)
        assert small._hard(data) == (n_hard == 1), data


# The cells of the compiled parser's 8-byte path, and those just outside it (8 digits).
_DIGITS = st.text("0123456789", max_size=8)
USUAL = st.builds(
    lambda sign, whole, point, frac: sign + whole + point + frac,
    st.sampled_from(["", "-", "+"]),
    _DIGITS,
    st.sampled_from(["", "."]),
    _DIGITS,
).filter(lambda c: any(ch.isdigit() for ch in c) and ("." in c or c.lstrip("+-").isdigit()))


@SETTINGS
@given(st.lists(st.lists(USUAL, min_size=1, max_size=6), min_size=1, max_size=8), st.booleans())
def test_usual_cells_equal_float(rows: list[list[str]], crlf: bool) -> None:
    """Every cell the 8-byte path may take (and its neighbours) reads as ``float()`` reads it."""
    end = "\r\n" if crlf else "\n"
    data = "".join(",".join(r) + end for r in rows).encode() + b"9" * 16
    buf = np.frombuffer(data, np.uint8)
    starts = kr.scan_lines(buf)[1][:-1]  # the padding is no line
    with forced("compiled"):
        table = _parse_bytes(buf, starts, delimiter=",", n_cols=6, empty=frozenset())
    assert table is not None
    values = table.values
    for i, row in enumerate(rows):
        assert table.fields[i] == len(row)
        want = np.array([float(c) for c in row])
        np.testing.assert_array_equal(values[i, : len(row)], want, strict=True)
        np.testing.assert_array_equal(np.signbit(values[i, : len(row)]), np.signbit(want))


@SETTINGS
@given(st.lists(st.tuples(USUAL, st.sampled_from([" ", "\t", "\n", "\r\n", "  "])), min_size=1))
def test_usual_flat_numbers_equal_float(tokens: list[tuple[str, str]]) -> None:
    """The BVH motion parser's 8-byte path reads each token as ``float()`` does."""
    data = "".join(c + s for c, s in tokens).encode()
    for pad in (b"", b" " * 16):
        values, bad, *_ = kr.parse_flat(np.frombuffer(data + pad, np.uint8))
        if bad != -1:  # the parser stops at a token it leaves to float(): 16 digits
            assert sum(ch.isdigit() for ch in tokens[bad][0]) > 15
        want = np.array([float(c) for c, _ in tokens[: len(values)]])
        np.testing.assert_array_equal(values, want, strict=True)
        np.testing.assert_array_equal(np.signbit(values), np.signbit(want))


def test_too_many_hard_cells_give_none_on_both_paths() -> None:
    """More hard cells than max(1024, lines): None, and the readers' per-cell path."""
    for cell, hard in (("1.00000000000000001", True), ("1.5", False), ("NA", True), ("1e30", True)):
        for n_lines in (300, 400):  # 900 and 1200 cells
            data = ("\n".join([",".join([cell] * 3)] * n_lines) + "\n").encode()
            a = _parse(data, 44, 3, _EMPTY, 0, "small")
            b = _parse(data, 44, 3, _EMPTY, 0, "compiled")
            assert (a is None) == (b is None) == (hard and n_lines == 400), (cell, n_lines)


@SETTINGS
@given(st.lists(st.tuples(CELLS, st.sampled_from([" ", "\t", "\n", "\r\n", "\x0b", "\x0c"]))))
def test_flat_numbers_read_the_same(tokens) -> None:
    data = "".join(c + s for c, s in tokens).encode("utf-8")
    buf = np.frombuffer(data, dtype=np.uint8)
    results: list[np.ndarray | str] = []
    for how in ("small", "compiled"):
        with forced(how):
            try:
                results.append(bvh._motion_values(buf, "x.bvh"))
            except CaptureError as exc:
                results.append(str(exc))
    a, b = results
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
    else:
        np.testing.assert_array_equal(a, b, strict=True)
        np.testing.assert_array_equal(np.signbit(a), np.signbit(b))


@SETTINGS
@given(
    st.binary(max_size=64)
    | st.lists(
        # printable, tab, LF, CR, the bytes splitlines also breaks at, a harmless high byte
        st.sampled_from([b"a", b"\t", b"\n", b"\r", b"\x0b", b"\x1c", b"\x85", b"\xe2", b"\xc3"])
    ).map(b"".join)
)
def test_line_scan_is_the_same(data: bytes) -> None:
    buf = np.frombuffer(data, dtype=np.uint8)
    plain, starts = small.scan_lines(buf)
    plain_k, starts_k = kr.scan_lines(buf)
    assert plain == plain_k
    np.testing.assert_array_equal(starts, starts_k, strict=True)


def test_forward_kinematics_is_the_same_on_random_motion(examples: Path) -> None:
    text = (examples / "131_01.bvh").read_text()
    head = text[: text.index("MOTION")].split()[1:]
    joints = bvh.parse_hierarchy(head, "131_01.bvh")
    n_channels = sum(len(j.channels) for j in joints)
    motion = np.random.default_rng(0).uniform(-400, 400, (50, n_channels))
    with forced("small"):
        a = bvh.forward_kinematics(joints, motion)
    with forced("compiled"):
        b = bvh.forward_kinematics(joints, motion)
    np.testing.assert_array_equal(a, b, strict=True)


def test_a_small_text_file_does_not_import_numba(examples: Path, corpus: Path) -> None:
    trc = corpus / "BTKData/TRCSamples/MOTEK/T.trc"
    bvh_file = corpus / "bvh-python/test_freebvh.bvh"
    code = (
        "import sys; from mdb.capture import read_capture; "
        f"read_capture({str(trc)!r}); read_capture({str(bvh_file)!r}); "
        "assert 'numba' not in sys.modules, sorted(m for m in sys.modules if 'kernel' in m)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def _words(rng: np.random.Generator, dtype: str) -> np.ndarray:
    """Point words ``(n, k, 4)`` with the values the passes treat apart: NaN, infinities,
    exact zeros (a whole point, or one coordinate), negative residuals; a strided view, as
    the C3D reader's."""
    n, k = 40, 7
    if dtype == "int16":
        full = rng.integers(-3, 4, (n, k + 2, 4)).astype(np.int16)
    else:
        full = rng.normal(0.0, 1e3, (n, k + 2, 4)).astype(dtype)
        flat = full.reshape(-1)
        picks = rng.choice(flat.size, flat.size // 5, replace=False)
        flat[picks] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-45], picks.size)
    full[rng.random((n, k + 2)) < 0.1, :3] = 0
    full[rng.random((n, k + 2)) < 0.1, 3] = -1
    return full[:, 1 : k + 1]


@pytest.mark.parametrize("dtype", ["float32", "int16", "float64"])
@pytest.mark.parametrize("factor", [1.0, 0.1, float(np.float32(0.0833))])
@pytest.mark.parametrize("scale", [1.0, 1e-3, 0.0254])
def test_point_passes_are_the_same(dtype: str, factor: float, scale: float) -> None:
    words = _words(np.random.default_rng(7), dtype)
    out = {}
    for how in ("small", "compiled"):
        with forced(how):
            raw, gaps = raw_and_gaps(words, factor)
            kept = raw.copy()
            capture = build_capture(
                path=Path("x.c3d"),
                fmt="c3d",
                rate=100.0,
                labels=tuple("abcdefg"),
                raw=raw,
                gaps=gaps,
                scale=scale,
                units="mm",
                notes=(),
            )
        out[how] = kept, gaps, capture.positions, capture.gaps
    for a, b in zip(out["small"], out["compiled"], strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()  # NaN included, to the bit
    assert out["small"][3].any() and not out["small"][3].all()
