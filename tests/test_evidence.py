"""The merging's evidence (segment/evidence.py) and the segment table's environment stiffness
(segment/table.py): the likelihood ratio's null distribution on stationary simulated data, its
power on a real step, chi2 against scipy-free reference values, and k_env along a tilted normal."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from impercept import estimate
from impercept.params import Params, RefineParams
from impercept.report.files import segments_csv
from impercept.segment import segment_log
from impercept.segment.batch import batch_estimate
from impercept.segment.directions import principal_directions
from impercept.segment.evidence import chi2_cdf, lr_statistic, lr_threshold, residual_tau, stiffness_lr
from impercept.segment.factor import RowBlocks, segment_factor
from impercept.segment.table import env_stiffness
from impercept.simulate.spring import simulate_constant_spring
from impercept.simulate.weighing_machine import SPRING_N_PER_M, simulate_weighing_machine


def test_chi2_cdf_matches_closed_forms() -> None:
    # chi2(2): 1 - exp(-x/2); chi2(1): erf(sqrt(x/2))
    for x in (0.1, 1.0, 5.0, 20.0):
        assert chi2_cdf(x, 2) == pytest.approx(1 - math.exp(-x / 2), rel=1e-10)
        assert chi2_cdf(x, 1) == pytest.approx(math.erf(math.sqrt(x / 2)), rel=1e-10)
    # the 99% point of chi2(9) is 21.666 (tables)
    assert lr_threshold(RefineParams(LR_ALPHA=0.01)) == pytest.approx(21.666, abs=1e-3)
    assert math.isinf(lr_threshold(RefineParams(LR_ALPHA=0.0)))


def _null(seed: int) -> list[float]:
    """LR statistics of random cuts of one stationary log (one spring throughout)."""
    sim = simulate_constant_spring(seed, duration_s=20.0, period_s=(1e-3, 2e-3)[seed % 2])
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
    blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
    cu = np.concatenate(([0.0], np.cumsum(res.du)))
    rng = np.random.default_rng(seed)
    t, n, rp = res.period_s, res.n_samples, RefineParams()
    out = []
    for _ in range(60):
        la, lb = rng.uniform(0.3, 3.0, 2)
        b = int(rng.integers(int(4 / t), n - int(4 / t)))
        a, c = b - int(la / t), b + int(lb / t)
        (u1, n1), (u2, n2) = blocks.factor(a, b), blocks.factor(b, c)
        lr = stiffness_lr(u1, n1, u2, n2, 0.1)
        out.append(lr_statistic(lr, n1 + n2, float(cu[c] - cu[a]), rp))
    return out


def test_false_boundary_rate_on_stationary_data_is_near_nominal() -> None:
    # held-out seeds (LR_ROWS_PER_U = 60 was calibrated on seeds 10-15): at alpha = 5% the rate
    # of cuts judged different should be near 5%, not 0 (test without power) nor far above
    stats = np.array([s for seed in (40, 41, 42, 43) for s in _null(seed)])
    rate = float(np.mean(stats > lr_threshold(RefineParams(LR_ALPHA=0.05))))
    assert 0.005 <= rate <= 0.15, rate


def test_a_stiffness_step_is_far_beyond_the_threshold() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(3000) * 1e-3
    p = 0.004 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    k1, k2 = np.diag([300.0, 100.0, 50.0]), np.diag([300.0, 100.0, 250.0])
    f = np.concatenate([p[:1500] @ k1, p[1500:] @ k2]) + 0.01 * rng.standard_normal((3000, 3))
    du = np.full(3000, 0.01)
    ua, na = segment_factor(p, f, du, np.zeros(3), 0, 1500)
    ub, nb = segment_factor(p, f, du, np.zeros(3), 1500, 3000)
    same_a, nsa = segment_factor(p, f, du, np.zeros(3), 0, 750)
    same_b, nsb = segment_factor(p, f, du, np.zeros(3), 750, 1500)
    rp = RefineParams(LR_ALPHA=0.01)
    step = lr_statistic(stiffness_lr(ua, na, ub, nb, 0.01), na + nb, 30.0, rp)
    same = lr_statistic(stiffness_lr(same_a, nsa, same_b, nsb, 0.01), nsa + nsb, 15.0, rp)
    assert step > 100 * lr_threshold(rp)
    assert same < lr_threshold(rp)


def test_k_env_along_a_tilted_normal_is_the_springs() -> None:
    # a 400 N/m spring along n (tilted 30 deg from z), free across it, seen through Kv = 700:
    # the apparent stiffness along n is k Kv / (k + Kv); k_env along n must give back 400
    kv, k_true = 700.0, 400.0
    n = np.array([0.0, math.sin(math.radians(30)), -math.cos(math.radians(30))])
    k_app = k_true * kv / (k_true + kv)
    rng = np.random.default_rng(5)
    t = np.arange(4000) * 1e-3
    p = 0.003 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    depth = p @ n
    f = np.outer(k_app * depth, n) + 2.0 * n + 0.005 * rng.standard_normal((4000, 3))  # pushes along n
    u, cnt = segment_factor(p, f, np.full(4000, 0.01), np.zeros(3), 0, 4000)
    est = batch_estimate(u, cnt, period_s=1e-3, p0_m=np.zeros(3), a_param=0.5, s0_N=0.01)
    assert est is not None
    env = env_stiffness(est, f.mean(axis=0), kv=kv, a_param=0.5)
    assert env.normal is not None and abs(abs(float(env.normal @ n)) - 1) < 1e-3
    assert env.normal_dir is not None and env.normal_dir.label == "soft"
    assert env.normal_dir.k_env_N_per_m == pytest.approx(k_true, rel=0.01)
    assert env.k_env_normal_band is not None and env.k_env_normal_band < 0.05 * k_true  # "band under 5 %"
    # the z axis sees cos^2 of the spring: k_zz = k_app cos^2(30), k_env from that, not 400
    kzz = k_app * 0.75
    assert env.k_env_axes[2] == pytest.approx(kzz * kv / (kv - kzz), rel=0.01)
    assert env.axis_labels[0] == "free" and env.k_env_axes[0] is None


def test_a_negative_stiffness_is_non_passive_with_no_k_env() -> None:
    rng = np.random.default_rng(6)
    t = np.arange(3000) * 1e-3
    p = 0.003 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    f = p @ np.diag([-150.0, 200.0, 0.0]) + 0.005 * rng.standard_normal((3000, 3)) + [0.0, 0.0, -1.0]
    u, cnt = segment_factor(p, f, np.full(3000, 0.01), np.zeros(3), 0, 3000)
    est = batch_estimate(u, cnt, period_s=1e-3, p0_m=np.zeros(3), a_param=0.5, s0_N=0.01)
    assert est is not None
    env = env_stiffness(est, f.mean(axis=0), kv=700.0, a_param=0.5)
    assert env.axis_labels[0] == "non-passive" and env.k_env_axes[0] is None
    assert env.axis_labels[1] == "soft"


def test_refinement_constants_are_reachable_by_dotted_names() -> None:
    p = Params.from_mapping({"refinement.MERGE_FACTOR": "1.5", "refinement": {"ROUNDS": 3}})
    assert p.refinement.MERGE_FACTOR == 1.5 and p.refinement.ROUNDS == 3
    assert p.get("refinement.MERGE_FACTOR") == 1.5
    assert Params.from_mapping(p.as_dict()) == p
    assert p.replace(**{"refinement.LOOSE_E": 0.4}).refinement.LOOSE_E == 0.4


def test_segments_csv_gives_the_scales_spring_per_axis_and_along_the_normal() -> None:
    sim = simulate_weighing_machine(0)
    segments, _ = segment_log(estimate(sim.time_s, sim.p_r_m, sim.f_N))
    rows = list(csv.DictReader(io.StringIO(segments_csv(segments))))
    assert [r["normal_label"] for r in rows] == ["free", "soft", "rigid", "soft", "free"]
    for r in (rows[1], rows[3]):  # on the spring (truth: 312 N/m along z, the normal)
        assert float(r["k_env_zz_N_per_m"]) == pytest.approx(SPRING_N_PER_M, rel=0.03)
        assert float(r["k_env_normal_N_per_m"]) == pytest.approx(SPRING_N_PER_M, rel=0.05)
        assert abs(float(r["normal_z"])) > 0.99
    assert rows[2]["k_env_zz_N_per_m"] == "inf" and rows[0]["k_env_zz_N_per_m"] == ""


def test_the_residual_correlation_time_makes_the_ratio_chi_square_without_a_constant() -> None:
    # tau from each log's own residuals (no calibrated constant): on stationary logs at 1, 2 and
    # 5 ms, the rate of cuts beyond chi2(9)'s 5% point should be near 5% (measured 2-16% per log)
    rates = []
    for seed, period in ((50, 1e-3), (51, 2e-3), (52, 5e-3)):
        sim = simulate_constant_spring(seed, duration_s=20.0, period_s=period)
        res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
        blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
        tau = residual_tau(res, blocks, [])
        assert 2.0 < tau < 60.0  # at least phi's [1 2 1] filter's 8/3, well below a segment
        rng = np.random.default_rng(seed)
        t, n = res.period_s, res.n_samples
        hits = 0
        for _ in range(80):
            la, lb = rng.uniform(0.3, 3.0, 2)
            b = int(rng.integers(int(4 / t), n - int(4 / t)))
            (u1, n1), (u2, n2) = blocks.factor(b - int(la / t), b), blocks.factor(b, b + int(lb / t))
            hits += stiffness_lr(u1, n1, u2, n2, 1e-6) / tau > lr_threshold(RefineParams(LR_ALPHA=0.05))
        rates.append(hits / 80)
    assert 0.01 <= float(np.mean(rates)) <= 0.15, rates


def test_principal_directions_stay_inside_the_subspace_the_data_determine() -> None:
    # the tip hardly moves along x (1 um): K's x column is a guess; the determined directions are
    # the eigenvectors of the y-z block (y: 200 N/m, z: 50 N/m), x comes last and unknown
    rng = np.random.default_rng(8)
    t = np.arange(4000) * 1e-3
    p = 0.003 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    p[:, 0] *= 3e-4
    k = np.array([[300.0, 100.0, 0.0], [100.0, 200.0, 0.0], [0.0, 0.0, 50.0]])
    f = p @ k.T + 0.01 * rng.standard_normal((4000, 3))
    u, cnt = segment_factor(p, f, np.full(4000, 0.01), np.zeros(3), 0, 4000)
    est = batch_estimate(u, cnt, period_s=1e-3, p0_m=np.zeros(3), a_param=0.5, s0_N=0.01)
    assert est is not None
    dirs = principal_directions(est.theta_I, est.s_eff, est.g, kv=700.0, a_param=0.5)
    assert [d.label for d in dirs] == ["soft", "soft", "unknown"]
    assert abs(dirs[0].axis[1]) > 0.999 and dirs[0].k_N_per_m == pytest.approx(200.0, rel=0.02)
    assert abs(dirs[1].axis[2]) > 0.999 and dirs[1].k_N_per_m == pytest.approx(50.0, rel=0.05)
    assert abs(dirs[2].axis[0]) > 0.99


def test_stiffness_lr_equals_two_direct_least_squares_fits() -> None:
    # the ratio from the factors against the same ratio from the rows themselves: separate fits
    # of phi on psi_s on each side (W_1), and one fit on both with the K columns shared (W_0)
    rng = np.random.default_rng(11)
    t = np.arange(2400) * 1e-3
    p = 0.004 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    k1, k2 = np.diag([300.0, 100.0, 50.0]), np.diag([320.0, 90.0, 150.0])
    f = np.concatenate([p[:1200] @ k1, p[1200:] @ k2]) + 0.02 * rng.standard_normal((2400, 3))
    f += np.array([0.5, -0.2, 0.1])  # an offset, free on each side in both models
    du = np.full(2400, 0.01)
    ua, na = segment_factor(p, f, du, np.zeros(3), 0, 1200)
    ub, nb = segment_factor(p, f, du, np.zeros(3), 1200, 2400)
    s0 = 0.01
    lr = stiffness_lr(ua, na, ub, nb, s0)

    def rows(k0: int, k1_: int) -> tuple[np.ndarray, np.ndarray]:
        k = np.arange(max(k0, 2), k1_)
        mean = 0.25 * (p[k] + p[k - 2]) + 0.5 * p[k - 1]
        q = [mean, 0.5 * (p[k] - p[k - 2]), p[k] - 2 * p[k - 1] + p[k - 2]]
        psi = np.column_stack([np.ones(k.size), *q])  # [1 | mean position | 1st | 2nd differences]
        return psi, f[k] + 2 * f[k - 1] + f[k - 2]

    (pa, fa), (pb, fb) = rows(0, 1200), rows(1200, 2400)

    def residual(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = y - x @ np.linalg.lstsq(x, y, rcond=None)[0]
        return r.T @ r

    w1 = residual(pa, fa) + residual(pb, fb)
    shared = np.zeros((pa.shape[0] + pb.shape[0], 17))
    shared[: pa.shape[0], 0:3], shared[pa.shape[0] :, 0:3] = pa[:, 1:4], pb[:, 1:4]
    other = [0, 4, 5, 6, 7, 8, 9]
    shared[: pa.shape[0], 3:10], shared[pa.shape[0] :, 10:17] = pa[:, other], pb[:, other]
    w0 = residual(shared, np.concatenate([fa, fb]))
    n = na + nb
    floor = n * s0**2 * np.eye(3)
    direct = n * (np.linalg.slogdet(w0 + floor)[1] - np.linalg.slogdet(w1 + floor)[1])
    assert lr == pytest.approx(direct, rel=1e-6)
    assert lr > 1000  # K_zz 50 -> 150 N/m at this noise: far from one stiffness
