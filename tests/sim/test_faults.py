"""Faults as data and the robust filter: each test names the bug it catches."""

import math

import numpy as np
import pytest

from magnav.estimation.models import MeasurementModel
from magnav.estimation.particle_filter import ParticleFilter
from magnav.estimation.robust import (
    robust_options,
)
from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import ROBUST_DEFAULTS
from magnav.sim.episode import run_episode
from magnav.sim.faults import Bias, Dropout, Kidnap, Outlier, check_faults, reading_fault

FIELD = gaussian_peak_map()
KW = dict(n_particles=100, max_steps=140, w_h=0.0)
K = 60  # fault step


def run(faults=(), robust=False, seed=2):
    extra = dict(ROBUST_DEFAULTS) if robust else {}
    return run_episode(FIELD, seed=seed, faults=list(faults), **KW, **extra)


@pytest.fixture(scope="module")
def clean():
    return run(), run(robust=True)


def test_faults_are_checked():
    with pytest.raises(ValueError, match="Outlier.step"):
        Outlier(0, 1.0)
    with pytest.raises(ValueError, match="Bias.offset"):
        Bias(1, 2, float("nan"))
    with pytest.raises(TypeError, match=r"faults\[1\]"):
        check_faults([Outlier(1, 1.0), "spike"])
    assert math.isnan(reading_fault([Dropout(3, 2)], 4, 1.0))
    assert reading_fault([Dropout(3, 2)], 5, 1.0) == 1.0
    assert reading_fault([Bias(3, 2, 5.0), Outlier(4, 7.0)], 4, 1.0) == 13.0


def test_bias_and_kidnap_change_exactly_their_steps(clean):
    base = clean[0]
    df = run([Bias(K, 10, 500.0)])
    np.testing.assert_array_equal(df.z[:K - 1], base.z[:K - 1])
    # the same sensor noise: the reading at the first biased step is offset by exactly 500 nT
    assert df.z[K - 1] - base.z[K - 1] == pytest.approx(500.0)
    kid = run([Kidnap(K, 0.3, -0.4)])
    np.testing.assert_array_equal(kid.x[:K - 1], base.x[:K - 1])
    assert kid.x[K - 1] - base.x[K - 1] == pytest.approx(0.3)
    assert kid.y[K - 1] - base.y[K - 1] == pytest.approx(-0.4)


def test_one_wild_reading(clean):
    base, base_r = clean
    paper = run([Outlier(K, 20_000.0)])
    assert paper.ess[K - 1] < 2.0  # the silent collapse of the paper's filter
    rob = run([Outlier(K, 20_000.0)], robust=True)
    assert rob.filter_status[K - 1] == "gated" and rob.update_skipped[K - 1]
    assert rob.ess[K - 1] >= 0.1 * KW["n_particles"]
    assert abs(rob.err[K + 19] - base_r.err[K + 19]) < 0.1


def test_mixture_alone_keeps_the_ess():
    # without the gate the uniform term makes a wild reading nearly uninformative
    kw = {**ROBUST_DEFAULTS, "gate_sigma": None, "recovery_alphas": None}
    df = run_episode(FIELD, seed=2, faults=[Outlier(K, 20_000.0)], **KW, **kw)
    assert df.ess[K - 1] >= 0.9 * df.ess[K - 2] or df.resampled[K - 2]
    assert df.filter_status[K - 1] == "ok"


def test_dropout_rides_through():
    with pytest.raises(ValueError, match="finite"):
        run([Dropout(K, 10)])
    df = run([Dropout(K, 10)], robust=True)
    assert len(df) == KW["max_steps"]
    lost = df.iloc[K - 1:K + 9]
    assert (lost.filter_status == "no_reading").all() and lost.update_skipped.all()
    assert lost.z.isna().all()
    assert (df.filter_status.iloc[K + 9:] != "no_reading").all()


def _lost_filter(robust):
    pf = ParticleFilter(FIELD, n_particles=100, rng=np.random.default_rng(0),
                        on_degenerate="skip", robust=robust)
    pf.initialize(np.column_stack([np.full(100, 7.0), np.full(100, 2.0), np.zeros(100)]))
    return pf


def test_all_particles_off_the_map_recover_only_with_recovery():
    z = float(FIELD(3.0, 2.0))
    statuses = {}
    for name, rob in (("paper", None), ("robust", robust_options(ROBUST_DEFAULTS))):
        pf = _lost_filter(rob)
        seen = []
        for _ in range(5):
            pf.predict(0.0, 0.0)
            pf.update(z)
            pf.resample_if_needed()
            seen.append(pf.last_status)
        statuses[name] = seen
        inside = FIELD.contains(pf.particles[:, 0], pf.particles[:, 1])
        assert (inside.mean() > 0.5) == (name == "robust")
    assert statuses["paper"] == ["degenerate"] * 5
    assert "degenerate" in statuses["robust"]


def test_numba_backend_with_the_robust_filter(clean):
    df = run_episode(FIELD, seed=2, faults=[Outlier(K, 20_000.0)], backend="numba", **KW,
                     **ROBUST_DEFAULTS)
    ref = run([Outlier(K, 20_000.0)], robust=True)
    np.testing.assert_allclose(df.x_est, ref.x_est, atol=1e-6)
    assert (df.filter_status == ref.filter_status).all()


def test_measurement_model_default_unchanged():
    assert MeasurementModel().off_map == "reject"


def test_drift_adds_a_ramp_from_its_start():
    from magnav.sim.faults import Drift, check_faults, reading_fault

    d = Drift(start=10, rate=5.0)
    assert reading_fault([d], 9, 100.0) == 100.0
    assert reading_fault([d], 10, 100.0) == 100.0
    assert reading_fault([d], 30, 100.0) == pytest.approx(100.0 + 5.0 * 20 * 0.1)
    assert check_faults(d) == (d,)
    with pytest.raises(ValueError, match="Drift.rate"):
        Drift(start=1, rate=float("inf"))
    with pytest.raises(ValueError, match="Drift.dt"):
        Drift(start=1, rate=1.0, dt=0.0)
