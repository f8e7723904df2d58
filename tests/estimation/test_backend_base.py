"""The seam's interface (magnav.estimation.backend_base): it is the numpy reference."""

import numpy as np

from magnav.estimation.backend import NumpyBackend, get_backend
from magnav.estimation.backend_base import Backend
from magnav.estimation.estimate import weighted_estimate
from magnav.estimation.resampling import effective_sample_size


def test_the_numpy_backend_is_the_interface():
    assert NumpyBackend is Backend and type(get_backend("numpy")) is Backend


def test_its_methods_are_the_references():
    rng = np.random.default_rng(0)
    p = rng.standard_normal((50, 3))
    lw = rng.standard_normal(50)
    lw -= np.log(np.exp(lw).sum())
    b = Backend()
    assert b.ess(lw) == effective_sample_size(np.exp(lw))
    mean, cov = b.estimate(p, lw)
    ref = weighted_estimate(p, np.exp(lw))
    np.testing.assert_array_equal(mean, ref.mean)
    np.testing.assert_array_equal(cov, ref.cov)
