"""report/csv_text.py's rows_text against an independent parse: every field read back by
Python's float() gives the same bits (signed zero, subnormals, extremes, random bit patterns),
NaN is an empty field and an infinity inf / -inf wherever they stand in a row; the compiled pass
gives the same text from a source of any alignment (its 8-byte words start at any offset)."""

from __future__ import annotations

import math

import numpy as np
import orjson
import pytest

from impercept.report import csv_text
from impercept.report.csv_text import rows_text, text_capacity

SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -2.2250738585072014e-308,
           2.225073858507201e-308, 1.7976931348623157e308, -1.7976931348623157e308, 1e300, -1e-300,
           1e-6, 1e-5, 1e15, 1e16, 1e21, 1e22, 0.1, 1 / 3, -0.000021879166393254574, 123456789.0,
           math.inf, -math.inf, math.nan]  # fmt: skip


def _table(rows: int, cols: int, seed: int) -> np.ndarray:
    """Doubles of random bit patterns (the non-finite ones made NaN), with inf, -inf and NaN
    sprinkled at random places, the special values in the first rows."""
    rng = np.random.default_rng(seed)
    vals = rng.integers(0, 2**64, size=(rows, cols), dtype=np.uint64).view(np.float64)
    vals[~np.isfinite(vals)] = math.nan
    for v in (math.inf, -math.inf, math.nan):
        vals[rng.random((rows, cols)) < 0.05] = v
    n = min(len(SPECIAL), rows * cols)
    vals.reshape(-1)[:n] = SPECIAL[:n]
    return vals


def _parse(text: bytes, cols: int) -> np.ndarray:
    """The text's fields by float(), "" as NaN, each line exactly ``cols`` fields."""
    assert text.endswith(b"\n")
    out = []
    for line in text.decode("ascii").split("\n")[:-1]:
        fields = line.split(",")
        assert len(fields) == cols
        out.append([float(f) if f else math.nan for f in fields])
    return np.array(out, dtype=np.float64).reshape(-1, cols)


def _same(got: np.ndarray, want: np.ndarray) -> bool:
    nan = np.isnan(want)
    same_bits = got[~nan].view(np.int64) == want[~nan].view(np.int64)
    return bool((np.isnan(got) == nan).all() and same_bits.all())


@pytest.mark.parametrize(("rows", "cols"), [(400, 71), (1, 1), (30, 1), (1, 24), (7, 3)])
def test_every_double_reads_back_bit_for_bit(rows: int, cols: int) -> None:
    want = _table(rows, cols, seed=rows + cols)
    text = bytes(rows_text(want))
    assert _same(_parse(text, cols), want)
    fields = [f for line in text.decode().splitlines() for f in line.split(",")]
    flat = want.reshape(-1)
    assert [f == "" for f in fields] == np.isnan(flat).tolist()  # NaN: empty, nothing else is
    assert [i for i, f in enumerate(fields) if f == "inf"] == np.flatnonzero(flat == math.inf).tolist()
    assert [i for i, f in enumerate(fields) if f == "-inf"] == np.flatnonzero(flat == -math.inf).tolist()


def test_rows_of_nothing_but_nan_and_no_rows() -> None:
    vals = np.full((3, 4), math.nan)
    vals[1, 3] = -math.inf
    assert bytes(rows_text(vals)) == b",,,\n,,,-inf\n,,,\n"
    assert bytes(rows_text(np.empty((0, 5)))) == b""


def test_the_buffer_given_is_used_and_bounded() -> None:
    worst = np.full((50, 9), -2.2250738585072014e-308)  # the longest text of a double
    assert 0 <= text_capacity(50, 9) - len(orjson.dumps(worst, option=orjson.OPT_SERIALIZE_NUMPY)) <= 1
    buffer = np.zeros(text_capacity(50, 9), dtype=np.uint8)
    text = rows_text(worst, buffer)
    assert text.obj is buffer or np.shares_memory(np.asarray(text), buffer)
    assert _same(_parse(bytes(text), 9), worst)


@pytest.mark.parametrize("shift", range(8))
def test_the_pass_is_the_same_at_any_alignment(shift: int) -> None:
    vals = _table(60, 13, seed=3)
    src = orjson.dumps(vals, option=orjson.OPT_SERIALIZE_NUMPY)
    room = np.zeros(len(src) + 16, dtype=np.uint8)
    start = (-room.ctypes.data + shift) % 8  # the text begins `shift` bytes past a word boundary
    moved = room[start : start + len(src)]
    moved[:] = np.frombuffer(src, dtype=np.uint8)
    off = (8 - shift) % 8
    words = room[start + off : start + off + (len(src) - off) // 8 * 8].view(np.uint64)
    moved.setflags(write=False)  # as np.frombuffer(bytes) gives them: the signature rows_text uses
    words.setflags(write=False)
    out = np.empty(len(src), dtype=np.uint8)
    n = csv_text._json_rows_to_csv(moved, words, off, vals, out)
    assert out[:n].tobytes() == bytes(rows_text(vals))
    assert _same(_parse(out[:n].tobytes(), 13), vals)
