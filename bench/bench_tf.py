"""tf lookups of an hour-long 1 kHz log: 3.6 M query times through a 9-edge chain
(map -> base_link -> link_1 .. link_6 -> link_ft -> link_probe, tf at 100 Hz, two static edges),
against one pass of numpy over the same arrays (np.interp of the translations: the floor any
interpolating lookup pays). Prints seconds and the ratio, measured side by side."""

from __future__ import annotations

import itertools
import time

import numpy as np
from scipy.spatial.transform import Rotation

from impercept.read.ros.tf_tree import TfBuilder

S = 1_000_000_000


def main(n_query: int = 3_600_000, seconds: int = 3600) -> None:
    rng = np.random.default_rng(0)
    stamps = np.arange(0, seconds * S + 1, S // 100, dtype=np.int64)
    build = TfBuilder()
    build.add("map", "base_link", 0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], static=True)
    names = ["base_link", *(f"link_{i}" for i in range(1, 7)), "link_ft"]
    trans = []
    for parent, child in itertools.pairwise(names):
        q = Rotation.random(stamps.shape[0], random_state=int(rng.integers(1 << 30))).as_quat()
        p = rng.normal(size=(stamps.shape[0], 3))
        build.add_arrays(parent, child, stamps, p, q)
        trans.append(p)
    build.add("link_ft", "link_probe", 0, [0.0, 0.0, 0.1], [1.0, 0.0, 0.0, 0.0], static=True)
    t0 = time.perf_counter()
    tree = build.tree()
    t_build = time.perf_counter() - t0
    t = np.linspace(0, seconds * S, n_query).astype(np.int64)
    t0 = time.perf_counter()
    got = tree.lookup("map", "link_probe", t)
    t_lookup = time.perf_counter() - t0
    t0 = time.perf_counter()
    tf = t.astype(np.float64)
    sf = stamps.astype(np.float64)
    for p in trans:
        for a in range(3):
            np.interp(tf, sf, p[:, a])
    t_floor = time.perf_counter() - t0
    assert got.translation.shape == (n_query, 3)
    print(f"tf tree from {len(trans)} edges x {stamps.shape[0]} transforms: {t_build:.3f} s")
    print(f"{n_query} lookups map <- link_probe ({len(trans) + 2} edges): {t_lookup:.3f} s")
    print(f"floor, np.interp of the translations only: {t_floor:.3f} s; ratio {t_lookup / t_floor:.2f}x")


if __name__ == "__main__":
    main()
