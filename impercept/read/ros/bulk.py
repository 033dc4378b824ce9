"""Topics of a ROS recording read through rosbags but decoded in bulk, block by block: tf
(tf_cdr) and vector topics such as WrenchStamped (cdr_fast), ROS 1 and ROS 2 alike. The first
message of each topic is also decoded by rosbags and must agree bit for bit, and a block the
kernels cannot walk is decoded message by message by rosbags: the numbers are rosbags' either way.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.read.ros.cdr_fast import decode_messages
from impercept.read.ros.tf_cdr import decode_tf, name_hashes, same_names
from impercept.read.ros.tf_tree import TfBuilder

__all__ = ["BLOCK", "BulkTf", "BulkVector"]

BLOCK = 1 << 16
"""Messages gathered before a block is decoded (bounds the raw bytes held at once)."""

Deserialize = Callable[[bytes], Any]


def _joined(raws: list[bytes]) -> tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64]]:
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    ends = np.cumsum(lengths)
    return np.frombuffer(b"".join(raws), dtype=np.uint8), ends - lengths, ends


class _Pending(abc.ABC):
    """Raw messages and their log times [ns] waiting for a bulk decode: ``add`` one, and every
    BLOCK of them is decoded (``flush``, per topic kind); ``generic`` once the bulk path gave up,
    ``checked`` once the first message was checked against the generic path."""

    def __init__(self) -> None:
        self.raws: list[bytes] = []
        self.logs: list[int] = []
        self.generic = False
        self.checked = False

    def add(self, raw: bytes, log_ns: int) -> None:
        self.raws.append(raw)
        self.logs.append(log_ns)
        if len(self.raws) >= BLOCK:
            self.flush()

    @abc.abstractmethod
    def flush(self) -> None:
        """Decode what is pending."""


class BulkVector(_Pending):
    """A vector topic (cdr_fast ``layout``): header stamps and (x, y, z) per message.

    ``one(msg, log_ns)``: what the generic path makes of a decoded message, (stamp, xyz), the
    reference the first message is checked against and the fallback for blocks."""

    def __init__(
        self, layout: int, ros1: bool, header_time: bool, deserialize: Deserialize,
        one: Callable[[Any, int], tuple[int, tuple[float, float, float]]],
    ) -> None:  # fmt: skip
        super().__init__()
        self.layout, self.ros1, self.header_time = layout, ros1, header_time
        self.deserialize, self.one = deserialize, one
        self.stamps: list[NDArray[np.int64]] = []
        self.values: list[NDArray[np.float64]] = []

    def add_block(
        self,
        buf: NDArray[np.uint8],
        starts: NDArray[np.int64],
        ends: NDArray[np.int64],
        logs: NDArray[np.int64],
    ) -> None:
        """Many messages at once, as one buffer (ros/sqlite_blocks.py)."""
        self.flush()
        out = None if self.generic else self._bulk(logs, (buf, starts, ends))
        if out is None:
            self.raws = [buf[a:b].tobytes() for a, b in zip(starts.tolist(), ends.tolist(), strict=True)]
            self.logs = logs.tolist()
            self.generic = True
            self.flush()
            return
        self.stamps.append(out[0])
        self.values.append(out[1].reshape(-1, 3))

    def flush(self) -> None:
        if not self.raws:
            return
        logs = np.asarray(self.logs, dtype=np.int64)
        out = None if self.generic else self._bulk(logs, _joined(self.raws))
        if out is None:
            pairs = [self.one(self.deserialize(r), int(t)) for r, t in zip(self.raws, self.logs, strict=True)]
            out = (
                np.array([p[0] for p in pairs], dtype=np.int64),
                np.array([p[1] for p in pairs], dtype=np.float64),
            )
        self.stamps.append(out[0])
        self.values.append(out[1].reshape(-1, 3))
        self.raws, self.logs = [], []

    def _bulk(
        self, logs: NDArray[np.int64], block: tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64]]
    ) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
        buf, starts, ends = block
        head, values, ok = decode_messages(buf, starts, ends, self.layout, ros1=self.ros1)
        if not ok.all():
            return None
        stamps = np.where(head != 0, head, logs) if self.header_time else logs
        if not self.checked:  # the first message, through rosbags: the same numbers or no bulk
            self.checked = True
            first = buf[int(starts[0]) : int(ends[0])].tobytes()
            ref_stamp, ref = self.one(self.deserialize(first), int(logs[0]))
            if ref_stamp != int(stamps[0]) or tuple(values[0].tolist()) != ref:
                self.generic = True
                return None
        return stamps, values

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        self.flush()
        if not self.stamps:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        if len(self.stamps) > 1:  # joined once: a second call costs nothing
            self.stamps, self.values = [np.concatenate(self.stamps)], [np.concatenate(self.values)]
        return self.stamps[0], self.values[0]


class BulkTf(_Pending):
    """A /tf or /tf_static topic into a TfBuilder. ``one(build, msg, log_ns)``: the generic
    path's handling of a decoded message (the fallback, and the first message's check)."""

    def __init__(
        self, build: TfBuilder, static: bool, ros1: bool, deserialize: Deserialize,
        one: Callable[[TfBuilder, Any, int], None],
    ) -> None:  # fmt: skip
        super().__init__()
        self.build, self.static, self.ros1 = build, static, ros1
        self.deserialize, self.one = deserialize, one
        self.names: dict[bytes, str] = {}

    def add_block(
        self,
        buf: NDArray[np.uint8],
        starts: NDArray[np.int64],
        ends: NDArray[np.int64],
        logs: NDArray[np.int64],
    ) -> None:
        """Many messages at once, as one buffer (ros/sqlite_blocks.py)."""
        self.flush()
        if self.generic or not self._bulk((buf, starts, ends), logs):
            for a, b, t in zip(starts.tolist(), ends.tolist(), logs.tolist(), strict=True):
                self.one(self.build, self.deserialize(buf[a:b].tobytes()), t)

    def flush(self) -> None:
        if not self.raws:
            return
        if self.generic or not self._bulk(_joined(self.raws), np.asarray(self.logs, dtype=np.int64)):
            for r, t in zip(self.raws, self.logs, strict=True):
                self.one(self.build, self.deserialize(r), t)
        self.raws, self.logs = [], []

    def _bulk(
        self, block: tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64]], logs: NDArray[np.int64]
    ) -> bool:
        buf, starts, ends = block
        msg, stamp, f0, fl, c0, cl, vals, ok = decode_tf(buf, starts, ends, ros1=self.ros1)
        if not ok.all():
            return False
        stamp = np.where(stamp != 0, stamp, logs[msg])
        key, edges = self._edges(buf, f0, fl, c0, cl)
        if not self.checked:
            self.checked = True
            if not self._agrees(
                buf[int(starts[0]) : int(ends[0])].tobytes(), int(logs[0]), msg, stamp, key, edges, vals
            ):
                self.generic = True
                return False
        if self.static:
            names = list(edges)
            for i in range(msg.shape[0]):
                parent, child = names[key[i]]
                self.build.add(
                    parent, child, int(stamp[i]), vals[i, :3].tolist(), vals[i, 3:].tolist(), static=True
                )
            return True
        for (parent, child), k in edges.items():
            rows = np.flatnonzero(key == k)
            self.build.add_arrays(parent, child, stamp[rows], vals[rows, :3], vals[rows, 3:])
        return True

    def _edges(
        self, buf: NDArray[np.uint8], f0: NDArray[np.int64], fl: NDArray[np.int64], c0: NDArray[np.int64],
        cl: NDArray[np.int64],
    ) -> tuple[NDArray[np.int64], dict[tuple[str, str], int]]:  # fmt: skip
        """Each transform's edge number (T,) and the edges (parent, child) -> number: the
        transforms grouped by a hash of their name bytes, every member checked byte for byte
        against its group's first (on a collision, grouped by the bytes themselves); one Python
        step per distinct edge, not per transform."""
        if f0.shape[0] == 0:
            return np.zeros(0, dtype=np.int64), {}
        hashes = name_hashes(buf, f0, fl, c0, cl)
        _h, first, inverse = np.unique(hashes, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
        if not same_names(buf, f0, fl, c0, cl, first[inverse]):  # a collision: compare the bytes
            _h, first, inverse = self._distinct_rows(buf, f0, fl, c0, cl)
        blob = buf.tobytes() if first.shape[0] else b""
        edges: dict[tuple[str, str], int] = {}
        number = np.empty(first.shape[0], dtype=np.int64)
        for u, i in enumerate(first.tolist()):
            a, la, b, lb = int(f0[i]), int(fl[i]), int(c0[i]), int(cl[i])
            edge = (self._name(blob[a : a + la]), self._name(blob[b : b + lb]))
            number[u] = edges.setdefault(edge, len(edges))
        return number[inverse], edges

    @staticmethod
    def _distinct_rows(
        buf: NDArray[np.uint8], f0: NDArray[np.int64], fl: NDArray[np.int64], c0: NDArray[np.int64],
        cl: NDArray[np.int64],
    ) -> tuple[Any, NDArray[np.int64], NDArray[np.int64]]:  # fmt: skip
        """np.unique over the name bytes themselves, side by side in one matrix."""
        width = int(max(fl.max(), cl.max()))
        cols = np.arange(width)
        last = max(buf.shape[0] - 1, 0)

        def names(start: NDArray[np.int64], length: NDArray[np.int64]) -> NDArray[np.uint8]:
            got = buf[np.minimum(start[:, None] + cols[None, :], last)]
            return np.where(cols[None, :] < length[:, None], got, 0).astype(np.uint8)

        lengths = np.column_stack([fl, cl]).astype("<i8").view(np.uint8)
        rows = np.ascontiguousarray(np.column_stack([lengths, names(f0, fl), names(c0, cl)]))
        keyed = rows.view(np.dtype((np.void, rows.shape[1]))).reshape(-1)
        uniq, first, inverse = np.unique(keyed, return_index=True, return_inverse=True)
        return uniq, first, inverse.reshape(-1)

    def _name(self, raw: bytes) -> str:
        name = self.names.get(raw)
        if name is None:
            name = self.names[raw] = raw.decode("utf-8", errors="replace")
        return name

    def _agrees(
        self, first: bytes, first_log: int, msg: NDArray[np.int64], stamp: NDArray[np.int64],
        key: NDArray[np.int64], edges: dict[tuple[str, str], int], vals: NDArray[np.float64],
    ) -> bool:  # fmt: skip
        """The first message as rosbags decodes it: the same transforms, stamps and numbers."""
        ref = TfBuilder()
        self.one(ref, self.deserialize(first), first_log)
        got = TfBuilder()
        names = list(edges)
        for i in np.flatnonzero(msg == 0).tolist():
            parent, child = names[key[i]]
            got.add(
                parent, child, int(stamp[i]), vals[i, :3].tolist(), vals[i, 3:].tolist(), static=self.static
            )
        return ref.same_as(got)
