"""ROS message types impercept reads: their names, where their (x, y, z) is, their header stamps,
and the rosbags typestore for files that carry no definitions."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = [
    "ENCODER_COUNTS_MSG",
    "FORCE_TYPES",
    "JOINT_TYPES",
    "POSITION_TYPES",
    "VALUE_PATHS",
    "attr_path",
    "field_path",
    "message_stamp_ns",
    "ros1_typestore",
    "ros_type",
    "typestore",
]

FORCE_TYPES = ("geometry_msgs/WrenchStamped",)
POSITION_TYPES = ("geometry_msgs/PoseStamped", "geometry_msgs/PointStamped")
JOINT_TYPES = ("impercept_msgs/EncoderCounts", "sensor_msgs/JointState")
"""Joint positions, preferred to a tip position where a log has both (what an arm measures)."""

VALUE_PATHS = {
    "geometry_msgs/WrenchStamped": ("wrench", "force"),
    "geometry_msgs/PointStamped": ("point",),
    "geometry_msgs/PoseStamped": ("pose", "position"),
}
"""The usual field of each vector type's (x, y, z)."""

ENCODER_COUNTS_MSG = """\
# Encoder counts of the arm's joints, as read from the quadrature decoders.
std_msgs/Header header
int64[] counts
"""


def ros_type(schema_name: str) -> str:
    """'geometry_msgs/msg/WrenchStamped' (ROS 2) and 'geometry_msgs/WrenchStamped' alike."""
    return schema_name.replace("/msg/", "/")


def field_path(kind: str, custom: Sequence[str] | None) -> tuple[str, ...]:
    """Where the (x, y, z) of a message of type ``kind`` is: ``custom`` (a config's
    ``force_field``/``position_field``, split at dots) if set, else the type's usual field
    (wrench.force, point, pose.position)."""
    if custom:
        return tuple(custom)
    return VALUE_PATHS.get(kind, ())


@functools.cache
def ros1_typestore() -> Typestore:
    """ROS 1 Noetic's types plus impercept_msgs/msg/EncoderCounts: the standard ROS 1 definitions."""
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg(ENCODER_COUNTS_MSG, "impercept_msgs/msg/EncoderCounts"))
    return store


@functools.cache
def typestore() -> Typestore:
    """ROS 2 Humble's types plus impercept_msgs/msg/EncoderCounts (for files without definitions)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(ENCODER_COUNTS_MSG, "impercept_msgs/msg/EncoderCounts"))
    return store


def attr_path(msg: Any, path: Sequence[str]) -> Any:
    """msg.a.b... for path ("a", "b", ...) of a decoded ROS message."""
    for key in path:
        msg = getattr(msg, key)
    return msg


def message_stamp_ns(msg: Any) -> int | None:
    """header.stamp of a decoded ROS 1 or ROS 2 message in ns; None when absent or zero."""
    try:
        st = msg.header.stamp
    except AttributeError:
        return None
    ns = int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", getattr(st, "nsec", 0)))
    return ns or None
