"""An hour at 1 kHz: ``impercept analyze`` end to end and ``read_log`` alone, per format, against a
plain loop of the underlying library that only reads the same file.

    python -m bench.bench_long [--minutes 60] [--formats csv,mcap,ros2] [--no-analyze] [--no-parquet]

Builds once, cached in bench/.cache/ (git-ignored), a recording of consecutive simulated
weighing-machine runs (7.2 s each, seeds 0, 1, ...) laid end to end in time: 3.6 M samples,
two streams (/ft_sensor/wrench geometry_msgs/WrenchStamped, /tip/point PointStamped), as
INTERFACE.md's CSV, as a ROS 2 (CDR) MCAP file with zstd chunks, and as a ROS 2 bag folder with
sqlite3 storage. The CDR messages are serialised by numpy (the layout checked against rosbags'
serialiser on the first messages). Each measurement runs in its own process; its wall time and
peak memory (the child's max RSS, from os.wait4) are printed as one table. For the CSV, the
floor (Arrow's reader and one estimator pass with every output, in one process) is measured
too, and analyze's time over it printed, then analyze's CPU seconds per phase and when each phase
ran, what overlapped what (bench/long_phases.py, one more run; --no-phases skips it).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "bench" / ".cache"
RUN_S = 7.2
EPOCH_NS = 1_700_000_000_000_000_000
"""The ROS files' stamps start here, as a recording's would (the CSV's time column starts at 0)."""
POINT, WRENCH = "geometry_msgs/msg/PointStamped", "geometry_msgs/msg/WrenchStamped"


def _recording(minutes: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(time_s (N,), p_r_m (N, 3), f_N (N, 3)) of consecutive weighing-machine runs at 1 kHz;
    each run after the first drops its first sample (the previous run's last instant)."""
    from impercept.simulate.weighing_machine import simulate_weighing_machine  # noqa: PLC0415

    runs = max(1, round(minutes * 60 / RUN_S))
    t, p, f = [], [], []
    for k in range(runs):
        log = simulate_weighing_machine(k)
        first = 0 if k == 0 else 1
        t.append(log.time_s[first:] + k * RUN_S)
        p.append(log.p_r_m[first:])
        f.append(log.f_N[first:])
    n = sum(len(x) for x in t)
    time_s = np.arange(n, dtype=np.float64) * 1e-3  # exactly the 1 kHz grid the runs lie on
    assert np.allclose(np.concatenate(t), time_s, atol=1e-9)
    return time_s, np.concatenate(p), np.concatenate(f)


def _cdr_blobs(
    ns: NDArray[np.int64], vec: NDArray[np.float64], wrench: bool
) -> tuple[NDArray[np.uint8], int]:
    """Little-endian CDR of N PointStamped (vec = point) or WrenchStamped (vec = force, torque 0)
    messages with frame_id "base", as one (N, size) uint8 array, and the size."""
    fields = [
        ("encaps", "<u4"),
        ("sec", "<i4"),
        ("nanosec", "<u4"),
        ("len", "<u4"),
        ("frame", "S5"),
        ("pad", "S7"),
        ("v", "<f8", (3,)),
    ]
    if wrench:
        fields.append(("torque", "<f8", (3,)))
    rec = np.zeros(len(ns), dtype=np.dtype(fields))
    rec["encaps"] = 0x100  # bytes 00 01 00 00: CDR little-endian
    rec["sec"], rec["nanosec"] = ns // 10**9, ns % 10**9
    rec["len"], rec["frame"] = 5, b"base"
    rec["v"] = vec
    size = rec.dtype.itemsize
    return rec.view(np.uint8).reshape(len(ns), size), size


def _check_layout(
    blobs: NDArray[np.uint8], ns: NDArray[np.int64], vec: NDArray[np.float64], wrench: bool
) -> None:
    """The numpy serialisation equals rosbags' on the first messages."""
    from impercept.read.ros.types import typestore  # noqa: PLC0415

    store = typestore()
    ty = store.types
    for k in range(3):
        header = ty["std_msgs/msg/Header"](
            stamp=ty["builtin_interfaces/msg/Time"](sec=int(ns[k]) // 10**9, nanosec=int(ns[k]) % 10**9),
            frame_id="base",
        )
        v = ty["geometry_msgs/msg/Vector3"](*vec[k].tolist())
        if wrench:
            zero = ty["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0)
            msg = ty[WRENCH](header=header, wrench=ty["geometry_msgs/msg/Wrench"](force=v, torque=zero))
            ref = store.serialize_cdr(msg, WRENCH)
        else:
            msg = ty[POINT](header=header, point=ty["geometry_msgs/msg/Point"](*vec[k].tolist()))
            ref = store.serialize_cdr(msg, POINT)
        assert bytes(ref) == blobs[k].tobytes(), "numpy CDR layout differs from rosbags'"


def build(minutes: float, formats: tuple[str, ...] = ("csv", "mcap", "ros2")) -> dict[str, Path]:
    """The cached recording as CSV, ROS 2 MCAP and ROS 2 sqlite3 bag (those of ``formats``
    built where missing)."""
    folder = CACHE / f"long-{minutes:g}min-epoch"
    every = {"csv": folder / "long.csv", "mcap": folder / "long.mcap", "ros2": folder / "long-ros2"}
    paths = {fmt: every[fmt] for fmt in formats}
    if all(p.exists() for p in paths.values()):
        return paths
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    t, p, f = _recording(minutes)
    print(f"simulated {len(t):,} samples in {time.perf_counter() - t0:.1f} s", flush=True)
    ns = EPOCH_NS + np.round(t * 1e9).astype(np.int64)
    point, point_size = _cdr_blobs(ns, p, wrench=False)
    wrench, wrench_size = _cdr_blobs(ns, -f, wrench=True)  # the force ON the sensor
    _check_layout(point, ns, p, wrench=False)
    _check_layout(wrench, ns, -f, wrench=True)
    if "csv" in paths and not paths["csv"].exists():
        t0 = time.perf_counter()
        _write_csv(paths["csv"], t, p, f)
        print(f"wrote {paths['csv']} in {time.perf_counter() - t0:.1f} s", flush=True)
    if "mcap" in paths and not paths["mcap"].exists():
        t0 = time.perf_counter()
        _write_mcap(paths["mcap"], ns, point, wrench)
        print(f"wrote {paths['mcap']} in {time.perf_counter() - t0:.1f} s", flush=True)
    if "ros2" in paths and not paths["ros2"].exists():
        t0 = time.perf_counter()
        _write_ros2(paths["ros2"], ns, point, wrench)
        print(f"wrote {paths['ros2']} in {time.perf_counter() - t0:.1f} s", flush=True)
    del point_size, wrench_size
    return paths


def _write_csv(path: Path, t: NDArray[np.float64], p: NDArray[np.float64], f: NDArray[np.float64]) -> None:
    tmp = path.with_name(path.name + ".partial")
    with tmp.open("w") as fh:
        fh.write("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N\n")
        step = 100_000
        for a in range(0, len(t), step):
            rows = np.column_stack([p[a : a + step], f[a : a + step]]).tolist()
            fh.writelines(
                f"{ti:.6f}," + ",".join(map(repr, row)) + "\n"
                for ti, row in zip(t[a : a + step].tolist(), rows, strict=True)
            )
    tmp.replace(path)


def _write_mcap(
    path: Path, ns: NDArray[np.int64], point: NDArray[np.uint8], wrench: NDArray[np.uint8]
) -> None:
    from mcap.writer import CompressionType, Writer  # noqa: PLC0415

    from impercept.read.ros.types import typestore  # noqa: PLC0415

    store = typestore()
    tmp = path.with_name(path.name + ".partial")
    with tmp.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="impercept bench_long")
        ids = []
        for topic, typ in (("/tip/point", POINT), ("/ft_sensor/wrench", WRENCH)):
            text, _digest = store.generate_msgdef(typ, ros_version=2)
            sid = w.register_schema(name=typ, encoding="ros2msg", data=text.encode())
            ids.append(w.register_channel(topic=topic, message_encoding="cdr", schema_id=sid))
        for k, stamp in enumerate(ns.tolist()):
            w.add_message(ids[0], log_time=stamp, publish_time=stamp, data=point[k].tobytes(), sequence=k)
            w.add_message(ids[1], log_time=stamp, publish_time=stamp, data=wrench[k].tobytes(), sequence=k)
        w.finish()  # type: ignore[no-untyped-call]
    tmp.replace(path)


def _write_ros2(
    folder: Path, ns: NDArray[np.int64], point: NDArray[np.uint8], wrench: NDArray[np.uint8]
) -> None:
    from rosbags.rosbag2 import StoragePlugin  # noqa: PLC0415
    from rosbags.rosbag2 import Writer as Writer2  # noqa: PLC0415

    from impercept.read.ros.types import typestore  # noqa: PLC0415

    store = typestore()
    tmp = folder.with_name(folder.name + "-partial")
    shutil.rmtree(tmp, ignore_errors=True)
    with Writer2(tmp, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c_point = w.add_connection("/tip/point", POINT, typestore=store)
        c_wrench = w.add_connection("/ft_sensor/wrench", WRENCH, typestore=store)
        for k, stamp in enumerate(ns.tolist()):
            w.write(c_point, stamp, point[k].tobytes())
            w.write(c_wrench, stamp, wrench[k].tobytes())
    place_bag(tmp, folder)


# What each measured child process runs; {path} is the log.
_READ_LOG = "import sys; from impercept.read import read_log; r = read_log(sys.argv[1]); print(r.n_samples)"
_PLAIN = {
    "csv": (
        "pyarrow read_csv",
        "import sys, pyarrow.csv as pc; print(pc.read_csv(sys.argv[1]).num_rows)",
    ),
    "mcap": (
        "mcap iter_messages",
        "import sys; from mcap.reader import make_reader\n"
        "with open(sys.argv[1], 'rb') as fh:\n"
        "    n = sum(1 for _ in make_reader(fh).iter_messages())\n"
        "print(n)",
    ),
    "ros2": (
        "rosbags messages",
        "import sys; from pathlib import Path; from rosbags.highlevel import AnyReader\n"
        "from rosbags.typesys import Stores, get_typestore\n"
        "with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:\n"
        "    n = sum(1 for _ in r.messages())\n"
        "print(n)",
    ),
}


_FLOOR = {
    # What no analysis of the CSV can avoid: Arrow's CSV reader, then one estimator pass over every
    # sample with every output computed (in chunks, into one reused buffer), in one process.
    "csv": (
        "floor: pyarrow+estimate",
        "import sys, numpy as np, pyarrow.csv as pc\n"
        "from impercept import Params\n"
        "from impercept.estimate.estimator import PROGRESS_CHUNK, ChunkOutput, ImpedanceEstimator\n"
        "tab = pc.read_csv(sys.argv[1])\n"
        "c = [tab.column(i).to_numpy() for i in range(7)]\n"
        "t, p, f = c[0], np.column_stack(c[1:4]), np.column_stack(c[4:7])\n"
        "period = float((t[-1] - t[0]) / (len(t) - 1))\n"
        "est = ImpedanceEstimator(Params().for_period(period)[0], period)\n"
        "buf, n = ChunkOutput(PROGRESS_CHUNK), len(t)\n"
        "for lo in range(0, n, PROGRESS_CHUNK):\n"
        "    est.update(p[lo : lo + PROGRESS_CHUNK], f[lo : lo + PROGRESS_CHUNK], buffer=buf)\n"
        "print(est.n_seen)",
    ),
}


def place_bag(tmp: Path, folder: Path) -> None:
    """Move a ROS 2 bag folder written aside (``tmp``) into place as ``folder``: its storage file
    is named after the folder it was written in, and metadata.yaml says so."""
    for f in tmp.iterdir():
        if f.name.startswith(tmp.name):
            f.rename(tmp / f.name.replace(tmp.name, folder.name, 1))
    meta = tmp / "metadata.yaml"
    meta.write_text(meta.read_text().replace(tmp.name, folder.name))
    tmp.rename(folder)


def measure(argv: list[str], last: int = 1) -> tuple[float, float, float, int, str]:
    """(wall time [s], CPU time [s], peak RSS [MiB], exit status, last ``last`` output lines) of
    one child process (and the processes it waited for). On a shared machine the CPU time is the
    steadier number."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=ROOT)
    assert proc.stdout is not None
    out = proc.stdout.read().decode(errors="replace")
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    lines = out.strip().splitlines()
    cpu = usage.ru_utime + usage.ru_stime
    return wall, cpu, usage.ru_maxrss / 1024, proc.returncode, "\n".join(lines[-last:])


def _impercept() -> str:
    """The impercept command beside this Python (the venv's)."""
    return str(Path(sys.executable).with_name("impercept"))


def _has_every() -> bool:
    out = subprocess.run(
        [_impercept(), "analyze", "--help"], capture_output=True, text=True, cwd=ROOT, check=False
    )
    return "--every" in out.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--formats", default="csv,mcap,ros2")
    ap.add_argument("--no-analyze", action="store_true", help="time the readers only")
    ap.add_argument("--no-parquet", action="store_true", help="skip analyze --parquet")
    ap.add_argument("--no-phases", action="store_true", help="skip the CSV's CPU time per phase of analyze")
    args = ap.parse_args()
    formats = tuple(args.formats.split(","))
    paths = build(args.minutes, formats)
    py = sys.executable
    every = _has_every()
    analyze_extra = ["--every", "10"] if every else []
    if not args.no_analyze and not every:
        print("note: this impercept has no `analyze --every`: analyze runs without it (every sample written)")
    names = {"csv": "CSV", "mcap": "MCAP, ROS 2 CDR (zstd)", "ros2": "ROS 2 bag, sqlite3"}
    head = (
        f"{'format':<24}{'what':<22}{'wall s':>8}{'cpu s':>8}{'peak MiB':>10}{'msgs/s':>12}{'vs plain':>10}"
    )
    head += "  result"
    print(head)
    print("-" * len(head))
    over_floor = []
    for fmt in formats:
        path = paths[fmt]
        messages = 0
        plain_name, plain_code = _PLAIN[fmt]
        wall_p, cpu_p, rss_p, rc_p, out_p = measure([py, "-c", plain_code, str(path)])
        rows = [(plain_name, wall_p, cpu_p, rss_p, rc_p, out_p)]
        floor = None
        if fmt in _FLOOR and not args.no_analyze:
            floor_name, floor_code = _FLOOR[fmt]
            floor = measure([py, "-c", floor_code, str(path)])
            rows.append((floor_name, *floor))
        wall_r, cpu_r, rss_r, rc_r, out_r = measure([py, "-c", _READ_LOG, str(path)])
        rows.append(("impercept read_log", wall_r, cpu_r, rss_r, rc_r, out_r))
        if out_r.isdigit():
            messages = int(out_r) * (1 if fmt == "csv" else 2)
        if not args.no_analyze:
            with tempfile.TemporaryDirectory() as tmp:
                argv = [_impercept(), "analyze", str(path), "-o", tmp, *analyze_extra]
                rows.append(("impercept analyze", *measure(argv)))
            if not args.no_parquet:
                with tempfile.TemporaryDirectory() as tmp:  # and every sample as estimates.parquet
                    argv = [_impercept(), "analyze", str(path), "-o", tmp, *analyze_extra, "--parquet"]
                    rows.append(("analyze --parquet", *measure(argv)))
        for what, wall, cpu, rss, rc, out in rows:
            rate = f"{messages / wall:,.0f}" if messages else ""
            ratio = f"{wall / wall_p:.2f}x" if what != plain_name else ""
            result = out if rc == 0 else f"exit {rc}: {out[:60]}"
            print(
                f"{names[fmt]:<24}{what:<22}{wall:>8.1f}{cpu:>8.1f}{rss:>10.0f}{rate:>12}{ratio:>10}"
                f"  {result}",
                flush=True,
            )
        if floor is not None and not args.no_analyze:
            over_floor += _over_floor(
                names[fmt], rows, floor, analyze_extra, None if args.no_phases else path
            )
    for line in over_floor:
        print(line)
    in_process(paths, list(formats))


_Row = tuple[str, float, float, float, int, str]
"""(what, wall s, cpu s, peak MiB, exit status, last output line) of one measured process."""


def _over_floor(
    name: str,
    rows: list[_Row],
    floor: tuple[float, float, float, int, str],
    extra: list[str],
    phases_of: Path | None,
) -> list[str]:
    """analyze's wall and CPU time over the floor's and, for ``phases_of`` (the log), its CPU time
    per phase (bench/long_phases.py: one more analyze run)."""
    flag = " ".join(extra)
    lines = [
        f"{name}: analyze {flag} {wall:.1f} s over its floor {floor[0]:.1f} s = "
        f"{wall / floor[0]:.2f}x wall ({cpu:.1f} / {floor[1]:.1f} s cpu = {cpu / floor[1]:.2f}x)"
        for what, wall, cpu, *_ in rows
        if what == "impercept analyze"
    ]
    if phases_of is not None:
        *_, rc, out = measure([sys.executable, "-m", "bench.long_phases", str(phases_of), *extra], last=2)
        if rc != 0:
            out = f"exit {rc}: {out[:60]}"
        lines += [f"{name}: analyze {flag} {line}" for line in out.splitlines()]
    return lines


def in_process(paths: dict[str, Path], formats: list[str]) -> None:
    """``read_log`` alone, timed inside this process (imports and numba's cache loaded first, on
    the shipped sample logs), per format."""
    t0 = time.perf_counter()
    from impercept.read import read_log  # noqa: PLC0415

    samples = ROOT / "sample_logs"
    for warm in ("weighing-machine.csv", "weighing-machine-ros2.mcap", "weighing-machine-ros2"):
        read_log(samples / warm)
    print(f"\nin process (imports and kernels loaded in {time.perf_counter() - t0:.1f} s):")
    for fmt in formats:
        t0, c0 = time.perf_counter(), time.process_time()
        rec = read_log(paths[fmt])
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        messages = rec.n_samples * (1 if fmt == "csv" else 2)
        print(f"  read_log {fmt:<5} {wall:6.2f} s wall {cpu:6.2f} s cpu  {messages / wall:>12,.0f} msgs/s")


if __name__ == "__main__":
    main()
