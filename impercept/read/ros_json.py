"""ROS messages as JSON (the layout Foxglove and rosbridge use): reading a vector and a header
stamp out of one, and the JSON schemas of the types impercept writes."""

from __future__ import annotations

from typing import Any

__all__ = ["json_schema", "stamp_ns", "vector"]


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
