"""A simulated recording with its ground truth, and how it is written to CSV."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from impercept.read.ros_json import json_schema
from impercept.report.atomic import atomic_write_text
from impercept.simulate.rosbag_out import write_ros1_bag, write_ros2_bag

__all__ = ["Change", "SimulatedLog", "truth_path"]


def truth_path(log: Path) -> Path:
    """``<stem>.truth.csv`` beside a log: where simulate writes its truth, and tune looks first."""
    return log.with_name(log.name.rsplit(".", 1)[0] + ".truth.csv")


@dataclasses.dataclass(frozen=True)
class Change:
    """A true change at ``t_s``: from one phase to the next.

    ``kind`` "constraint": the set of active constraints changes (contact gained or lost, a
    spring bottoming out); "stick-slip": friction switches between sticking and slipping on a
    surface the tip stays on (from_phase == to_phase then).
    """

    t_s: float
    event: str
    from_phase: str
    to_phase: str
    kind: str = "constraint"


@dataclasses.dataclass(frozen=True)
class SimulatedLog:
    """Samples as a sensor and encoders would give them, and what really happened."""

    scenario: str
    time_s: NDArray[np.float64]
    """(N,) [s]"""
    p_r_m: NDArray[np.float64]
    """(N, 3) [m], quantised like the encoders."""
    f_N: NDArray[np.float64]
    """(N, 3) [N], force applied by the tip to the environment, with noise and bias."""
    phase: NDArray[np.str_]
    """(N,) phase letter of each sample."""
    changes: tuple[Change, ...]
    """Every true change in time order, constraint and stick-slip alike."""
    phase_stiffness_N_per_m: dict[str, float]
    """True stiffness [N/m] of each phase along its principal constrained direction (z for the
    weighing machine; the scenario's module says which; 0: free, inf: rigid)."""
    seed: int
    counts: NDArray[np.float64] | None = None
    """(N, 3) encoder counts behind p_r_m where the positions came through the encoders."""
    counts_per_rev: float | None = None
    """Resolution of ``counts`` where it is not the kinematic profile's (a scenario's encoders)."""

    @property
    def constraint_changes(self) -> tuple[Change, ...]:
        """The changes of the set of active constraints only (no stick-slip switches)."""
        return tuple(c for c in self.changes if c.kind == "constraint")

    def write(self, path: Path, fmt: str | None = None) -> Path:
        """As ``fmt`` (csv, csv-encoders, mcap, ros1, ros1-encoders, ros2, ros2-mcap), by default
        from the suffix (.csv, .mcap, .bag; none: a ROS 2 bag folder); the truth goes beside it.
        Returns its path."""
        fmt = fmt or {".csv": "csv", ".mcap": "mcap", ".bag": "ros1", "": "ros2"}.get(
            path.suffix.lower(), "csv"
        )
        if fmt == "csv":
            return self.write_csv(path)
        if fmt == "csv-encoders":
            return self.write_encoder_csv(path)
        if fmt == "ros1-encoders":
            write_ros1_bag(self, path, encoders=True)
            return self.write_truth(path)
        if fmt == "mcap":
            self.write_mcap(path)
        elif fmt == "ros1":
            write_ros1_bag(self, path)
        elif fmt in {"ros2", "ros2-mcap"}:
            write_ros2_bag(self, path, storage="mcap" if fmt == "ros2-mcap" else "sqlite3")
        else:
            raise ValueError(f"unknown log format {fmt!r}")
        return self.write_truth(path)

    def write_mcap(self, path: Path) -> None:
        """An MCAP with JSON channels as a ROS recording would have them: /tip/point
        (geometry_msgs/PointStamped, base frame) and /ft_sensor/wrench (geometry_msgs/
        WrenchStamped, the force ON the sensor: the opposite of f), with header stamps."""
        from mcap.writer import Writer  # noqa: PLC0415 - only simulate needs the writer

        tmp = path.with_name(f".{path.name}.partial")
        with tmp.open("wb") as fh:
            w = Writer(fh)
            w.start(profile="", library="impercept simulate")
            ids = {}
            for topic, ros in (
                ("/tip/point", "geometry_msgs/PointStamped"),
                ("/ft_sensor/wrench", "geometry_msgs/WrenchStamped"),
            ):
                sid = w.register_schema(
                    name=ros, encoding="jsonschema", data=json.dumps(json_schema(ros)).encode()
                )
                ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            stamps = np.round(self.time_s * 1e9).astype(np.int64).tolist()
            for k, (ns, p, f) in enumerate(zip(stamps, self.p_r_m.tolist(), self.f_N.tolist(), strict=True)):
                header = {
                    "stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000},
                    "frame_id": "base",
                }
                point = {"header": header, "point": dict(zip("xyz", p, strict=True))}
                on_sensor = {"x": -f[0], "y": -f[1], "z": -f[2]}
                wrench = {
                    "header": {**header, "frame_id": "base"},
                    "wrench": {"force": on_sensor, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}},
                }
                w.add_message(
                    ids["/tip/point"],
                    log_time=ns,
                    publish_time=ns,
                    data=json.dumps(point).encode(),
                    sequence=k,
                )
                w.add_message(
                    ids["/ft_sensor/wrench"],
                    log_time=ns,
                    publish_time=ns,
                    data=json.dumps(wrench).encode(),
                    sequence=k,
                )
            w.finish()  # type: ignore[no-untyped-call]
        tmp.replace(path)

    def encoder_view(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """As the Mini-Robot measures the log: encoder counts (N, 3) (those the positions came
        through where they have the profile's resolution, else inverse kinematics of the tip
        rounded to whole counts) and the force in the sensor frame (N, 3) at those counts."""
        from impercept.kinematics import forward, load_profile  # noqa: PLC0415
        from impercept.kinematics.inverse import inverse  # noqa: PLC0415

        prof = load_profile()
        if self.counts is not None and self.counts_per_rev in (None, prof.counts_per_rev):
            counts = self.counts
        else:
            q = inverse(prof, self.p_r_m)
            counts = np.round(q / (2 * np.pi) * prof.counts_per_rev) + np.asarray(prof.zero_counts)
        _, rot = forward(prof, prof.counts_to_rad(counts))
        return counts, np.einsum("nba,nb->na", rot, self.f_N)  # R^T f

    def write_encoder_csv(self, path: Path) -> Path:
        """enc1..enc3 and sensor-frame forces (``encoder_view``), plus the phase."""
        counts, f_sensor = self.encoder_view()
        buf = io.StringIO()
        buf.write("time_s,enc1,enc2,enc3,fx_N,fy_N,fz_N,phase\n")
        for t, c, f, ph in zip(
            self.time_s.tolist(),
            counts.astype(np.int64).tolist(),
            f_sensor.tolist(),
            self.phase.tolist(),
            strict=True,
        ):
            buf.write(f"{t:.6f},{c[0]},{c[1]},{c[2]}," + ",".join(map(repr, f)) + f",{ph}\n")
        atomic_write_text(path, buf.getvalue())
        return self.write_truth(path)

    def write_csv(self, path: Path) -> Path:
        """The log as INTERFACE.md's Cartesian CSV plus a ``phase`` column; truth beside it.

        Returns the path of the truth file, ``<stem>.truth.csv`` (t_s,event,from,to,kind).
        """
        buf = io.StringIO()
        buf.write("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N,phase\n")
        rows = np.column_stack([self.p_r_m, self.f_N]).tolist()
        for t, row, ph in zip(self.time_s.tolist(), rows, self.phase.tolist(), strict=True):
            buf.write(f"{t:.6f}," + ",".join(map(repr, row)) + f",{ph}\n")
        atomic_write_text(path, buf.getvalue())
        return self.write_truth(path)

    def write_truth(self, path: Path) -> Path:
        """``<stem>.truth.csv`` beside ``path``: t_s,event,from,to,kind of every true change
        (kind: constraint or stick-slip, ``Change``)."""
        truth = truth_path(path)
        tb = io.StringIO()
        w = csv.writer(tb, lineterminator="\n")
        w.writerow(["t_s", "event", "from", "to", "kind"])
        for c in self.changes:
            w.writerow([f"{c.t_s:.6f}", c.event, c.from_phase, c.to_phase, c.kind])
        atomic_write_text(truth, tb.getvalue())
        return truth
