"""When the bulk decoder (cdr_fast) may take a topic instead of rosbags' deserialiser: a type and
field it knows, with the standard definition; otherwise NeedsGenericError, and the reader falls
back on rosbags, which decodes anything or says what is wrong with the message."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys import get_types_from_idl, get_types_from_msg
from rosbags.typesys.store import Typestore

from impercept.read.ros.cdr_fast import decode_messages, definition_matches, fast_kind
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.types import field_path, typestore

__all__ = ["NeedsGenericError", "decode_all", "full_type_name", "layout_for", "parse_definition"]


class NeedsGenericError(Exception):
    """The fast path cannot decode this file exactly; rosbags' deserialiser will."""


def full_type_name(schema_name: str) -> str:
    """'geometry_msgs/msg/WrenchStamped' from it or from 'geometry_msgs/WrenchStamped'."""
    return schema_name if "/msg/" in schema_name else schema_name.replace("/", "/msg/", 1)


def parse_definition(encoding: str, text: str, full: str) -> Any:
    """rosbags field definitions from a message definition (ros2msg, ros2idl or ros1msg); None
    where the file has none (rosbags then uses its own); NeedsGenericError where it is in a form
    not checked here."""
    if not text.strip():
        return None
    try:
        if encoding in ("ros2msg", "ros1msg"):
            return get_types_from_msg(text, full)
        if encoding == "ros2idl":
            return get_types_from_idl(text)
    except Exception:
        raise NeedsGenericError from None
    raise NeedsGenericError


def layout_for(
    ros: str, role: str, cfg: TopicConfig, defs: Any, full: str, *, reference: Typestore | None = None
) -> int:
    """The cdr_fast layout for a topic of type ``ros`` read as ``role``, its file's definitions
    ``defs`` (or None) checked against the standard ones (``reference``'s, by default ROS 2
    Humble's); NeedsGenericError where it does not apply."""
    kind = fast_kind(ros, field_path(ros, cfg.field(role)), cfg.joints)
    if kind is None:
        raise NeedsGenericError
    ref = (reference or typestore()).fielddefs
    if defs is not None and not definition_matches(full, defs, ref):
        raise NeedsGenericError
    return kind


def decode_all(
    buf: NDArray[np.uint8], start: NDArray[np.int64], end: NDArray[np.int64], kind: int, *, ros1: bool = False
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Header stamps (N,) [ns] and values (N, 3) of every message, or NeedsGenericError where
    one does not decode (rosbags then gives that message's own error)."""
    head, values, ok = decode_messages(buf, start, end, kind, ros1=ros1)
    if not ok.all():
        raise NeedsGenericError
    return head, values
