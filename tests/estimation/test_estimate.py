"""Point estimate and spread of a weighted particle set (magnav.estimation.estimate)."""

import math

import numpy as np
import pytest

from magnav.estimation.backend import get_backend
from magnav.estimation.estimate import Estimate, weighted_estimate

# three particles, the headings on both sides of +-pi
P = np.array([[0.0, 0.0, math.pi - 0.1],
              [2.0, 1.0, -math.pi + 0.1],
              [1.0, 3.0, math.pi]])
W = np.array([0.25, 0.25, 0.5])


def test_three_particles_by_hand():
    """Mean (1, 1.75, pi): the circular mean, not the arithmetic mean pi/2 of the headings;
    deviations (-1, -1.75, -0.1), (1, -0.75, 0.1), (0, 1.25, 0) wrapped into (-pi, pi]."""
    est = weighted_estimate(P, W)
    assert est.mean[0] == pytest.approx(1.0) and est.mean[1] == pytest.approx(1.75)
    assert abs(abs(est.mean[2]) - math.pi) < 1e-12
    want = np.array([[0.5, 0.25, 0.05],
                     [0.25, 1.6875, 0.025],
                     [0.05, 0.025, 0.005]])
    np.testing.assert_allclose(est.cov, want, rtol=1e-10, atol=1e-15)
    assert np.array_equal(est.cov, est.cov.T)
    assert est.det_pos_cov == pytest.approx(0.5 * 1.6875 - 0.25**2)
    assert est.det_cov == pytest.approx(np.linalg.det(want))


def test_the_numba_backend_gives_the_same_estimate():
    with np.errstate(divide="ignore"):
        lw = np.log(W)
    mean, cov = get_backend("numba").estimate(P, lw)
    ref = weighted_estimate(P, W)
    np.testing.assert_allclose(mean[:2], ref.mean[:2], rtol=1e-12)
    assert abs(abs(mean[2]) - math.pi) < 1e-12
    np.testing.assert_allclose(cov, ref.cov, rtol=1e-10, atol=1e-15)


def test_zero_weight_particles_do_not_count():
    p = np.vstack([P, [[50.0, -50.0, 0.0]]])
    est = weighted_estimate(p, np.append(W, 0.0))
    np.testing.assert_allclose(est.mean[:2], [1.0, 1.75])
    np.testing.assert_allclose(est.cov, weighted_estimate(P, W).cov, rtol=1e-12)


def test_det_pos_cov_is_the_2x2_block():
    cov = np.array([[2.0, 0.5, 0.3], [0.5, 1.0, 0.2], [0.3, 0.2, 3.0]])
    est = Estimate(mean=np.zeros(3), cov=cov)
    assert est.det_pos_cov == pytest.approx(1.75)
    assert est.det_cov == pytest.approx(np.linalg.det(cov))
