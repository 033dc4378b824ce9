"""ROS message types as JSON (the layout Foxglove and rosbridge use), shared by the readers."""

from __future__ import annotations

from typing import Any

__all__ = ["FORCE_TYPES", "POSITION_TYPES", "field_path", "json_schema", "ros_type", "stamp_ns", "vector"]

FORCE_TYPES = ("geometry_msgs/WrenchStamped",)
POSITION_TYPES = ("geometry_msgs/PoseStamped", "geometry_msgs/PointStamped")


def ros_type(schema_name: str) -> str:
    """'geometry_msgs/msg/WrenchStamped' (ROS 2) and 'geometry_msgs/WrenchStamped' alike."""
    return schema_name.replace("/msg/", "/")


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


VALUE_PATHS = {
    "geometry_msgs/WrenchStamped": ("wrench", "force"),
    "geometry_msgs/PointStamped": ("point",),
    "geometry_msgs/PoseStamped": ("pose", "position"),
}


def field_path(kind: str, cfg: Any, role: str) -> tuple[str, ...]:
    """Where the (x, y, z) of a message is: ``[mcap]``/``[ros]`` ``{role}_field = "a.b"`` if set
    (role: force or position), else the type's usual field (wrench.force, point, pose.position)."""
    custom = cfg.get(f"{role}_field") if hasattr(cfg, "get") else None
    if custom:
        return tuple(str(custom).split("."))
    return VALUE_PATHS.get(kind, ())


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
