"""Read: logs of any supported format -> uniform samples in the base frame (Recording)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.kinematics.apply import to_base_frame
from impercept.kinematics.profile import load_profile
from impercept.read import csv_log as _csv_log  # noqa: F401 - registers the reader
from impercept.read import mcap_log as _mcap_log  # noqa: F401 - registers the reader
from impercept.read import rosbag_log as _rosbag_log  # noqa: F401 - registers the reader
from impercept.read.base import LogReader, find_reader, register_reader, registered_readers
from impercept.read.records import Recording, Streams
from impercept.read.resample import resample_uniform
from impercept.read.sanity import check_force_alive

__all__ = [
    "LogReader",
    "Recording",
    "Streams",
    "find_reader",
    "read_log",
    "register_reader",
    "registered_readers",
    "resample_uniform",
]


def read_log(path: Path | str, config: Mapping[str, Any] | None = None) -> Recording:
    """Read any supported log, turn joint positions into the base frame, resample uniformly.

    ``config["kinematics"]``: a kinematic profile file (default: the Mini-Robot's).
    """
    p = Path(path)
    cfg = config or {}
    streams = find_reader(p).read(p, cfg)
    if streams.q is not None:
        kin = cfg.get("kinematics")
        streams = to_base_frame(streams, load_profile(Path(kin) if kin else None))
    rec = resample_uniform(streams)
    warnings = check_force_alive(rec)
    if warnings:
        rec.details["warnings"] = [*rec.details.get("warnings", []), *warnings]
    return rec
