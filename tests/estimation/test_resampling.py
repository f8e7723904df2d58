"""Resampling: counts, the schemes' bounds, reproducibility, round-off robustness."""

import numpy as np
import pytest
from filterpy.monte_carlo import resampling as fp
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from magnav.estimation.resampling import METHODS, resample, residual_resample, safe_normalize

weights_st = arrays(np.float64, st.integers(1, 300),
                    elements=st.floats(0.0, 1.0, allow_nan=False)).filter(lambda w: w.sum() > 1e-6)


@settings(max_examples=60, deadline=None)
@given(w=weights_st, seed=st.integers(0, 2**32 - 1), method=st.sampled_from(sorted(METHODS)))
def test_counts_sum_to_n_and_respect_bounds(w, seed, method):
    n = w.size
    idx = resample(w, np.random.default_rng(seed), method)
    assert idx.shape == (n,)
    assert idx.min() >= 0 and idx.max() < n
    counts = np.bincount(idx, minlength=n)
    assert counts.sum() == n
    nw = n * safe_normalize(w)
    assert np.all(counts[nw == 0] == 0), "a zero-weight particle was drawn"
    if method == "systematic":
        assert np.all(np.abs(counts - nw) < 1 + 1e-9)
    elif method == "stratified":
        assert np.all(np.abs(counts - nw) < 2 + 1e-9)
    elif method == "residual":
        assert np.all(counts >= np.floor(nw + 1e-9) - 1e-9)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_reproducible_from_seed_and_leaves_global_state(method):
    w = np.random.default_rng(0).random(100)
    np.random.seed(123)  # noqa: NPY002 (filterpy uses the global state)
    before = np.random.get_state()[1].copy()  # noqa: NPY002 (filterpy uses the global state)
    a = resample(w, np.random.default_rng(7), method)
    b = resample(w, np.random.default_rng(7), method)
    c = resample(w, np.random.default_rng(8), method)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002 (filterpy uses the global state)


def test_safe_normalize_lifts_a_cumulative_sum_that_ends_below_one():
    """Weights whose normalised cumulative sum rounds to 1 - 1 ulp get their last weight
    nudged so that the cumulative sum reaches 1 (else filterpy indexes past the end)."""
    found = None
    rng = np.random.default_rng(0)
    for _ in range(2000):
        w = rng.random(250)
        w /= w.sum()
        if np.cumsum(w)[-1] < 1.0:
            found = w
            break
    assert found is not None, "no weight vector with a short cumulative sum was found"
    fixed = safe_normalize(found)
    assert np.cumsum(fixed)[-1] >= 1.0
    assert np.abs(fixed - found).max() < 1e-14  # a few ulps on one weight, nothing else


@pytest.mark.parametrize("method", sorted(METHODS))
def test_weights_summing_slightly_below_one(method):
    n = 1000
    w = np.full(n, (1 - 1e-12) / n)
    w[-1] = 0.0  # the last particle empty: the deficit must land on a drawable particle
    for seed in range(20):
        idx = resample(w, np.random.default_rng(seed), method)
        assert idx.size == n and idx.max() < n - 1


def test_filterpy_crashes_where_we_do_not():
    """The pitfall is real: filterpy's systematic scheme indexes past the end."""
    w = np.full(10, 0.1 * (1 - 1e-2))  # cumulative sum ends at 0.99
    np.random.seed(0)  # noqa: NPY002 (filterpy uses the global state)
    positions_hit_end = False
    for _ in range(200):
        try:
            fp.systematic_resample(w)
        except IndexError:
            positions_hit_end = True
            break
    assert positions_hit_end
    assert resample(w, np.random.default_rng(0)).size == 10


def test_residual_expected_counts():
    """Residual resampling is unbiased: mean counts over many draws equal N w."""
    w = np.array([0.05, 0.3, 0.15, 0.5])
    rng = np.random.default_rng(0)
    counts = np.mean([np.bincount(residual_resample(w, rng), minlength=4) for _ in range(4000)],
                     axis=0)
    np.testing.assert_allclose(counts, 4 * w, atol=0.03)


def test_filterpy_residual_is_biased():
    """Why filterpy's residual_resample is not offered: its residual ignores the factor N."""
    w = np.array([0.05, 0.3, 0.15, 0.5])
    np.random.seed(1)  # noqa: NPY002 (filterpy uses the global state)
    counts = np.mean([np.bincount(fp.residual_resample(w), minlength=4) for _ in range(4000)],
                     axis=0)
    assert np.abs(counts - 4 * w).max() > 0.1


def test_bad_weights():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="NaN"):
        resample([0.5, np.nan], rng)
    with pytest.raises(ValueError, match="non-negative"):
        resample([0.5, -0.1], rng)
    with pytest.raises(ValueError, match="zero"):
        resample([0.0, 0.0], rng)
    with pytest.raises(ValueError, match="unknown"):
        resample([0.5, 0.5], rng, "bogus")
    with pytest.raises(TypeError, match="Generator"):
        resample([0.5, 0.5], np.random.RandomState(0))
