"""Reading speed, side by side in one process: impercept's readers against what they replaced
and against a plain decoding loop over the same library.

    python -m bench.bench_read [--messages 1000000]

Writes a simulated 1 kHz recording (half the messages force, half position; as CSV, one row per
sample) as INTERFACE.md's CSV (17 significant digits), as MCAP with JSON channels, as MCAP with
ROS 2 (CDR) channels, as a ROS 2 bag folder (sqlite3) and as a ROS 1 bag, then times
``impercept.read.read_log`` end to end (the best of two runs) on each, with the alternatives
swapped in:

- CSV: pyarrow.csv (shipped) against the hand-written parser it replaced (bench/peer_text_numbers.py);
- MCAP: the shipped scanner (mcap's record classes, chunk decompression and CRC checks, the
  summary checked) against the previous hand-written scanner without checks
  (bench/peer_mcap_scan.py) and against the mcap library's own StreamReader (CRCs validated,
  every record a Python object); JSON channels in bulk (pyarrow's JSON reader) against one
  json.loads per message;
- ROS 2 bag: with SQLite's quick_check (shipped) and without;
- ROS 1 bag: in bulk (shipped) against rosbags decoding every message (the previous path), and
  against the ROS 2 bag of the same messages.

The plain loops read and decode every message with the library and nothing else.
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from bench import peer_mcap_scan, peer_text_numbers
from impercept.read import mcap_scan, read_log
from impercept.read.formats import csv_log, mcap_json, rosbag1, rosbag2
from impercept.read.ros import mcap_bulk
from impercept.read.ros.generic import read_generic
from impercept.simulate.log import SimulatedLog
from impercept.simulate.rosbag_out import write_ros1_bag, write_ros2_bag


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


def _plain_pyarrow_csv(path: Path) -> int:
    from pyarrow import csv as pa_csv  # noqa: PLC0415

    return int(pa_csv.read_csv(path).num_rows)


def _library_batches(path: Path) -> Iterator[mcap_scan.MessageBatch]:
    """mcap_scan.iter_batches' batches from the mcap library's StreamReader (CRCs validated):
    a Python object per record, messages included."""
    from mcap.records import Channel, Message, Schema  # noqa: PLC0415
    from mcap.stream_reader import StreamReader  # noqa: PLC0415

    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    pending: list[Message] = []

    def batch() -> mcap_scan.MessageBatch:
        lengths = np.fromiter((len(m.data) for m in pending), dtype=np.int64, count=len(pending))
        end = np.cumsum(lengths)
        out = mcap_scan.MessageBatch(
            np.frombuffer(b"".join(m.data for m in pending), dtype=np.uint8),
            np.fromiter((m.channel_id for m in pending), dtype=np.int64, count=len(pending)),
            np.fromiter((m.log_time for m in pending), dtype=np.int64, count=len(pending)),
            end - lengths,
            end,
            schemas,
            channels,
        )
        pending.clear()
        return out

    with path.open("rb") as fh:
        for record in StreamReader(fh, validate_crcs=True).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                pending.append(record)
                if len(pending) >= 4096:
                    yield batch()
    yield batch()


@contextlib.contextmanager
def _swapped(module: Any, name: str, value: Any) -> Iterator[None]:
    old = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, old)


def _best(fn: Callable[[], object]) -> float:
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _write_csv(log: SimulatedLog, path: Path) -> None:
    rows = np.column_stack([log.p_r_m, log.f_N]).tolist()
    with path.open("w") as fh:
        fh.write("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N\n")
        fh.writelines(
            f"{t:.6f}," + ",".join(map(repr, row)) + "\n"
            for t, row in zip(log.time_s.tolist(), rows, strict=True)
        )


def main() -> None:  # noqa: PLR0915 - one table
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--messages", type=int, default=1_000_000)
    args = ap.parse_args()
    n = args.messages // 2
    log = _log(n)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        paths = {
            "csv": d / "log.csv",
            "json": d / "json.mcap",
            "ros2": d / "ros2",
            "ros1": d / "log.bag",
        }
        t0 = time.perf_counter()
        _write_csv(log, paths["csv"])
        log.write_mcap(paths["json"])
        write_ros2_bag(log, paths["ros2"])
        write_ros2_bag(log, d / "ros2mcap", storage="mcap")
        (paths["cdr"],) = (d / "ros2mcap").glob("*.mcap")
        write_ros1_bag(log, paths["ros1"])
        print(f"wrote {n:,} samples ({2 * n:,} messages) per format in {time.perf_counter() - t0:.1f} s")
        for path in paths.values():
            read_log(path)  # compile and warm the caches
        rows: list[tuple[str, int, float]] = []

        def run(name: str, path: Path, count: int, fn: Callable[[], object] | None = None) -> float:
            seconds = _best(fn or (lambda: read_log(path)))
            rows.append((name, count, seconds))
            return seconds

        csv_new = run("CSV: pyarrow.csv (shipped)", paths["csv"], n)
        with _swapped(csv_log, "_parse_plain", peer_text_numbers.hand_parse_plain):
            csv_old = run("CSV: hand-written parser", paths["csv"], n)
        run("CSV: plain pyarrow.csv.read_csv", paths["csv"], n, lambda: _plain_pyarrow_csv(paths["csv"]))

        json_new = run("MCAP JSON (shipped)", paths["json"], 2 * n)
        with _swapped(mcap_json, "decode_json_batch", lambda *_a: None):
            json_loads = run("MCAP JSON: json.loads per message", paths["json"], 2 * n)
            with _swapped(mcap_scan, "iter_batches", peer_mcap_scan.iter_batches):
                json_prev = run("MCAP JSON: previous (old scanner, json.loads)", paths["json"], 2 * n)
        with _swapped(mcap_scan, "iter_batches", _library_batches):
            json_lib = run("MCAP JSON: mcap StreamReader, bulk JSON", paths["json"], 2 * n)
        run(
            "MCAP JSON: plain mcap + json.loads loop",
            paths["json"],
            2 * n,
            lambda: _plain_json(paths["json"]),
        )

        cdr_new = run("MCAP CDR (shipped)", paths["cdr"], 2 * n)
        with _swapped(mcap_scan, "iter_batches", peer_mcap_scan.iter_batches):
            cdr_old = run("MCAP CDR: old scanner (no checks)", paths["cdr"], 2 * n)
        with _swapped(mcap_scan, "iter_batches", _library_batches):
            cdr_lib = run("MCAP CDR: mcap StreamReader", paths["cdr"], 2 * n)
        run("MCAP CDR: plain rosbags loop", paths["cdr"], 2 * n, lambda: _plain_rosbags(paths["cdr"]))
        assert mcap_bulk.scan is mcap_scan.scan

        ros2_new = run("ROS 2 bag sqlite3 (shipped)", paths["ros2"], 2 * n)
        with _swapped(rosbag2, "_integrity", lambda _db: None):
            ros2_unchecked = run("ROS 2 bag: without quick_check", paths["ros2"], 2 * n)
        run("ROS 2 bag: plain rosbags loop", paths["ros2"], 2 * n, lambda: _plain_rosbags(paths["ros2"]))

        ros1_new = run("ROS 1 bag (shipped, bulk)", paths["ros1"], 2 * n)
        with _swapped(rosbag1, "read_bulk", read_generic):
            ros1_old = run("ROS 1 bag: rosbags per message (previous)", paths["ros1"], 2 * n)
        run("ROS 1 bag: plain rosbags loop", paths["ros1"], 2 * n, lambda: _plain_rosbags(paths["ros1"]))

    print(f"{'':<46}{'seconds':>9}{'messages/s':>14}")
    for name, count, seconds in rows:
        print(f"{name:<46}{seconds:>9.3f}{count / seconds:>14,.0f}")
    print("ratios (> 1: the first is slower)")
    ratios = [
        ("hand-written CSV / pyarrow CSV", csv_old / csv_new),
        ("MCAP JSON: json.loads per message / bulk", json_loads / json_new),
        ("MCAP JSON: previous / shipped", json_prev / json_new),
        ("MCAP JSON: StreamReader / shipped", json_lib / json_new),
        ("MCAP CDR: shipped / old scanner", cdr_new / cdr_old),
        ("MCAP CDR: StreamReader / shipped", cdr_lib / cdr_new),
        ("ROS 2 bag: shipped / without quick_check", ros2_new / ros2_unchecked),
        ("ROS 1 bag: rosbags per message / bulk", ros1_old / ros1_new),
        ("ROS 1 bag / ROS 2 bag (same messages)", ros1_new / ros2_new),
    ]
    for name, r in ratios:
        print(f"  {name:<44}{r:>7.2f}")


if __name__ == "__main__":
    main()
