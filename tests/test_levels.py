"""The data levels report.json records: force noise and position resolution."""

from __future__ import annotations

import numpy as np

from impercept.read.levels import data_levels, force_noise, position_step


def test_force_noise_recovers_white_noise_under_a_smooth_force() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(200_000) * 1e-3
    smooth = np.column_stack([5 * np.sin(np.pi * t), 2 * np.cos(2 * np.pi * 1.3 * t), -3 + t * 0.01])
    sigma = np.array([0.01, 0.02, 0.05])
    got = force_noise(smooth + sigma * rng.standard_normal(smooth.shape))
    np.testing.assert_allclose(got, sigma, rtol=0.02)


def test_position_step_is_the_quantum_of_rounded_positions() -> None:
    rng = np.random.default_rng(1)
    p = np.cumsum(rng.standard_normal((50_000, 3)) * 1e-4, axis=0)
    q = np.array([1e-4, 5e-5, 2e-5])
    got = position_step(np.round(p / q) * q)
    np.testing.assert_allclose(got, q, rtol=1e-6)
    levels = data_levels(np.zeros((10, 3)), np.zeros((10, 3)))
    assert levels["position_step_m"] == [None, None, None]
