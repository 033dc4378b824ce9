"""ROS messages as JSON (the layout Foxglove and rosbridge use): reading a vector and a header
stamp out of one, and the JSON schemas of the types impercept writes."""

from __future__ import annotations

import io
from typing import Any

import numba
import numpy as np
import pyarrow as pa
from numpy.typing import NDArray
from pyarrow import json as pa_json

__all__ = ["decode_json_batch", "json_schema", "stamp_ns", "vector"]


def vector(msg: Any, path: tuple[str, ...]) -> tuple[float, float, float]:
    """msg[path...] as (x, y, z); KeyError/TypeError/ValueError when the message lacks it."""
    node = msg
    for key in path:
        node = node[key]
    return float(node["x"]), float(node["y"]), float(node["z"])


def stamp_ns(msg: Any) -> int | None:
    """header.stamp in ns (sec + nanosec, or ROS 1's nsec); None when absent or zero."""
    try:
        stamp = msg["header"]["stamp"]
        sec = int(stamp.get("sec", stamp.get("secs", 0)))
        nsec = int(stamp.get("nanosec", stamp.get("nsec", stamp.get("nsecs", 0))))
    except (KeyError, TypeError, AttributeError, ValueError):
        return None
    ns = sec * 1_000_000_000 + nsec
    return ns or None


@numba.njit(cache=True, nogil=True)
def _lines(
    buf: NDArray[np.uint8], start: NDArray[np.int64], end: NDArray[np.int64]
) -> tuple[NDArray[np.uint8], bool]:
    """The messages buf[start[i]:end[i]] one per line (newline-delimited JSON), and False where
    one holds a line break itself (then each is parsed on its own)."""
    total = 0
    for i in range(start.shape[0]):
        total += end[i] - start[i] + 1
    out = np.empty(total, dtype=np.uint8)
    k = 0
    for i in range(start.shape[0]):
        for j in range(start[i], end[i]):
            c = buf[j]
            if c in (10, 13):
                return out[:0], False
            out[k] = c
            k += 1
        out[k] = 10
        k += 1
    return out, True


_STAMP = pa.struct([(name, pa.int64()) for name in ("sec", "secs", "nanosec", "nsec", "nsecs")])


def _schema(where: tuple[str, ...]) -> pa.Schema:
    node: pa.DataType = pa.struct([(a, pa.float64()) for a in "xyz"])
    for key in reversed(where[1:]):
        node = pa.struct([(key, node)])
    return pa.schema([(where[0], node), ("header", pa.struct([("stamp", _STAMP)]))])


def _child(struct: pa.StructArray, name: str) -> pa.Array:
    """A field of a struct array, null where the struct is."""
    return struct.flatten()[struct.type.get_field_index(name)]


def _first_set(*columns: pa.Array) -> NDArray[np.int64]:
    """Per row, the first of ``columns`` that is set (JSON's stamp field names), else 0."""
    out = np.zeros(len(columns[0]), dtype=np.int64)
    done = np.zeros(len(columns[0]), dtype=np.bool_)
    for col in columns:
        valid = ~np.asarray(col.is_null(), dtype=np.bool_)
        take = valid & ~done
        out[take] = np.asarray(col.fill_null(0), dtype=np.int64)[take]
        done |= valid
    return out


def _table(
    buf: NDArray[np.uint8], start: NDArray[np.int64], end: NDArray[np.int64], where: tuple[str, ...]
) -> pa.Table | None:
    """The messages as a table of the schema of ``where`` and the header stamp, or None."""
    if start.shape[0] == 0 or not where:
        return None
    lines, plain = _lines(buf, start, end)
    if not plain or lines.tobytes().find(b"null") >= 0:
        return None
    try:
        table = pa_json.read_json(
            io.BytesIO(lines.tobytes()),
            read_options=pa_json.ReadOptions(block_size=max(1 << 20, int(lines.shape[0]) + 1)),
            parse_options=pa_json.ParseOptions(
                explicit_schema=_schema(where), unexpected_field_behavior="ignore"
            ),
        )
    except pa.ArrowException:
        return None
    return table if table.num_rows == start.shape[0] else None


def decode_json_batch(
    buf: NDArray[np.uint8], start: NDArray[np.int64], end: NDArray[np.int64], where: tuple[str, ...]
) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
    """N JSON messages in bulk (pyarrow's JSON reader): header stamps (N,) [ns] as ``stamp_ns``
    gives them (0 where it gives None) and the (x, y, z) at ``where`` (N, 3); None where any
    message needs json.loads to be read exactly as it reads it (a line break, a null, a field
    missing or of another type), which then also says what is wrong."""
    table = _table(buf, start, end, where)
    if table is None:
        return None
    node = table.column(where[0]).combine_chunks()
    for key in [*where[1:], None]:
        if node.null_count:
            return None
        if key is not None:
            node = _child(node, key)
    values = np.empty((table.num_rows, 3), dtype=np.float64)
    for a, axis in enumerate("xyz"):
        col = _child(node, axis)
        if col.null_count:
            return None
        values[:, a] = np.asarray(col, dtype=np.float64)
    stamp = _child(table.column("header").combine_chunks(), "stamp")
    sec = _first_set(_child(stamp, "sec"), _child(stamp, "secs"))
    nsec = _first_set(_child(stamp, "nanosec"), _child(stamp, "nsec"), _child(stamp, "nsecs"))
    head = sec * np.int64(1_000_000_000) + nsec
    head[np.asarray(stamp.is_null(), dtype=np.bool_)] = 0
    return head, values


_VEC3 = {
    "type": "object",
    "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
}
_HEADER = {
    "type": "object",
    "properties": {
        "stamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nanosec": {"type": "integer"}},
        },
        "frame_id": {"type": "string"},
    },
}


def json_schema(ros: str) -> dict[str, Any]:
    """JSON schema of the message types impercept writes."""
    if ros == "geometry_msgs/WrenchStamped":
        body = {"wrench": {"type": "object", "properties": {"force": _VEC3, "torque": _VEC3}}}
    elif ros == "geometry_msgs/PointStamped":
        body = {"point": _VEC3}
    else:
        raise ValueError(ros)
    return {"title": ros, "type": "object", "properties": {"header": _HEADER, **body}}
