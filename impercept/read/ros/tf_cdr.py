"""tf2_msgs/TFMessage decoded in bulk: many serialised messages in one byte buffer -> arrays of
their transforms, with a numba kernel (no Python object per message).

ROS 2 CDR: a 4-byte encapsulation header (0x00 0x01 little-endian, 0x00 0x00 big-endian), then,
aligned relative to the byte after it, uint32 count and per TransformStamped: int32 sec, uint32
nanosec, string frame_id (uint32 length with its NUL, the bytes), string child_frame_id, then
translation (3 float64, aligned to 8) and rotation (4 float64). ROS 1: little-endian, unaligned,
uint32 count, and per transform uint32 seq, uint32 secs, uint32 nsecs, string frame_id (uint32
length, no NUL), string child_frame_id, 7 float64. A message the kernel cannot walk is flagged;
the caller then decodes the topic with rosbags, which gives the message's own error.
"""

from __future__ import annotations

import sys
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["TfArrays", "decode_tf", "name_hashes", "same_names"]

_HOST_BIG = sys.byteorder == "big"
_MIN_TRANSFORM = 8 + 4 + 4 + 56
"""The fewest bytes one serialised TransformStamped takes (stamp, two empty strings, 7 doubles)."""

TfArrays = tuple[
    NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64],
    NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_],
]  # fmt: skip
"""(message index, stamp [ns] (0: unset), frame_id start, length, child_frame_id start, length
(T,) into the buffer, translation + rotation (T, 7), ok per message (M,))."""


@numba.njit(cache=True, nogil=True)
def _u32(buf: Any, at: int, big: bool) -> int:
    # np.int64, not int(): numba makes int(uint8) unsigned, and unsigned with signed a float
    b0, b1, b2, b3 = np.int64(buf[at]), np.int64(buf[at + 1]), np.int64(buf[at + 2]), np.int64(buf[at + 3])
    if big:
        return int((b0 << 24) | (b1 << 16) | (b2 << 8) | b3)
    return int((b3 << 24) | (b2 << 16) | (b1 << 8) | b0)


@numba.njit(cache=True, nogil=True)
def _f64(buf: Any, at: int, swap: bool, raw: Any, as_float: Any) -> float:
    for i in range(8):
        raw[i] = buf[at + 7 - i] if swap else buf[at + i]
    return float(as_float[0])


@numba.njit(cache=True, nogil=True)
def _align(pos: int, base: int, to: int, ros1: bool) -> int:
    return pos if ros1 else pos + (to - (pos - base) % to) % to


@numba.njit(cache=True, nogil=True)
def _string(buf: Any, pos: int, base: int, big: bool, ros1: bool, e: int) -> tuple[int, int, int]:
    """(start, length without a NUL, position after) of the string at pos; length -1 if cut off."""
    pos = _align(pos, base, 4, ros1)
    if pos + 4 > e:
        return 0, -1, pos
    n = _u32(buf, pos, big)
    start = pos + 4
    if start + n > e:
        return 0, -1, pos
    length = n if ros1 else max(n - 1, 0)  # ROS 2 counts the NUL
    return start, length, start + n


@numba.njit(cache=True, nogil=True)
def _kernel(  # noqa: C901, PLR0912 - one walk through each message, in one function for speed
    buf: Any, starts: Any, ends: Any, ros1: bool,
    msg: Any, stamp: Any, f0: Any, fl: Any, c0: Any, cl: Any, vals: Any, ok: Any,
) -> int:  # fmt: skip
    word = np.zeros(1, dtype=np.uint64)
    raw, as_float = word.view(np.uint8), word.view(np.float64)
    t = 0
    for m in range(starts.shape[0]):
        s, e = starts[m], ends[m]
        ok[m] = False
        big = False
        if ros1:
            base = s
        else:
            if e - s < 8 or buf[s] != 0 or buf[s + 1] > 1:
                continue
            big = buf[s + 1] == 0
            base = s + 4
        swap = big != _HOST_BIG
        pos = base
        if pos + 4 > e:
            continue
        count = _u32(buf, pos, big)
        pos += 4
        first = t
        good = True
        for _ in range(count):
            if t >= msg.shape[0]:
                good = False
                break
            if ros1:
                pos += 4  # seq
            pos = _align(pos, base, 4, ros1)
            if pos + 8 > e:
                good = False
                break
            sec = _u32(buf, pos, big)
            if not ros1 and sec >= 2_147_483_648:
                sec -= 4_294_967_296  # int32
            nsec = _u32(buf, pos + 4, big)
            pos += 8
            a, la, pos = _string(buf, pos, base, big, ros1, e)
            b, lb, pos = _string(buf, pos, base, big, ros1, e)
            pos = _align(pos, base, 8, ros1)
            if la < 0 or lb < 0 or pos + 56 > e:
                good = False
                break
            msg[t], stamp[t], f0[t], fl[t], c0[t], cl[t] = m, sec * 1_000_000_000 + nsec, a, la, b, lb
            for k in range(7):
                vals[t, k] = _f64(buf, pos + 8 * k, swap, raw, as_float)
            pos += 56
            t += 1
        if good and (pos == e if ros1 else 0 <= e - pos < 4):  # ROS 2: up to 3 bytes of padding
            ok[m] = True
        else:
            t = first
    return t


def decode_tf(
    buf: NDArray[np.uint8], starts: NDArray[np.int64], ends: NDArray[np.int64], *, ros1: bool
) -> TfArrays:
    """Every transform of the messages ``buf[starts[i]:ends[i]]`` (see TfArrays)."""
    cap = int((ends - starts).sum()) // _MIN_TRANSFORM + 1
    msg = np.empty(cap, dtype=np.int64)
    stamp = np.empty(cap, dtype=np.int64)
    f0, fl, c0, cl = (np.empty(cap, dtype=np.int64) for _ in range(4))
    vals = np.empty((cap, 7), dtype=np.float64)
    ok = np.zeros(starts.shape[0], dtype=np.bool_)
    n = _kernel(buf, starts, ends, ros1, msg, stamp, f0, fl, c0, cl, vals, ok)
    return msg[:n], stamp[:n], f0[:n], fl[:n], c0[:n], cl[:n], vals[:n], ok


@numba.njit(cache=True, nogil=True)
def name_hashes(buf: Any, f0: Any, fl: Any, c0: Any, cl: Any) -> Any:
    """A 64-bit FNV-1a hash (T,) of each transform's (frame_id, child_frame_id) bytes."""
    prime = np.uint64(1099511628211)
    out = np.empty(f0.shape[0], dtype=np.uint64)
    for i in range(f0.shape[0]):
        x = np.uint64(14695981039346656037)
        for j in range(fl[i]):
            x = (x ^ np.uint64(buf[f0[i] + j])) * prime
        x = (x ^ np.uint64(256)) * prime  # between the two names (no byte has this value)
        for j in range(cl[i]):
            x = (x ^ np.uint64(buf[c0[i] + j])) * prime
        out[i] = x
    return out


@numba.njit(cache=True, nogil=True)
def same_names(buf: Any, f0: Any, fl: Any, c0: Any, cl: Any, rep: Any) -> bool:
    """Whether each transform i has the very name bytes of transform rep[i] (no hash collision)."""
    for i in range(f0.shape[0]):
        r = rep[i]
        if fl[i] != fl[r] or cl[i] != cl[r]:
            return False
        for j in range(fl[i]):
            if buf[f0[i] + j] != buf[f0[r] + j]:
                return False
        for j in range(cl[i]):
            if buf[c0[i] + j] != buf[c0[r] + j]:
                return False
    return True
