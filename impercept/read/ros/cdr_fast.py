"""Fixed-layout ROS messages decoded in bulk: many serialised messages in one byte buffer ->
numpy arrays, with a numba kernel. Shared by the MCAP and ROS bag readers.

Known layouts (as in ROS 2 Humble and ROS 1, checked against the definitions a file carries):
geometry_msgs WrenchStamped (wrench.force), PointStamped (point), PoseStamped (pose.position):
``header`` then three float64; impercept_msgs/EncoderCounts: ``header`` + int64[] counts;
sensor_msgs/JointState: ``header`` + string[] name + float64[] position (+ ...).

ROS 2 CDR: a 4-byte encapsulation header (0x00 0x00 big-endian, 0x00 0x01 little-endian), then
the data with every primitive aligned to its size relative to the byte after that header;
``header.stamp`` is int32 sec + uint32 nanosec, ``frame_id`` a uint32 length (with its NUL) and
the bytes. ROS 1: little-endian, unaligned, ``header`` = uint32 seq + uint32 secs + uint32 nsecs
+ string (or, for ROS 2 types written in ROS 1 serialisation, without the seq). Messages the
kernel cannot decode (another encapsulation, truncated, not exactly three counts or joints) are
flagged, and the caller decodes them with rosbags, which gives the message's own error.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "KIND_COUNTS",
    "KIND_JOINTS",
    "KIND_VECTOR",
    "decode_messages",
    "definition_matches",
    "fast_kind",
    "join_blobs",
]

KIND_VECTOR, KIND_COUNTS, KIND_JOINTS = 0, 1, 2
_KINDS = {
    "geometry_msgs/WrenchStamped": (KIND_VECTOR, ("wrench", "force")),
    "geometry_msgs/PointStamped": (KIND_VECTOR, ("point",)),
    "geometry_msgs/PoseStamped": (KIND_VECTOR, ("pose", "position")),
    "impercept_msgs/EncoderCounts": (KIND_COUNTS, ()),
    "sensor_msgs/JointState": (KIND_JOINTS, ()),
}

OK, BAD = 0, 1
_HOST_BIG = sys.byteorder == "big"


def fast_kind(ros: str, field: tuple[str, ...], joint_names: Any) -> int | None:
    """The kernel's layout for a message type ('geometry_msgs/WrenchStamped') read at ``field``
    (the field path the reader wants), or None where only the generic decoder will do (another
    type, another field, or JointState with named joints to pick)."""
    kind = _KINDS.get(ros)
    if kind is None:
        return None
    if kind[0] == KIND_VECTOR and tuple(field) != kind[1]:
        return None
    if kind[0] == KIND_JOINTS and joint_names is not None:
        return None
    return kind[0]


def definition_matches(full_type: str, defs: Mapping[str, Any], reference: Mapping[str, Any]) -> bool:
    """Whether ``defs`` (rosbags field definitions parsed from a file, type name -> (consts,
    fields)) define ``full_type`` ('geometry_msgs/msg/WrenchStamped') and every type it nests
    exactly as ``reference`` (the typestore the fast layouts were written for) does."""
    todo, seen = [full_type], set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if name not in defs or name not in reference:
            return False
        mine, ref = defs[name][1], reference[name][1]
        if list(mine) != list(ref):
            return False
        for _field, (node, arg) in ref:
            if getattr(node, "name", "") == "NAME":
                todo.append(str(arg))
    return True


def join_blobs(blobs: list[bytes]) -> tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64]]:
    """Serialised messages -> one buffer (M,) uint8 and each message's start and end (N,) in it."""
    lengths = np.fromiter((len(b) for b in blobs), dtype=np.int64, count=len(blobs))
    ends = np.cumsum(lengths)
    starts = ends - lengths
    buf = np.frombuffer(b"".join(blobs), dtype=np.uint8)
    return buf, starts, ends


def decode_messages(
    buf: NDArray[np.uint8],
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    kind: int,
    *,
    ros1: bool = False,
    ros1_seq: bool = True,
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """Decode N messages of one layout (``kind``) held in ``buf[starts[i]:ends[i]]``; ``ros1``:
    ROS 1 serialisation, whose header starts with uint32 seq (``ros1_seq``, as in ROS 1's
    std_msgs/Header) or not (ROS 2 message types written in ROS 1 serialisation, as rosbags'
    writer does with a ROS 2 typestore).

    Returns header stamps (N,) [ns] (sec * 1e9 + nanosec, 0 where unset), the values (N, 3)
    (the vector in the message's unit, or the three counts / joint positions as float64), and
    ok (N,): False where the kernel could not decode a message (values NaN, stamp 0 there).
    """
    n = starts.shape[0]
    stamps = np.empty(n, dtype=np.int64)
    values = np.empty((n, 3), dtype=np.float64)
    status = np.empty(n, dtype=np.int8)
    if n:
        _kernel(buf, starts, ends, kind, ros1, ros1_seq, stamps, values, status)
    return stamps, values, status == OK


@numba.njit(cache=True, nogil=True, inline="always")
def _u32(buf: Any, at: int, big: bool) -> int:
    """The uint32 at ``buf[at]`` (big- or little-endian), as int64."""
    b0, b1, b2, b3 = int(buf[at]), int(buf[at + 1]), int(buf[at + 2]), int(buf[at + 3])
    if big:
        return (b0 << 24) | (b1 << 16) | (b2 << 8) | b3
    return (b3 << 24) | (b2 << 16) | (b1 << 8) | b0


@numba.njit(cache=True, nogil=True)
def _kernel(  # noqa: C901, PLR0912, PLR0915 - one walk through each message, in one function for speed
    buf: Any,
    starts: Any,
    ends: Any,
    kind: int,
    ros1: bool,
    ros1_seq: bool,
    stamps: Any,
    values: Any,
    status: Any,
) -> None:
    word = np.zeros(1, dtype=np.uint64)
    raw, as_float, as_int = word.view(np.uint8), word.view(np.float64), word.view(np.int64)
    for m in range(starts.shape[0]):
        s, e = starts[m], ends[m]
        ok = False
        for _once in range(1):  # break = give up on this message
            big = False
            if ros1:
                base = s
                if e - s < 16:
                    break
                pos = s + 4 if ros1_seq else s  # seq
                sec = np.int64(_u32(buf, pos, False))
                nsec = np.int64(_u32(buf, pos + 4, False))
            else:
                if e - s < 16 or buf[s] != 0 or buf[s + 1] > 1:
                    break
                big = buf[s + 1] == 0
                base = s + 4
                pos = base
                sec = np.int64(_u32(buf, pos, big))
                if sec >= 2**31:
                    sec -= np.int64(2**32)  # int32
                nsec = np.int64(_u32(buf, pos + 4, big))
            pos += 8
            pos += 4 + _u32(buf, pos, big)  # frame_id
            if pos > e:
                break
            stamps[m] = sec * np.int64(1_000_000_000) + nsec  # in int64: an epoch's ns exceed 2**53
            if kind == KIND_JOINTS:  # string[] name
                if not ros1:
                    pos += (4 - (pos - base) % 4) % 4
                if pos + 4 > e:
                    break
                count = _u32(buf, pos, big)
                pos += 4
                for _ in range(count):
                    if not ros1:
                        pos += (4 - (pos - base) % 4) % 4
                    if pos + 4 > e:
                        break
                    pos += 4 + _u32(buf, pos, big)
                if pos > e:
                    break
            if kind != KIND_VECTOR:  # the sequence's length: exactly three
                if not ros1:
                    pos += (4 - (pos - base) % 4) % 4
                if pos + 4 > e or _u32(buf, pos, big) != 3:
                    break
                pos += 4
            if not ros1:
                pos += (8 - (pos - base) % 8) % 8
            if pos + 24 > e:
                break
            swap = big != _HOST_BIG
            for a in range(3):
                at = pos + 8 * a
                if swap:
                    for i in range(8):
                        raw[i] = buf[at + 7 - i]
                else:
                    for i in range(8):
                        raw[i] = buf[at + i]
                values[m, a] = float(as_int[0]) if kind == KIND_COUNTS else as_float[0]
            ok = True
        status[m] = OK if ok else BAD
        if not ok:
            stamps[m] = 0
            values[m, 0] = np.nan
            values[m, 1] = np.nan
            values[m, 2] = np.nan
