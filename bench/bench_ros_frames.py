"""Reading a ROS recording with tf (tests/ros_fixtures.py's 6-DoF arm layout, ROS 2 sqlite3 and
ROS 1): ``read_log`` (every usable topic decoded, tf tree, lookups, frames) against a plain
rosbags loop that only deserialises every message of the same bag, side by side.

    python -m bench.bench_ros_frames [--period 0.001]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from rosbags.highlevel import AnyReader

from impercept.read import read_log
from impercept.read.ros.types import typestore

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from ros_fixtures import arm_scene, write_arm_bag


def _plain(path: Path) -> int:
    n = 0
    with AnyReader([path], default_typestore=typestore()) as r:
        for con, _ns, raw in r.messages():
            r.deserialize(raw, con.msgtype)
            n += 1
    return n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--period", type=float, default=1e-3)
    args = ap.parse_args()
    scene = arm_scene(period_s=args.period)
    cfg = {"ros": {"base_frame": "base_link"}}
    with tempfile.TemporaryDirectory() as tmp:
        for storage in ("sqlite3", "ros1"):
            path = Path(tmp) / ("arm.bag" if storage == "ros1" else "arm")
            write_arm_bag(scene, path, storage=storage)
            t0 = time.perf_counter()
            n = _plain(path)
            t_plain = time.perf_counter() - t0
            t0 = time.perf_counter()
            rec = read_log(path, cfg)
            t_read = time.perf_counter() - t0
            print(
                f"{storage}: {n} messages ({rec.n_samples} samples): plain rosbags loop {t_plain:.2f} s "
                f"({n / t_plain:,.0f} msg/s), read_log {t_read:.2f} s: {t_read / t_plain:.2f}x"
            )


if __name__ == "__main__":
    main()
