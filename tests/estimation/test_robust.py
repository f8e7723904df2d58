"""The robust filter's pieces (magnav.estimation.robust): the outlier mixture, the gate, the
evidence tracker, the options."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from magnav.estimation.robust import (
    ROBUST_KEYS,
    EvidenceTracker,
    RobustOptions,
    gate_threshold,
    mixture_log_likelihood,
    robust_options,
)
from magnav.params import PAPER_DEFAULTS, ROBUST_DEFAULTS


def test_paper_defaults_are_the_plain_gaussian_filter():
    # a default that switched a robust option on would change the paper's figures
    assert not robust_options(PAPER_DEFAULTS).active
    assert set(ROBUST_KEYS) == set(ROBUST_DEFAULTS)
    assert robust_options(ROBUST_DEFAULTS).active


def test_mixture_against_scipy():
    z, vals, eps, rng_nt = 100.0, np.array([100.0, 400.0, 3000.0]), 0.05, 1e5
    ll = norm.logpdf(z, vals, 150.0)
    want = np.log((1 - eps) * norm.pdf(z, vals, 150.0) + eps / rng_nt)
    np.testing.assert_allclose(mixture_log_likelihood(ll, eps, rng_nt), want, rtol=1e-12)
    out = mixture_log_likelihood(np.array([-np.inf, ll[0]]), eps, rng_nt)
    assert out[0] == -np.inf  # off the map stays impossible


def test_gate_threshold_is_the_density_at_g_sigma():
    assert gate_threshold(150.0, 6.0) == pytest.approx(norm.logpdf(6.0 * 150.0, 0.0, 150.0))


def test_evidence_tracker_by_hand():
    t = EvidenceTracker(0.1, 0.5)
    assert t.add(math.log(2.0)) == 0.0  # initialised to the first value
    p = t.add(-np.inf)  # w = 0: slow 2 - 0.2 = 1.8, fast 2 - 1 = 1
    assert t.w_slow == pytest.approx(1.8) and t.w_fast == pytest.approx(1.0)
    assert p == pytest.approx(1.0 - 1.0 / 1.8)


def test_robust_options_are_checked():
    with pytest.raises(ValueError, match="outlier_prob"):
        RobustOptions(outlier_prob=1.0)
    with pytest.raises(ValueError, match="recovery_alphas"):
        RobustOptions(recovery_alphas=(0.5, 0.1))
    with pytest.raises(ValueError, match="on_missing"):
        RobustOptions(on_missing="skip")
    with pytest.raises(ValueError, match="gate_sigma"):
        RobustOptions(gate_sigma=-1.0)


def test_robust_options_from_a_parameter_mapping():
    opts = robust_options({**PAPER_DEFAULTS, **ROBUST_DEFAULTS, "recovery_alphas": [0.01, 0.2],
                           "recovery_std": [0.1, 0.2, 0.3]})
    assert opts.recovery_alphas == (0.01, 0.2) and opts.recovery_std == (0.1, 0.2, 0.3)
    assert opts.outlier_prob == ROBUST_DEFAULTS["outlier_prob"]
    assert opts.gate_sigma == ROBUST_DEFAULTS["gate_sigma"]
    for key, value in (("outlier_prob", 0.01), ("gate_sigma", 3.0), ("on_missing", "predict"),
                       ("recovery_alphas", (0.1, 0.5))):
        assert RobustOptions(**{key: value}).active, key
    assert not RobustOptions(outlier_range=10.0, recovery_min=0.9).active


def test_mixture_is_off_at_zero_and_has_a_floor():
    ll = np.array([-5.0, -1e4, -np.inf])
    assert mixture_log_likelihood(ll, 0.0, 1e5) is ll
    out = mixture_log_likelihood(ll, 0.1, 1e5)
    assert out[1] == pytest.approx(math.log(0.1 / 1e5))  # a wild reading: the uniform floor
    assert out[2] == -np.inf


def test_evidence_tracker_without_evidence_injects_nothing():
    t = EvidenceTracker(0.1, 0.5)
    assert t.add(-np.inf) == 0.0 and t.add(-np.inf) == 0.0  # w_slow stays 0
    assert t.add(math.log(3.0)) == 0.0  # evidence rising: the fast average leads
