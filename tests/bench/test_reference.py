"""The benchmark's naive reference (Python loops) and the fast cycle agree on the same inputs."""

import numpy as np
import pytest

from bench.reference import fast_cycle, make_state, naive_boers_entropy, naive_cycle, naive_plan
from magnav.estimation.predictive import boers_entropy_by_method as boers_entropy_fast
from magnav.maps.synthetic import gaussian_peak_map

REL = 1e-9  # relative tolerance on entropies and EER (rounding only)


@pytest.fixture(scope="module")
def field():
    return gaussian_peak_map()


@pytest.mark.parametrize("seed", [0, 3])
def test_same_action_and_entropy_small(field, seed):
    kw = {"n_particles": 60, "n_hypotheses": 8, "seed": seed, "w_h": 5.0, "sigma": 20.0,
          "start": (2.5, 1.4, 0.0)}
    fast, slow = make_state(field, naive=False, **kw), make_state(field, naive=True, **kw)
    resampled = 0
    for _ in range(8):
        a, b = fast_cycle(fast), naive_cycle(slow)
        assert a["index"] == b["index"]
        np.testing.assert_allclose(a["eer"], b["eer"], rtol=REL, atol=1e-12)
        assert a["entropy"] == pytest.approx(b["entropy"], rel=REL)
        assert a["z"] == b["z"]
        np.testing.assert_allclose(a["mean"], b["mean"], rtol=0, atol=1e-12)
        assert a["resampled"] == b["resampled"]
        resampled += a["resampled"]
    assert resampled >= 1  # the resampling branch was exercised


def test_paper_size_plan_and_entropy(field):
    fast = make_state(field, naive=False, seed=1)
    slow = make_state(field, naive=True, seed=1)
    pf = fast.pf
    j, eers = naive_plan(slow.planner, slow.pf.particles, slow.pf.weights, slow.goal, slow.w_h,
                         slow.rng_plan)
    res = fast.planner.plan(pf.particles, pf.weights, fast.goal, w_h=fast.w_h,
                                 rng=fast.rng_plan)
    assert res.index == j
    np.testing.assert_allclose(res.eers, eers, rtol=REL, atol=1e-12)
    # N = 250 filter entropy: naive double loop vs the fast kernel
    x_old, lw = pf.particles.copy(), pf.log_weights.copy()
    pf.predict(0.2, 0.1)
    ll = pf.measurement.log_likelihood(25200.0, field, pf.particles[:, 0], pf.particles[:, 1])
    h_fast = boers_entropy_fast(pf.particles, x_old, lw, ll, motion=pf.motion, v=0.2, omega=0.1)
    h_naive = naive_boers_entropy([tuple(p) for p in pf.particles], [tuple(p) for p in x_old],
                                  list(lw), list(ll), pf.motion, 0.2, 0.1)
    assert h_fast == pytest.approx(h_naive, rel=REL)
