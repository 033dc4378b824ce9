"""The offline peer of the CSV reader's fast path: the hand-written correctly rounded number
parser impercept used before pyarrow.csv (impercept/read/text_numbers.py and csv_log's
_parse_plain, as they were), kept for bench/bench_read.py's side-by-side measurement only.

As its docstring said: a field is ``[+-]digits[.digits][(e|E)[+-]digits]`` with up to 19
significant digits; its float64 is the correctly rounded value, the one Python's ``float()``
gives (Clinger's exact path where it applies, else the Eisel-Lemire algorithm, as in fast_float);
anything else stops the parse and the caller takes its careful path. Blocks of lines are parsed
on two threads.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["hand_parse_plain", "parse_float", "parse_into"]

_SMALLEST_Q, _LARGEST_Q = -342, 308


def _powers_of_five() -> NDArray[np.uint64]:
    """(2 * 651,) the 128-bit truncated, normalised 5**q for q in [-342, 308], (high, low) words."""
    out = []
    for q in range(_SMALLEST_Q, 0):
        p5 = 5**-q
        z = p5.bit_length() if p5 & (p5 - 1) else p5.bit_length() - 1  # smallest z with 2**z >= p5
        if q >= -27:
            c = 2 ** (z + 127) // p5 + 1
        else:
            c = 2 ** (2 * z + 128) // p5 + 1
            while c >= 1 << 128:
                c //= 2
        out.append(c)
    for q in range(_LARGEST_Q + 1):
        p5 = 5**q
        while p5 < 1 << 127:
            p5 *= 2
        while p5 >= 1 << 128:
            p5 //= 2
        out.append(p5)
    words = []
    for c in out:
        words += [c >> 64, c & (2**64 - 1)]
    return np.array(words, dtype=np.uint64)


_POW5 = _powers_of_five()
_EXACT = np.array([10.0**k for k in range(23)], dtype=np.float64)  # exactly representable


@numba.njit(cache=True, nogil=True, inline="always")
def _mul128(a: np.uint64, b: np.uint64) -> tuple[np.uint64, np.uint64]:
    """(high, low) 64-bit words of the 128-bit product a * b."""
    m32 = np.uint64(0xFFFFFFFF)
    s32 = np.uint64(32)
    a_lo, a_hi = a & m32, a >> s32
    b_lo, b_hi = b & m32, b >> s32
    p0 = a_lo * b_lo
    p1 = a_lo * b_hi
    p2 = a_hi * b_lo
    p3 = a_hi * b_hi
    mid = (p0 >> s32) + (p1 & m32) + (p2 & m32)
    low = (p0 & m32) | (mid << s32)
    high = p3 + (p1 >> s32) + (p2 >> s32) + (mid >> s32)
    return high, low


@numba.njit(cache=True, nogil=True, inline="always")
def _lemire(w: np.uint64, q: int, pow5: NDArray[np.uint64]) -> np.int64:
    """The float64 bits of w * 10**q (w != 0, q in range), or -1 where the result is subnormal
    or overflows (left to the careful path)."""
    one = np.uint64(1)
    lz = 0
    while (w >> np.uint64(63)) == np.uint64(0):
        w = w << one
        lz += 1
    index = 2 * (q - _SMALLEST_Q)
    high, low = _mul128(w, pow5[index])
    if (high & np.uint64(0x1FF)) == np.uint64(0x1FF):
        high2, _low2 = _mul128(w, pow5[index + 1])
        low = low + high2
        if high2 > low:
            high = high + one
    upper = int(high >> np.uint64(63))
    shift = np.uint64(upper + 9)
    mantissa = high >> shift
    power2 = (((152170 + 65536) * q) >> 16) + 63 + upper - lz + 1023
    if power2 <= 0:
        return np.int64(-1)
    if low <= one and -4 <= q <= 23 and (mantissa & np.uint64(3)) == one and (mantissa << shift) == high:
        mantissa = mantissa & ~one
    mantissa = mantissa + (mantissa & one)
    mantissa = mantissa >> one
    if mantissa >= (np.uint64(2) << np.uint64(52)):
        mantissa = one << np.uint64(52)
        power2 += 1
    mantissa = mantissa & ~(one << np.uint64(52))
    if power2 >= 0x7FF:
        return np.int64(-1)
    return np.int64(mantissa | (np.uint64(power2) << np.uint64(52)))


@numba.njit(cache=True, nogil=True, inline="always")
def _number(  # noqa: C901, PLR0911, PLR0912, PLR0915 - one scan of one field
    buf: NDArray[np.uint8],
    i: int,
    n: int,
    pow5: NDArray[np.uint64],
    bits: NDArray[np.uint64],
    as_float: NDArray[np.float64],
) -> tuple[float, int]:
    """(value, index after the number) of the field starting at buf[i] (spaces skipped), or
    (nan, -1) where it is not a number this parser takes."""
    while i < n and (buf[i] == 32 or buf[i] == 9):
        i += 1
    neg = False
    if i < n and (buf[i] == 45 or buf[i] == 43):
        neg = buf[i] == 45
        i += 1
    w = np.uint64(0)
    digits = 0  # significant digits in w
    seen = 0  # digits of any kind
    q = 0
    ten = np.uint64(10)
    point = False  # past the decimal point: each digit there divides by ten
    while i < n:
        c = buf[i]
        if 48 <= c <= 57:
            seen += 1
            if digits > 0 or c != 48:
                if digits == 19:
                    return np.nan, -1
                w = w * ten + np.uint64(c - 48)
                digits += 1
            if point:
                q -= 1
        elif c == 46 and not point:
            point = True
        else:
            break
        i += 1
    if seen == 0:
        return np.nan, -1
    if i < n and (buf[i] == 101 or buf[i] == 69):
        i += 1
        eneg = False
        if i < n and (buf[i] == 45 or buf[i] == 43):
            eneg = buf[i] == 45
            i += 1
        e = 0
        edigits = 0
        while i < n and 48 <= buf[i] <= 57:
            e = e * 10 + int(buf[i] - 48)
            edigits += 1
            i += 1
        if edigits == 0 or edigits > 5:
            return np.nan, -1
        q += -e if eneg else e
    if w == np.uint64(0):
        return (-0.0 if neg else 0.0), i
    if w <= np.uint64(1 << 53) and -22 <= q <= 22:
        value = float(w) * _EXACT[q] if q >= 0 else float(w) / _EXACT[-q]
        return (-value if neg else value), i
    if q < _SMALLEST_Q or q > _LARGEST_Q:
        return np.nan, -1
    b = _lemire(w, q, pow5)
    if b < 0:
        return np.nan, -1
    bits[0] = np.uint64(b)
    value = as_float[0]  # the same 8 bytes
    return (-value if neg else value), i


def parse_float(text: str) -> float | None:
    """One number as the column parser reads it (None where it would defer to the careful path)."""
    raw = np.frombuffer(text.encode(), dtype=np.uint8)
    scratch = np.zeros(1, dtype=np.uint64)
    value, end = _number(raw, 0, raw.shape[0], _POW5, scratch, scratch.view(np.float64))
    if end < 0 or end != raw.shape[0]:
        return None
    return float(value)


@numba.njit(cache=True, nogil=True)
def _columns(  # noqa: C901, PLR0911, PLR0912 - one scan of the text
    buf: NDArray[np.uint8],
    delimiter: int,
    slot: NDArray[np.int64],
    width: int,
    out: NDArray[np.float64],
    pow5: NDArray[np.uint64],
) -> tuple[int, int]:
    """Parse whole lines of ``buf`` into out rows: field f goes to column slot[f] (-1: skipped).
    Returns (rows parsed, -1) or (rows parsed before the line that stopped it, its index)."""
    n = buf.shape[0]
    bits = np.zeros(1, dtype=np.uint64)
    as_float = bits.view(np.float64)
    need = 0
    for f in range(slot.shape[0]):
        if slot[f] >= 0:
            need = f + 1
    row = 0
    i = 0
    while i < n:
        if row >= out.shape[0]:
            return row, -2  # out is full
        f = 0
        filled = 0
        while True:
            if f < slot.shape[0] and slot[f] >= 0:
                value, j = _number(buf, i, n, pow5, bits, as_float)
                if j < 0:
                    return row, row
                out[row, slot[f]] = value
                filled += 1
                i = j
                while i < n and (buf[i] == 32 or buf[i] == 9):
                    i += 1
            else:
                while i < n and buf[i] != delimiter and buf[i] != 10 and buf[i] != 13:
                    c = buf[i]
                    if c == 11 or c == 12 or c == 28 or c == 29 or c == 30 or c >= 0x80:  # noqa: PLR1714
                        return row, row  # where splitlines breaks lines, or not ASCII: the careful path
                    i += 1
            if i >= n:
                break
            c = buf[i]
            if c == delimiter:
                f += 1
                i += 1
                continue
            if c == 13:
                if i + 1 < n and buf[i + 1] == 10:
                    i += 1
                else:
                    return row, row
            if buf[i] != 10:
                return row, row
            i += 1
            break
        if filled < width or f + 1 < need:
            return row, row
        row += 1
    return row, -1


def parse_into(data: bytes, delimiter: str, cols: list[int], out: NDArray[np.float64]) -> bool:
    """Numbers of fields ``cols`` (0-based) of the lines of ``data`` (whole lines, the last
    newline optional) into ``out`` (exactly one row per line, len(cols) columns). False where a
    line is one this parser does not take, or the line count differs. Releases the GIL."""
    buf = np.frombuffer(data, dtype=np.uint8)
    slot = np.full(max(cols) + 1, -1, dtype=np.int64)
    for j, c in enumerate(cols):
        slot[c] = j
    rows, stop = _columns(buf, ord(delimiter), slot, len(cols), out, _POW5)
    return bool(stop == -1 and rows == out.shape[0])


_BLOCK = 1 << 24


def hand_parse_plain(
    path: Path, body_at: int, cols: Sequence[int], layout: Any
) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """(N, 7) numbers of the chosen columns and the line numbers (N,), parsed straight from the
    file's bytes (text_numbers: correctly rounded, as float() and numpy), blocks of lines on two
    threads; None where anything needs the careful path (an empty or unusual line, a field that
    is not a plain decimal number, a non-finite number)."""
    try:
        size = path.stat().st_size
        with path.open("rb") as fh, ThreadPoolExecutor(max_workers=2) as pool:
            fh.seek(body_at)
            first = fh.read(1 << 16)
            per_line = max(1, len(first) // max(1, first.count(b"\n")))
            out = np.empty((int((size - body_at) / per_line * 1.02) + 16, len(cols)), dtype=np.float64)
            fh.seek(body_at)
            done, carry, final = 0, b"", False
            running: list[Future[bool]] = []
            while not final:
                block = fh.read(_BLOCK)
                final = not block
                data = carry + block
                cut = len(data) if final else data.rfind(b"\n") + 1
                data, carry = data[:cut], data[cut:]
                rows = data.count(b"\n") + (1 if data and not data.endswith(b"\n") else 0)
                if done + rows > out.shape[0]:  # more lines than guessed: grow, once the others are done
                    if not all(f.result() for f in running):
                        return None
                    running = []
                    grown = np.empty((max(2 * out.shape[0], done + rows), len(cols)), dtype=np.float64)
                    grown[:done] = out[:done]
                    out = grown
                if rows:
                    running.append(
                        pool.submit(parse_into, data, layout.delimiter, list(cols), out[done : done + rows])
                    )
                    done += rows
                if len(running) > 2 and not running.pop(0).result():
                    return None
            if not all(f.result() for f in running):
                return None
    except OSError:
        return None
    data_out = out[:done]
    if done == 0 or not np.isfinite(data_out).all():
        return None
    first_line = layout.header_line + 1
    return data_out, np.arange(first_line, first_line + done, dtype=np.int64)
