"""Unicycle motion model and magnetometer model against hand computations and scipy."""

import numpy as np
import pytest
from scipy.stats import norm

from magnav.estimation.models import MeasurementModel, MotionModel, unicycle_mean
from magnav.maps.grid import GridMap

PLANE = GridMap(np.linspace(0, 4, 9), np.linspace(0, 3, 7),
                30000.0 + 100.0 * np.arange(9)[None, :] + 0.0 * np.arange(7)[:, None])


def test_unicycle_mean_by_hand():
    x = unicycle_mean([1.0, 2.0, np.pi / 2], 0.2, np.deg2rad(10), 0.1)
    np.testing.assert_allclose(x, [1.0, 2.02, np.pi / 2 + np.deg2rad(1.0)], atol=1e-15)
    # broadcasting over actions: (A, 1) controls against (M, 3) states -> (A, M, 3)
    many = unicycle_mean(np.zeros((4, 3)), 0.2, np.deg2rad([-5, 5])[:, None], 0.1)
    assert many.shape == (2, 4, 3)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        unicycle_mean(np.zeros((4, 2)), 0.2, 0.0, 0.1)




def test_sample_noise_statistics_and_reproducibility():
    m = MotionModel()
    start = np.zeros((20000, 3))
    a = m.sample(start, 0.2, 0.0, np.random.default_rng(1))
    b = m.sample(start, 0.2, 0.0, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose((a - m.mean(start, 0.2, 0.0)).std(axis=0), m.std, rtol=0.03)
    shared = np.random.default_rng(2).standard_normal((5, 3))
    np.testing.assert_array_equal(m.sample(start[:5], 0.2, 0.1, None, noise=shared),
                                  m.sample(start[:5], 0.2, 0.1, None, noise=shared))
    with pytest.raises(ValueError, match="noise_std"):
        MotionModel(noise_std=(0.01, 0.0, 0.01))


def test_log_likelihood_matches_scipy_and_rejects_off_map():
    mm = MeasurementModel(sigma=150.0)
    px = np.array([1.0, 2.5, 9.0])
    py = np.array([1.0, 1.0, 1.0])
    ll = mm.log_likelihood(30250.0, PLANE, px, py)
    np.testing.assert_allclose(ll[:2], norm(loc=[30200.0, 30500.0], scale=150.0).logpdf(30250.0))
    assert ll[2] == -np.inf
    clamp = MeasurementModel(off_map="clamp").log_likelihood(30250.0, PLANE, px, py)
    assert clamp[2] == pytest.approx(norm(30800.0, 150.0).logpdf(30250.0))
    with pytest.raises(ValueError, match="finite"):
        mm.log_likelihood(float("nan"), PLANE, px, py)
    with pytest.raises(ValueError, match="sigma"):
        MeasurementModel(sigma=-1.0)
