"""The emulated lab robot: platform field, magnetometers, drives (magnav.lab.emulator)."""

import numpy as np
import pytest

from magnav.io.datasets import lab_map
from magnav.lab.emulator import OwnshipModel, drive_path, fit_path_to_extent, sensor_readings


@pytest.fixture(scope="module")
def field():
    return lab_map(0)


# ---------------------------------------------------------------- sensors and TL
def test_figure8_fits_lab_and_rescaling_is_reported():
    from magnav.io.datasets import lab_path

    wp, note = fit_path_to_extent(lab_path("figure8_path"))
    assert "unchanged" in note
    big = lab_path("figure8_path") * 3.0 + 1.0
    wp2, note2 = fit_path_to_extent(big)
    assert "scaled" in note2
    assert wp2[:, 0].min() >= -2.9 and wp2[:, 0].max() <= 2.9
    assert wp2[:, 1].min() >= -1.65 and wp2[:, 1].max() <= 1.65
    d = drive_path(wp, laps=1)
    assert tuple(d.columns) == ("t", "x", "y", "theta", "v_cmd", "omega_cmd")
    assert np.all(np.abs(d.theta) <= np.pi) and np.all(d.v_cmd >= 0)


def test_heading_effect_size_matches_surveys(field):
    rng = np.random.default_rng(0)
    h = np.deg2rad([0.0, 90.0, 180.0, 270.0])
    s = sensor_readings(field, np.zeros(4), np.zeros(4), h, np.zeros(4), rng,
                        OwnshipModel(scalar_noise=0.0, vector_noise=0.0, tilt_std_deg=0.0))
    i = s.interference.to_numpy()
    assert 500 < i[0] - i[2] < 1100  # the surveys: about 800 nT between 0 and 180 deg
    np.testing.assert_allclose(np.linalg.norm(s[["bx", "by", "bz"]], axis=1), s.be_ref)
