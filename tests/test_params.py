"""Every paper value and inferred default has one home and a stated provenance."""

import math

import numpy as np
import pytest

from magnav import params
from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.lab.emulator import OwnshipModel
from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_DEFAULTS
from magnav.planning.eer import EERPlanner


def test_every_constant_has_a_provenance():
    public = [n for n in params.__all__ if n not in ("PROVENANCE",)]
    missing = [n for n in public if n not in params.PROVENANCE]
    assert not missing, f"no provenance for {missing}"
    for name, text in params.PROVENANCE.items():
        assert hasattr(params, name), f"PROVENANCE names an unknown constant {name}"
        assert text.split(":")[0].split(",")[0] in {
            "paper", "inferred", "paper data", "per key", "this module"}, (name, text)


def test_every_episode_default_has_a_provenance():
    assert set(params.EPISODE_PROVENANCE) == set(params.PAPER_DEFAULTS)
    for key, text in params.EPISODE_PROVENANCE.items():
        assert text.startswith(("paper", "inferred", "corrected", "implementation")), key


def test_paper_values_as_stated():
    d = params.PAPER_DEFAULTS
    assert (d["n_particles"], d["n_hypotheses"], d["horizon"]) == (250, 30, 10)
    assert d["alpha"] == 0.9 and d["w_d"] == 1 / 500 and d["v"] == 0.2 and d["dt"] == 0.1
    assert d["sigma"] == 150.0 and d["resample_threshold"] == 0.5
    assert d["motion_std"] == (0.01, 0.01, math.radians(0.15))
    assert d["omegas_deg"] == (-25.0, -15.0, -5.0, 5.0, 15.0, 25.0)


def test_the_modules_read_their_defaults_from_params():
    assert PAPER_DEFAULTS is params.PAPER_DEFAULTS
    assert MotionModel().noise_std == params.PAPER_MOTION_STD
    assert MotionModel().dt == params.PAPER_DT
    assert MeasurementModel().sigma == params.PAPER_SIGMA_NT
    np.testing.assert_allclose(np.rad2deg(EERPlanner(gaussian_peak_map()).omegas),
                               params.PAPER_OMEGAS_DEG, rtol=1e-15)
    m = gaussian_peak_map()
    assert float(m(*params.PAPER_PEAK)) == pytest.approx(
        params.SYNTHETIC_BASE_NT + params.SYNTHETIC_AMPLITUDE_NT, abs=1e-6)
    assert m.extent == (*params.SYNTHETIC_X_RANGE, *params.SYNTHETIC_Y_RANGE)
    assert OwnshipModel().bias == params.OWNSHIP_DEFAULTS["bias"]
    assert OwnshipModel().induced == params.OWNSHIP_DEFAULTS["induced"]
