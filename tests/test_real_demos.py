"""The real wiping demonstrations (tests/data/shared/real-demos): approach, contact, retreat.

The contact is found here from the force alone, independently of the estimator, by the project's
one ruler (bench/real_edges.py): fz more than 8 N below its lifted-off value (the larger median of
fz over the first and the last 0.5 s); each of these four demonstrations has one contact by it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bench.real_edges import RULERS, contacts, contacts_of, live_from_s
from impercept import Params, estimate
from impercept.read import read_log
from impercept.read.records import Recording
from impercept.segment import segment_log

SINGLE_CONTACT = ("rim-1", "rim-2", "rim-3", "rim-4")


def _contact_s(rec: Recording) -> tuple[float, float]:
    """The demonstration's one contact by the project's ruler (bench/real_edges.py)."""
    (only,) = contacts(rec)
    return only


Demos = dict[str, tuple[Recording, np.ndarray, np.ndarray]]


@pytest.fixture(scope="module")
def demos(shared_data: Path) -> Demos:
    out = {}
    for name in SINGLE_CONTACT:
        rec = read_log(shared_data / "real-demos" / f"wiping-{name}.csv")
        params, _ = Params().for_period(rec.period_s)
        res = estimate(rec.time_s, rec.p_r_m, rec.f_N, params)
        segments, _ = segment_log(res)
        boundaries = np.array([s.t_start_s for s in segments[1:]])
        out[name] = (rec, boundaries, rec.time_s[res.detections.kappa])
    return out


def test_few_boundaries_inside_the_contact(demos: Demos) -> None:
    for name, (rec, boundaries, online) in demos.items():
        t0, t1 = _contact_s(rec)
        live = live_from_s(rec)
        inside = [b for b in boundaries if t0 + 1 < b < t1 - 1 and abs(b - live) > 0.05]
        online_inside = [d for d in online if t0 + 1 < d < t1 - 1]
        assert len(inside) <= 3, (name, (t0, t1), inside)
        assert len(inside) < len(online_inside), (name, inside, online_inside)


def test_the_contact_begins_and_ends_at_boundaries(demos: Demos) -> None:
    edges_found, edges = 0, 0
    for rec, boundaries, _ in demos.values():
        t0, t1 = _contact_s(rec)
        for edge in (t0, t1):
            if edge <= live_from_s(rec):
                continue  # rim-4's contact begins while its sensor is stuck
            edges += 1
            edges_found += int(np.min(np.abs(boundaries - edge)) <= 0.7)
    assert edges == 7
    assert edges_found >= 6, edges_found


def test_the_ruler_takes_the_lifted_off_value_from_the_lifted_end() -> None:
    """A log that starts lifted off (fz 0) and ends pressing (fz -15 N): by the ruler, two contacts
    whose edges are where fz crosses -8 N; by the last 0.5 s alone, the lifted-off value would be
    -15 N and only the part of the pushes beyond 23 N would count."""
    period = 0.01
    t = np.arange(0.0, 12.0, period)
    fz = np.zeros_like(t)
    for a, b in ((2.0, 5.0), (8.0, 12.0)):  # ramps of 0.5 s down to -30 N, up again after b - 0.5
        inside = (t >= a) & (t < b)
        fz[inside] = -30.0 * np.clip(np.minimum(t[inside] - a, b - t[inside]) / 0.5, 0.0, 1.0)
    fz[t >= 10.0] = -15.0
    found = contacts_of(t, fz, period)
    assert len(found) == 2
    (on1, off1), (on2, off2) = found
    assert on1 == pytest.approx(2.0 + 0.5 * 8.0 / 30.0, abs=1.5 * period)
    assert off1 == pytest.approx(5.0 - 0.5 * 8.0 / 30.0, abs=1.5 * period)
    assert on2 == pytest.approx(8.0 + 0.5 * 8.0 / 30.0, abs=1.5 * period)
    assert off2 == pytest.approx(t[-1], abs=period)  # still on at the end: no release there
    last_only = contacts_of(t, fz, period, RULERS[1])
    assert last_only[0][0] == pytest.approx(2.0 + 0.5 * 23.0 / 30.0, abs=1.5 * period)
