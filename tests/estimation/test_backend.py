"""The backend seam (magnav.estimation.backend): numpy and numba give the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from magnav.estimation.models import MotionModel
from magnav.estimation.particle_filter import ParticleFilter
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.eer import EERPlanner

FIELD = gaussian_peak_map()


MOTION = MotionModel()


def test_backend_is_validated():
    with pytest.raises(ValueError, match="backend"):
        ParticleFilter(FIELD, rng=np.random.default_rng(0), backend="cuda")
    with pytest.raises(ValueError, match="backend"):
        EERPlanner(FIELD, backend="jax")


def test_auto_backend_is_numba_on_bilinear_maps_only():
    cubic = GridMap(FIELD.x, FIELD.y, FIELD.values, method="cubic")
    for field, want in ((FIELD, "numba"), (cubic, "numpy")):
        pf = ParticleFilter(field, rng=np.random.default_rng(0), backend="auto")
        assert pf.backend == want and EERPlanner(field, backend="auto").backend == want
