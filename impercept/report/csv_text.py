"""Rows of doubles as CSV text: orjson's shortest round-trip digits, made into lines by one
compiled pass.

``orjson.dumps`` of an (R, C) float64 array (OPT_SERIALIZE_NUMPY) writes ``[[a,b,..],[c,..]]``
with each double in the shortest text that reads back as the same double, and every NaN or
infinity as ``null``. ``rows_text`` turns that into ``a,b,..\\nc,..\\n``: each ``],[`` a newline,
the outer brackets dropped, each ``null`` the empty field where the value is NaN (INTERFACE.md:
"Empty where not valid") and ``inf`` / ``-inf`` where it is infinite (as Arrow's writer and the
readers write and take them). The pass copies the runs between those marks in bulk, looking for
them eight bytes at a time; orjson plus this pass cost about a third of Arrow's C++ CSV writer
on an hour of estimates (bench/bench_csv_writer.py).
"""

from __future__ import annotations

import numpy as np
import orjson
from numba import njit
from numpy.typing import NDArray

__all__ = ["rows_text", "text_capacity"]

_CLOSE, _N, _COMMA, _NL = 0x5D, 0x6E, 0x2C, 0x0A  # ']', 'n' (of null), ',', '\n'
_ONES = np.uint64(0x0101010101010101)
_HIGH = np.uint64(0x8080808080808080)
_CLOSES = np.uint64(0x5D5D5D5D5D5D5D5D)
_NS = np.uint64(0x6E6E6E6E6E6E6E6E)


@njit(cache=True, nogil=True, inline="always")
def _is_mark(b: np.uint8) -> bool:
    return bool((b == _CLOSE) | (b == _N))


@njit(cache=True, nogil=True, inline="always")
def _has_mark(word: np.uint64) -> bool:
    """Whether one of the word's 8 bytes is ']' or 'n' (a zero byte of word ^ ']]]]..' or
    word ^ 'nnnn..': (v - 0x01..) & ~v & 0x80.. is non-zero exactly when v has a zero byte)."""
    a = word ^ _CLOSES
    b = word ^ _NS
    return bool((((a - _ONES) & ~a) | ((b - _ONES) & ~b)) & _HIGH)


@njit(cache=True, nogil=True, inline="always")
def _next_mark(src: NDArray[np.uint8], words: NDArray[np.uint64], off: int, i: int, end: int) -> int:
    """The first k >= i before ``end`` where src[k] is ']' or 'n', else ``end``: byte by byte
    to a word boundary, then 8 bytes at a time (words[w] is src[off + 8 w : off + 8 w + 8])."""
    k = i
    while k < end and ((k - off) & 7) != 0:
        if _is_mark(src[k]):
            return k
        k += 1
    w = (k - off) >> 3
    while k + 8 <= end and not _has_mark(words[w]):
        k += 8
        w += 1
    while k < end and not _is_mark(src[k]):
        k += 1
    return k


@njit(cache=True, nogil=True, inline="always")
def _infinity(out: NDArray[np.uint8], j: int, v: float) -> int:
    """What a null of value ``v`` becomes at out[j:]: inf, -inf, or nothing (NaN); the new end."""
    if v != v:  # noqa: PLR0124 - NaN
        return j
    if v < 0:
        out[j] = 0x2D  # -
        j += 1
    out[j] = 0x69  # i
    out[j + 1] = 0x6E  # n
    out[j + 2] = 0x66  # f
    return j + 3


@njit(cache=True, nogil=True)
def _json_rows_to_csv(
    src: NDArray[np.uint8],
    words: NDArray[np.uint64],
    off: int,
    values: NDArray[np.float64],
    out: NDArray[np.uint8],
) -> int:
    """orjson's ``[[..],[..]]`` of ``values`` (src; ``words``: the same bytes as 8-byte words
    from byte ``off`` on) as CSV lines into ``out`` (at least as long as src); the length."""
    end = src.shape[0] - 2  # the closing "]]"
    i = 2  # after the opening "[["
    j = 0
    row = 0
    seen = 2  # this row's commas counted up to here
    col = 0  # ... and how many
    while i < end:
        k = _next_mark(src, words, off, i, end)
        out[j : j + (k - i)] = src[i:k]  # the numbers and commas as they are
        j += k - i
        if k >= end:
            break
        if src[k] == _CLOSE:  # "],[": the next row
            out[j] = _NL
            j += 1
            row += 1
            i = seen = k + 3
            col = 0
            continue
        while seen < k:  # "null": which column is it in?
            col += src[seen] == _COMMA
            seen += 1
        j = _infinity(out, j, values[row, col])
        i = k + 4
    out[j] = _NL
    return j + 1


def text_capacity(rows: int, cols: int) -> int:
    """Bytes that orjson's text of (rows, cols) doubles, and so rows_text's, can take at most:
    24 per double (-2.2250738585072014e-308), its comma or bracket, 2 brackets per row, 2 more."""
    return rows * (25 * cols + 2) + 2


def rows_text(values: NDArray[np.float64], out: NDArray[np.uint8] | None = None) -> memoryview:
    """The rows of ``values`` (R, C) float64 as CSV lines (each ending in a newline), every
    double in its shortest round-trip text, NaN as an empty field, infinities as inf / -inf.
    ``out``: a buffer to write into if it is long enough (a writer reuses one); the text is a
    view of it, valid until its next use."""
    arr = np.ascontiguousarray(values, dtype=np.float64)
    if not arr.flags.writeable:  # one compiled signature: the writer's (writable) arrays
        arr = arr.copy()
    if arr.ndim != 2:
        raise ValueError(f"rows_text takes an (R, C) array, not {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        return memoryview(b"\n" * arr.shape[0])
    text = orjson.dumps(arr, option=orjson.OPT_SERIALIZE_NUMPY)
    src = np.frombuffer(text, dtype=np.uint8)
    off = -src.ctypes.data % 8  # the first byte of an 8-byte aligned word
    words = np.frombuffer(text, dtype=np.uint64, offset=off, count=(src.shape[0] - off) // 8)
    if out is None or out.shape[0] < src.shape[0]:
        out = np.empty(src.shape[0], dtype=np.uint8)
    n = _json_rows_to_csv(src, words, off, arr, out)
    return memoryview(out[:n])  # type: ignore[arg-type]
