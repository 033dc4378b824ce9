"""Read: logs of any supported format -> uniform samples in the base frame (Recording).

One reader per format in impercept/read/formats/ (found by impercept.read.registry), helpers the
readers share beside them (ros/ for ROS logs, mcap_container and mcap_scan for MCAP files)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.kinematics.apply import to_base_frame
from impercept.kinematics.profile import load_profile
from impercept.notes import add_warning
from impercept.read.base import LogReader, StreamInfo
from impercept.read.registry import check_config, find_reader, register_reader, registered_readers
from impercept.read.resample import resample_uniform
from impercept.read.sanity import check_force_alive
from impercept.read.validate import Limits, check_streams
from impercept.records import Recording, Streams

__all__ = [
    "LogReader",
    "Recording",
    "StreamInfo",
    "Streams",
    "check_config",
    "find_reader",
    "read_log",
    "register_reader",
    "registered_readers",
    "resample_uniform",
]


def read_log(path: Path | str, config: Mapping[str, Any] | None = None) -> Recording:
    """Read any supported log, turn joint positions into the base frame, resample uniformly.

    ``config``: the config file's tables; every reader's table is validated (``[csv]``,
    ``[mcap]``, ``[ros]``), whatever the log. ``config["kinematics"]``: a kinematic profile
    file (default: the Mini-Robot's); ``config["limits"]``: the largest magnitudes accepted
    (read.validate.Limits). Every stream is checked (finite, within the limits, in stamp order)
    before it is used; warnings go to ``details["warnings"]`` (impercept.notes).
    """
    p = Path(path)
    cfg = config or {}
    check_config(cfg)
    limits = Limits.from_config(cfg)
    streams = find_reader(p).read(p, cfg)
    check_streams(streams, limits)
    if streams.q is not None:
        kin = cfg.get("kinematics")
        streams = to_base_frame(streams, load_profile(Path(kin) if kin else None))
    rec = resample_uniform(streams)
    for message in check_force_alive(rec):
        add_warning(rec.details, "force-held", message)
    return rec
