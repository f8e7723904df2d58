"""The numpy predictive sums of the Boers entropy (magnav.estimation.predictive) against the
exact N^2 sum: the exact product form, the truncated window and its bound, the methods."""

import contextlib
import math
import warnings

import numpy as np
import pytest

from magnav.estimation import predictive as kernels
from magnav.estimation.entropy import boers_entropy_log
from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.estimation.particle_filter import ParticleFilter
from magnav.maps.synthetic import gaussian_peak_map

MOTION = MotionModel()
KW = {"motion": MOTION, "v": 0.2, "omega": math.radians(15.0)}
TRUNC_TOL = 1e-6  # nats, at the default cutoff of 7 sigma (and at 6 sigma)
OLD_METHODS = {"dense": "exact", "sweep": "truncated", "kdtree": "truncated"}


@contextlib.contextmanager
def no_deprecation():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        yield


def cloud(n, theta0=0.0, seed=0, spread=(0.1, 0.1, 0.0873), uneven=True):
    rng = np.random.default_rng(seed)
    x_old = np.array([2.0, 2.0, theta0]) + rng.standard_normal((n, 3)) * spread
    x_old[:, 2] = np.pi - np.mod(np.pi - x_old[:, 2], 2 * np.pi)
    x_new = MOTION.sample(x_old, KW["v"], KW["omega"], rng)
    lw = 0.7 * rng.standard_normal(n) if uneven else np.zeros(n)
    lw -= np.log(np.exp(lw).sum())
    ll = -0.5 * (3.0 * rng.standard_normal(n)) ** 2
    return x_new, x_old, lw, ll


def exact(x_new, x_old, lw, ll):
    lt = MOTION.log_transition(x_new, x_old, KW["v"], KW["omega"])
    return float(boers_entropy_log(lw, lt, ll))


@pytest.mark.parametrize("n", [250, 1000])
@pytest.mark.parametrize("theta0", [0.0, math.pi])
@pytest.mark.parametrize("with_ll", [False, True])
def test_kernels_match_exact_sum(n, theta0, with_ll):
    x_new, x_old, lw, ll = cloud(n, theta0)
    ll = ll if with_ll else None
    h = exact(x_new, x_old, lw, ll)
    assert kernels.boers_entropy_dense(x_new, x_old, lw, ll, **KW) == pytest.approx(h, abs=1e-10)
    assert kernels.boers_entropy_exact(x_new, x_old, lw, ll, **KW) == pytest.approx(h, abs=1e-12)
    assert kernels.boers_entropy_by_method(x_new, x_old, lw, ll, method="exact", **KW) == \
        pytest.approx(h, abs=1e-12)
    assert kernels.boers_entropy_by_method(x_new, x_old, lw, ll, method="auto", **KW) == \
        pytest.approx(h, abs=1e-9 if n <= 500 else TRUNC_TOL)
    for r in (6.0, 7.0):
        ht, bound, info = kernels.boers_entropy_truncated(x_new, x_old, lw, ll, **KW,
                                                          cutoff_sigma=r, return_bound=True)
        err = ht - h
        # truncation only removes mass: H_trunc >= H_exact, by at most the stated bound
        assert -1e-10 <= err <= bound + 1e-10, (r, err, bound)
        assert abs(err) <= TRUNC_TOL
        assert info["pairs"] > 0


def test_truncated_window_pairs_across_the_heading_seam():
    # a cloud straddling +-pi: the window must pair particles across the seam
    x_new, x_old, lw, ll = cloud(400, math.pi, spread=(0.02, 0.02, math.radians(0.5)))
    h = exact(x_new, x_old, lw, ll)
    ht, bound, info = kernels.boers_entropy_truncated(x_new, x_old, lw, ll, **KW,
                                                      return_bound=True)
    assert abs(ht - h) <= max(bound, 1e-10) + 1e-10
    assert info["exact_rows"] < 40


def test_isolated_particle_and_zero_weights():
    x_new, x_old, lw, ll = cloud(300, 0.0)
    x_new[7] += [0.5, 0.0, 0.0]  # 50 sigma from every predecessor: no neighbour
    lw[:20] = -np.inf  # zero-weight predecessors
    lw -= np.log(np.exp(lw).sum())
    h = exact(x_new, x_old, lw, ll)
    assert np.isfinite(h)
    for meth in kernels.ENTROPY_METHODS:
        hm = kernels.boers_entropy_by_method(x_new, x_old, lw, ll, method=meth, **KW)
        assert np.isfinite(hm) and hm == pytest.approx(h, abs=TRUNC_TOL), meth


@pytest.mark.parametrize(("old", "new"), OLD_METHODS.items())
def test_old_method_names_warn_and_are_the_same_computation(old, new):
    x_new, x_old, lw, ll = cloud(300, 0.0)
    with pytest.warns(DeprecationWarning, match=f"'{old}' is deprecated; use '{new}'"):
        got = kernels.log_predictive(x_new, x_old, lw, method=old, **KW)
    np.testing.assert_array_equal(got, kernels.log_predictive(x_new, x_old, lw, method=new, **KW))
    with pytest.warns(DeprecationWarning):
        assert kernels.check_entropy_method(old) == new


def test_log_predictive_rows_never_minus_inf():
    x_new, x_old, lw, _ = cloud(200, 0.0)
    x_new[3] += [3.0, 0.0, 0.0]  # 300 sigma away: exp underflows in every term
    ref = kernels.log_predictive_exact(x_new, x_old, lw, **KW)
    np.testing.assert_allclose(kernels.log_predictive_dense(x_new, x_old, lw, **KW), ref,
                               rtol=0, atol=1e-9)
    lp, delta, info = kernels.log_predictive_truncated(x_new, x_old, lw, **KW)
    assert np.all(np.isfinite(lp)) and lp[3] == pytest.approx(ref[3], rel=1e-12)
    assert np.all(delta >= 0) and delta[3] == 0.0 and info["exact_rows"] >= 1
    assert np.all(lp <= ref + 1e-12) and np.all(ref - lp <= delta + 1e-12)


def test_headings_round_the_circle_are_summed_exactly():
    """No arc shorter than pi holds the headings: the product form does not apply, the dense
    and truncated kernels fall back to the exact sum (every bound 0)."""
    x_new, x_old, lw, _ = cloud(150, 0.0, spread=(0.1, 0.1, 3.0))
    ref = kernels.log_predictive_exact(x_new, x_old, lw, **KW)
    np.testing.assert_array_equal(kernels.log_predictive_dense(x_new, x_old, lw, **KW), ref)
    lp, delta, info = kernels.log_predictive_truncated(x_new, x_old, lw, **KW)
    np.testing.assert_array_equal(lp, ref)
    assert np.all(delta == 0) and info["axis"] == "none"


def test_auto_is_dense_up_to_dense_max_n_and_truncated_above():
    x_new, x_old, lw, _ = cloud(300, 0.0)
    dense = kernels.log_predictive_dense(x_new, x_old, lw, **KW)
    trunc = kernels.log_predictive_truncated(x_new, x_old, lw, **KW)[0]
    np.testing.assert_array_equal(kernels.log_predictive(x_new, x_old, lw, **KW), dense)
    np.testing.assert_array_equal(
        kernels.log_predictive(x_new, x_old, lw, dense_max_n=299, **KW), trunc)


def test_bad_method_and_cutoff():
    x_new, x_old, lw, ll = cloud(20)
    with pytest.raises(ValueError, match="method"):
        kernels.boers_entropy_by_method(x_new, x_old, lw, ll, method="fft", **KW)
    with pytest.raises(ValueError, match="cutoff"):
        kernels.boers_entropy_truncated(x_new, x_old, lw, ll, cutoff_sigma=0.0, **KW)


@pytest.mark.parametrize("method", ["truncated", "auto", "dense", "sweep", "kdtree"])
def test_filter_entropy_method(method):
    field = gaussian_peak_map()
    out = []
    for m in ("exact", method):
        with pytest.warns(DeprecationWarning) if m in OLD_METHODS else no_deprecation():
            pf = ParticleFilter(field, rng=np.random.default_rng(4), entropy_method=m,
                                measurement=MeasurementModel())
        assert pf.entropy_method == OLD_METHODS.get(m, m)
        pf.initialize_gaussian((2.0, 1.5, 0.3), (0.1, 0.1, 0.1))
        hs = []
        for z in (25300.0, 25400.0, 25350.0):
            pf.predict(0.2, 0.1)
            hs.append(pf.update(z))
            pf.resample_if_needed()
        pf.predict(0.2, 0.1)
        hs.append(pf.no_measurement_entropy())
        out.append(hs)
    np.testing.assert_allclose(out[1], out[0], rtol=0, atol=TRUNC_TOL)
    with pytest.raises(ValueError, match="entropy_method"):
        ParticleFilter(field, rng=np.random.default_rng(0), entropy_method="bogus")

