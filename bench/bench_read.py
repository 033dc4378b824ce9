"""Reading speed: impercept's readers vs a plain decoding loop over the same library, same process.

    python -m bench.bench_read [--messages 1000000]

Writes a simulated 1 kHz recording (half the messages force, half position) as MCAP with JSON
channels, as MCAP with ROS 2 (CDR) channels and as a ROS 2 bag folder (sqlite3), then times
``impercept.read.read_log`` on each against a loop that only reads and decodes every message.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from impercept.read import read_log
from impercept.simulate.log import SimulatedLog
from impercept.simulate.rosbag_out import write_ros2_bag


def _log(n: int) -> SimulatedLog:
    rng = np.random.default_rng(0)
    t = np.arange(n) * 1e-3
    p = 0.2 + 0.01 * np.sin(np.outer(t, [1.1, 1.7, 2.3]))
    f = 0.02 * rng.standard_normal((n, 3))
    return SimulatedLog("bench", t, p, f, np.full(n, "A"), (), {}, 0)


def _plain_json(path: Path) -> int:
    import json  # noqa: PLC0415

    count = 0
    with path.open("rb") as fh:
        for _s, _c, m in make_reader(fh).iter_messages():
            json.loads(m.data)
            count += 1
    return count


def _plain_rosbags(path: Path) -> int:
    count = 0
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        for con, _ns, raw in r.messages():
            r.deserialize(raw, con.msgtype)
            count += 1
    return count


def _time(fn, *args) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--messages", type=int, default=1_000_000)
    args = ap.parse_args()
    n = args.messages // 2
    log = _log(n)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        json_mcap, ros2_dir = d / "json.mcap", d / "ros2"
        t0 = time.perf_counter()
        log.write_mcap(json_mcap)
        write_ros2_bag(log, ros2_dir)
        write_ros2_bag(log, d / "ros2mcap", storage="mcap")
        (ros2_mcap,) = (d / "ros2mcap").glob("*.mcap")
        print(f"wrote {2 * n:,} messages per format in {time.perf_counter() - t0:.1f} s")
        print(f"{'format':<22}{'impercept':>14}{'plain loop':>14}{'ratio':>8}")
        cases = (
            ("MCAP, JSON", json_mcap, _plain_json),
            ("MCAP, ROS 2 (CDR)", ros2_mcap, _plain_rosbags),
            ("ROS 2 bag, sqlite3", ros2_dir, _plain_rosbags),
        )
        for name, path, plain in cases:
            ours = _time(read_log, path)
            base = _time(plain, path)
            print(f"{name:<22}{2 * n / ours:>12,.0f}/s{2 * n / base:>12,.0f}/s{base / ours:>8.2f}")


if __name__ == "__main__":
    main()
