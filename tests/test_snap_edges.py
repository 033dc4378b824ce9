"""snap_edges finds the boundary-edge pairs within snap by ranges of the sorted boundaries: the
same result as pairing every boundary with every edge (the literal rule, below)."""

from __future__ import annotations

import numpy as np

from impercept.segment.phase_cuts import snap_edges


def _snap_literal(boundaries: np.ndarray, edges: list[int], snap: int) -> tuple[np.ndarray, np.ndarray]:
    old = [int(b) for b in boundaries]
    near = [(abs(b - e), i, j) for i, b in enumerate(old) for j, e in enumerate(edges)]
    pairs = sorted(x for x in near if x[0] <= snap)
    taken_b: set[int] = set()
    taken_e: set[int] = set()
    moved: dict[int, int] = {}
    for _, i, j in pairs:
        if i in taken_b or j in taken_e:
            continue
        taken_b.add(i)
        taken_e.add(j)
        moved[i] = edges[j]
    source = {moved.get(i, b): i for i, b in enumerate(old)}
    for j, e in enumerate(edges):
        if j not in taken_e:
            source.setdefault(e, -1)
    new = sorted(source)
    return np.asarray(new, dtype=np.int64), np.array([source[b] for b in new], dtype=np.int64)


def test_snap_edges_is_the_all_pairs_rule() -> None:
    rng = np.random.default_rng(11)
    for case in range(400):
        n_b, n_e = int(rng.integers(0, 60)), int(rng.integers(0, 40))
        span = int(rng.integers(10, 5000))
        boundaries = np.unique(rng.integers(1, span, n_b)).astype(np.int64)
        if case % 4 == 0:  # boundaries out of order and repeated edges too
            boundaries = rng.permutation(boundaries)
        edges = sorted({int(e) for e in rng.integers(1, span, n_e)})
        snap = int(rng.integers(0, 300)) if case % 5 else 0
        got = snap_edges(boundaries, edges, snap)
        want = _snap_literal(boundaries, edges, snap)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]), case
