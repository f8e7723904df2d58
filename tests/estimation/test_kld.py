"""KLD-sampling: Fox's bound against the chi-square quantile, counts that follow the spread."""

import math

import numpy as np
import pytest
from scipy.stats import chi2

from magnav.estimation.kld import (
    KLDOptions,
    kld_bound,
    kld_count,
    kld_options,
    kld_resample,
    occupied_bins,
)
from magnav.estimation.particle_filter import ParticleFilter
from magnav.maps.synthetic import gaussian_peak_map


@pytest.mark.parametrize("k", [2, 5, 20, 100, 1000])
def test_bound_is_the_chi_square_quantile(k):
    """Fox's eq. 13 is Wilson-Hilferty's chi2_(k-1, 1-delta) / (2 epsilon)."""
    eps, delta = 0.05, 0.01
    exact = chi2.ppf(1 - delta, k - 1) / (2 * eps)
    z = float(-np.sqrt(2) * __import__("scipy.special").special.erfcinv(2 * (1 - delta)))
    assert kld_bound(k, eps, z) == pytest.approx(exact, rel=0.03 if k > 2 else 0.15)
    assert kld_bound(1, eps, z) == 0.0


def test_z_as_a_probability_is_refused():
    with pytest.raises(ValueError, match="quantile"):
        KLDOptions(50, 500, z=0.99)
    with pytest.raises(ValueError, match="n_min <= n_max"):
        KLDOptions(500, 50)
    with pytest.raises(ValueError, match="pair"):
        kld_options({"n_particles": (10, 20, 30), "kld_epsilon": 0.05, "kld_z": 2.326,
                     "kld_bin": (0.25, 0.25, 0.35)})


def test_count_follows_the_spread():
    rng = np.random.default_rng(0)
    opt = KLDOptions(20, 5000)
    counts = []
    for spread in (0.01, 0.3, 1.0, 3.0):
        p = 0.12 + rng.normal(0.0, spread, (5000, 3)) * [1.0, 1.0, 0.1]  # 0.12: a bin centre
        counts.append(kld_count(p, opt))
    assert counts[0] == 20  # one bin: n_min
    assert counts == sorted(counts) and counts[-1] > 10 * counts[0]
    # the kept prefix meets the bound for the bins it occupies
    p = rng.normal(0.0, 0.3, (5000, 3)) * [1.0, 1.0, 0.1]
    n = kld_count(p, opt)
    assert n < 5000 and n >= kld_bound(occupied_bins(p[:n], opt.bin_size), opt.epsilon, opt.z)


def test_resample_draws_n_max_uniforms_and_keeps_a_prefix():
    opt = KLDOptions(10, 300)
    p = np.random.default_rng(1).normal(0.0, 1.0, (200, 3))
    w = np.full(200, 1 / 200)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    idx = kld_resample(w, p, a, opt)
    b.random(300)
    assert a.random() == b.random()  # the same draws, whatever the count
    assert 10 <= idx.size <= 300 and idx.max() < 200


def _filter(backend):
    field = gaussian_peak_map()
    pf = ParticleFilter(field, rng=np.random.default_rng(2), backend=backend,
                        kld=KLDOptions(30, 400), entropy_method="exact",
                        resample_threshold=1.0)  # resamples at every step
    pf.initialize_gaussian((0.5, 2.25, 0.0), (0.2, 0.2, math.radians(10)))
    sim = np.random.default_rng(3)
    x = np.array([0.5, 2.25])
    trace = []
    for _ in range(80):
        x[0] += 0.02
        pf.predict(0.2, 0.0)
        pf.update(float(field(x[0], x[1])) + 150.0 * sim.standard_normal())
        trace.append((pf.n, pf.entropy, *pf.estimate().mean))
        pf.resample_if_needed()
    return np.array(trace)


def test_variable_count_on_both_backends():
    a, b = _filter("numpy"), _filter("numba")
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    assert len(set(a[:, 0])) > 2 and a[:, 0].max() <= 400 and a[:, 0].min() >= 30
    assert np.all(np.isfinite(a[1:, 1]))
