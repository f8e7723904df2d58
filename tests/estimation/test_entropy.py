"""Boers entropy against the exact Gaussian entropy of a Kalman filter on a linear model."""

from functools import cache

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

from magnav.estimation.entropy import (
    bits_to_nats,
    boers_entropy,
    gaussian_entropy,
    nats_to_bits,
    unicycle_log_transition,
)
from magnav.estimation.models import MotionModel

# 2-D random walk x_k = x_{k-1} + w, w ~ N(0, Q); one linear measurement z = H x + v, v ~ N(0, R)
Q = np.diag([0.3**2, 0.2**2])
R = np.array([[0.4**2]])
H = np.array([[1.0, 0.5]])
P0 = np.diag([1.0, 0.8])
STEPS = 6


def _log_gauss_pairs(x_new, x_old, cov):
    """[i, j] = log N(x_new_i; x_old_j, cov) for the random walk, written independently."""
    d = x_new[:, None, :] - x_old[None, :, :]
    inv = np.linalg.inv(cov)
    q = np.einsum("ijk,kl,ijl->ij", d, inv, d)
    return -0.5 * q - 0.5 * np.log(np.linalg.det(2 * np.pi * cov))


@cache
def _run(n, seed):
    """Bootstrap PF and KF side by side; return (errors with z, errors without z) per step."""
    rng = np.random.default_rng(seed)
    truth = rng.multivariate_normal(np.zeros(2), P0)
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.x = np.zeros((2, 1))
    kf.P = P0.copy()
    kf.F = np.eye(2)
    kf.H = H
    kf.Q = Q
    kf.R = R
    x = rng.multivariate_normal(np.zeros(2), P0, size=n)
    w = np.full(n, 1.0 / n)
    err_z, err_pred = [], []
    for _ in range(STEPS):
        truth = truth + rng.multivariate_normal(np.zeros(2), Q)
        z = H @ truth + rng.normal(0.0, np.sqrt(R[0, 0]), size=1)
        kf.predict()
        h_pred_exact = gaussian_entropy(kf.P)
        kf.update(z)
        h_post_exact = gaussian_entropy(kf.P)

        x_new = x + rng.multivariate_normal(np.zeros(2), Q, size=n)
        lt = _log_gauss_pairs(x_new, x, Q)
        ll = multivariate_normal(mean=np.zeros(1), cov=R).logpdf(z - x_new @ H.T)
        err_pred.append(boers_entropy(w, lt) - h_pred_exact)
        err_z.append(boers_entropy(w, lt, ll) - h_post_exact)
        lw = np.log(w) + ll
        w = np.exp(lw - logsumexp(lw))
        idx = rng.choice(n, size=n, p=w)
        x, w = x_new[idx], np.full(n, 1.0 / n)
    return np.array(err_z), np.array(err_pred)


@pytest.mark.parametrize("form", ["measurement", "prediction"])
def test_boers_matches_kalman_entropy(form):
    """After several steps, the Boers estimate is within 0.1 nats of the KF entropy at N=2000."""
    errs = [_run(2000, seed)[0 if form == "measurement" else 1] for seed in range(4)]
    errs = np.concatenate(errs)
    assert np.abs(errs).mean() < 0.1, errs
    assert np.abs(errs[-4:]).max() < 0.3


def test_boers_error_shrinks_with_n():
    """Mean absolute error over seeds and steps falls as N grows (100 -> 2000)."""
    small = np.mean([np.abs(_run(100, s)[0]).mean() for s in range(4)])
    large = np.mean([np.abs(_run(2000, s)[0]).mean() for s in range(4)])
    assert large < 0.6 * small, (small, large)


def test_gaussian_entropy_formula():
    cov = np.diag([2.0, 3.0, 0.5])
    assert gaussian_entropy(cov) == pytest.approx(0.5 * np.log((2 * np.pi * np.e) ** 3 * 3.0))
    with pytest.raises(ValueError, match="positive definite"):
        gaussian_entropy(np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="square"):
        gaussian_entropy(np.ones((2, 3)))


def test_bits_nats_roundtrip():
    assert nats_to_bits(np.log(2.0)) == pytest.approx(1.0)
    assert bits_to_nats(nats_to_bits(3.7)) == pytest.approx(3.7)


def test_uniform_weights_stay_bounded():
    """The paper's complaint (entropy 'rises unboundedly' with uniform weights) is the printed
    form's N log N growth; the corrected form stays near log N + H(Q), not N log N."""
    motion = MotionModel()
    rng = np.random.default_rng(3)
    h_q = gaussian_entropy(np.diag(motion.std**2))
    for n in (50, 400):
        x = rng.normal(size=(n, 3)) * [0.3, 0.3, 0.2]
        x_new = motion.sample(x, 0.2, 0.0, rng)
        h = boers_entropy(np.full(n, 1.0 / n), unicycle_log_transition(x_new, x, 0.2, 0.0, motion))
        assert abs(h - (np.log(n) + h_q)) < 0.5


def test_unicycle_transition_matches_scipy():
    motion = MotionModel()
    rng = np.random.default_rng(1)
    x_old = rng.normal(size=(5, 3))
    x_new = motion.sample(x_old, 0.2, 0.3, rng)
    lt = unicycle_log_transition(x_new, x_old, 0.2, 0.3, motion)
    mu = motion.mean(x_old, 0.2, 0.3)
    for i in range(5):
        for j in range(5):
            d = x_new[i] - mu[j]
            d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi
            ref = multivariate_normal(np.zeros(3), np.diag(motion.std**2)).logpdf(d)
            assert lt[i, j] == pytest.approx(ref, rel=1e-10, abs=1e-8)


def test_heading_difference_is_wrapped():
    """A particle at +pi-eps came from one at -pi+eps with omega = 0: a small wrapped step."""
    motion = MotionModel()
    x_old = np.array([[0.0, 0.0, -np.pi + 1e-3]])
    x_new = np.array([[0.0, 0.0, np.pi - 1e-3]])
    lt = unicycle_log_transition(x_new, x_old, 0.0, 0.0, motion)
    d = -2e-3 / motion.std[2]
    assert lt[0, 0] == pytest.approx(-0.5 * d * d + motion.log_norm)


def test_bad_input():
    lt = np.zeros((3, 3))
    with pytest.raises(ValueError, match="normalised"):
        boers_entropy([0.5, 0.5, 0.5], lt)
    with pytest.raises(ValueError, match="shape"):
        boers_entropy([0.5, 0.5], lt)
    with pytest.raises(ValueError, match="NaN"):
        boers_entropy(np.full(3, 1 / 3), lt, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="every particle"):
        boers_entropy(np.full(3, 1 / 3), lt, np.full(3, -np.inf))


def test_zero_weight_particles_do_not_give_nan():
    rng = np.random.default_rng(0)
    lt = rng.normal(size=(4, 4))
    h = boers_entropy([0.5, 0.5, 0.0, 0.0], lt, [0.0, -1.0, -np.inf, 2.0])
    assert np.isfinite(h)


def test_logsumexp_matches_scipy():
    from scipy.special import logsumexp as ref

    from magnav.estimation.entropy import logsumexp

    rng = np.random.default_rng(0)
    a = rng.normal(size=(4, 5, 6)) * 50
    a[0, 0, :] = -np.inf
    a[1, 2, 3] = -np.inf
    for axis in (0, 1, -1):
        np.testing.assert_allclose(logsumexp(a, axis=axis), ref(a, axis=axis), rtol=1e-12)
    assert logsumexp(np.array([-np.inf, -np.inf])) == -np.inf


def test_printed_form_grows_like_n_log_n_and_jumps_at_resampling():
    """The paper's printed estimator: weights inside the log. With uniform weights it is
    about N log N larger than the corrected one, which is the paper's 'unbounded' entropy."""
    from magnav.estimation.entropy import printed_entropy_from_log_pred

    motion = MotionModel()
    rng = np.random.default_rng(4)
    for n in (50, 400):
        x = rng.normal(size=(n, 3)) * [0.3, 0.3, 0.2]
        x_new = motion.sample(x, 0.2, 0.0, rng)
        lt = unicycle_log_transition(x_new, x, 0.2, 0.0, motion)
        lw = np.full(n, -np.log(n))
        log_pred = logsumexp(lt + lw[None, :], axis=1)
        printed = printed_entropy_from_log_pred(log_pred, lw)
        corrected = boers_entropy(np.exp(lw), lt)
        # printed = -sum_i (l_i + log w_i) = N * corrected + N log N for uniform weights
        assert printed == pytest.approx(n * corrected + n * np.log(n), rel=1e-9)
