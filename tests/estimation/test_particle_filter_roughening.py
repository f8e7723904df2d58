"""Roughening (magnav.estimation.particle_filter.roughen, ParticleFilter(roughening=K)): the
jitter's spread is K E_d N^(-1/3) per dimension (the heading's range taken around its circular
mean), it is drawn from the filter's own generator, and K = 0 is the paper's filter exactly."""

import copy
import math

import numpy as np
import pytest

import magnav.estimation.particle_filter as pf_module
from magnav.estimation.particle_filter import ParticleFilter, roughen
from magnav.estimation.resampling import resample
from magnav.maps.synthetic import gaussian_peak_map
from magnav.sim.episode import run_episode

FIELD = gaussian_peak_map()


def _collapsed(n, heads=(0.1, 0.12, 0.08), seed=0):
    """n copies of three particles (what resampling after a sharp reading leaves)."""
    base = np.array([[1.0, 2.0, heads[0]], [1.02, 2.01, heads[1]], [1.01, 1.99, heads[2]]])
    return base[np.random.default_rng(seed).integers(0, 3, n)]


@pytest.mark.parametrize("k", [0.1, 0.5])
def test_roughening_widens_a_collapsed_cloud_by_the_documented_amount(k):
    n = 6000
    p = _collapsed(n)
    out = roughen(p, k, np.random.default_rng(1))
    assert out.shape == p.shape and p is not out
    jitter = out - p
    sd = k * np.array([0.02, 0.02, 0.04]) * n ** (-1.0 / 3.0)  # ranges of the three particles
    got = jitter.std(axis=0)
    np.testing.assert_allclose(got, sd, rtol=5 * math.sqrt(1.0 / (2 * n)))
    assert np.all(np.abs(jitter.mean(axis=0)) < 4.5 * sd / math.sqrt(n))
    c = np.corrcoef(jitter.T)
    assert np.all(np.abs(c[np.triu_indices(3, 1)]) < 4.5 / math.sqrt(n))  # independent
    assert np.unique(out, axis=0).shape[0] == n  # no copies left


def test_the_heading_range_is_taken_around_the_circular_mean():
    """Headings straddling +-pi have a range of 0.04 rad, not 2 pi: the jitter is small, and
    the result is wrapped."""
    n, k = 6000, 0.5
    p = _collapsed(n, heads=(math.pi - 0.02, math.pi, -math.pi + 0.02))
    out = roughen(p, k, np.random.default_rng(2))
    dth = np.angle(np.exp(1j * (out[:, 2] - p[:, 2])))
    np.testing.assert_allclose(dth.std(), k * 0.04 * n ** (-1 / 3), rtol=5 / math.sqrt(2 * n))
    assert np.all((out[:, 2] > -math.pi) & (out[:, 2] <= math.pi))


def test_a_single_point_is_left_as_it_is_and_k_scales_the_jitter():
    p = np.tile([1.0, 2.0, 0.3], (50, 1))
    same = roughen(p, 0.2, np.random.default_rng(0))  # no range, no jitter
    np.testing.assert_array_equal(same[:, :2], p[:, :2])
    np.testing.assert_allclose(same[:, 2], p[:, 2], rtol=0, atol=1e-15)  # wrapped again
    q = _collapsed(500)
    a = roughen(q, 0.1, np.random.default_rng(5)) - q
    b = roughen(q, 0.3, np.random.default_rng(5)) - q
    np.testing.assert_allclose(b, 3.0 * a, rtol=0, atol=1e-15)  # the same draws, K x 3


def _filter(k=None, seed=4, n=200):
    kw = {} if k is None else {"roughening": k}
    pf = ParticleFilter(FIELD, n_particles=n, rng=np.random.default_rng(seed), **kw)
    pf.initialize_gaussian([2.5, 2.0, 0.0], [0.3, 0.3, 0.1])
    return pf


def _run(pf, steps=25):
    rng = np.random.default_rng(9)
    truth = np.array([2.5, 2.0, 0.0])
    out = []
    for _ in range(steps):
        truth = pf.motion.sample(truth, 0.2, 0.1, rng)
        res = pf.step(0.2, 0.1, float(FIELD(truth[0], truth[1]) + 150.0 * rng.standard_normal()))
        out.append((pf.particles.copy(), pf.log_weights.copy(), res["resampled"]))
    return out


def test_zero_roughening_is_never_applied(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("roughen called with K = 0")

    monkeypatch.setattr(pf_module, "roughen", boom)
    out = _run(_filter(0.0))
    assert any(r for *_, r in out), "the filter never resampled"


def test_zero_roughening_is_the_paper_filter_bit_for_bit():
    """K = 0: resampling is the resampling indexes and nothing else (no draw is taken from the
    filter's generator), so every later step is the paper's filter's."""
    pf = _filter(0.0)
    pf.step(0.2, 0.1, 25600.0)
    before = pf.particles.copy()
    rng = copy.deepcopy(pf.rng)
    w = pf.weights
    pf.resample()
    np.testing.assert_array_equal(pf.particles, before[resample(w, rng, "systematic")])
    assert pf.rng.bit_generator.state == rng.bit_generator.state
    for (pa, la, ra), (pb, lb, rb) in zip(_run(_filter(0.0)), _run(_filter()), strict=True):
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(la, lb)
        assert ra == rb


def test_roughening_draws_from_the_filter_generator(monkeypatch):
    pf = _filter(0.1)
    seen = []
    real = pf_module.roughen

    def spy(particles, k, rng):
        seen.append((k, rng))
        return real(particles, k, rng)

    monkeypatch.setattr(pf_module, "roughen", spy)
    out = _run(pf)
    n_resampled = sum(r for *_, r in out)
    assert n_resampled > 0 and len(seen) == n_resampled
    assert all(k == 0.1 and rng is pf.rng for k, rng in seen)


def test_roughened_filter_same_seed_same_numbers_and_no_copies():
    a, b = _run(_filter(0.1)), _run(_filter(0.1))
    for (pa, la, _), (pb, lb, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(la, lb)
    c = _run(_filter(0.1, seed=5))
    assert not np.array_equal(a[-1][0], c[-1][0])
    plain = _run(_filter(0.0))
    i = next(j for j, (*_, r) in enumerate(plain) if r)  # the first resampling
    assert np.unique(plain[i][0], axis=0).shape[0] < 200   # copies
    assert np.unique(a[i][0], axis=0).shape[0] == 200      # jittered apart
    assert a[i][2]


@pytest.mark.parametrize("bad", [-0.1, "0.1", float("nan")])
def test_bad_roughening(bad):
    with pytest.raises((ValueError, TypeError), match="roughening"):
        ParticleFilter(FIELD, n_particles=10, rng=np.random.default_rng(0), roughening=bad)


def test_run_episode_passes_roughening_to_the_filter():
    kw = dict(w_h=0.0, seed=2, planner="straight", n_particles=80, max_steps=30,
              start=(2.0, 1.5, 0.6), goal=(4.5, 2.25))  # over the peak: it resamples
    paper = run_episode(FIELD, **kw)
    assert run_episode(FIELD, roughening=0.0, **kw).equals(paper)
    rough = run_episode(FIELD, roughening=0.2, **kw)
    assert rough.attrs["roughening"] == 0.2 and paper.attrs["roughening"] == 0.0
    first = int(np.argmax(paper.resampled.to_numpy()))
    assert paper.resampled.any()
    # identical up to the first resampling, different after it
    np.testing.assert_array_equal(rough.x_est[:first + 1], paper.x_est[:first + 1])
    assert not np.array_equal(rough.x_est[first + 1:], paper.x_est[first + 1:])
