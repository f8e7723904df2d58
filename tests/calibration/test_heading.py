"""The planar heading model of the UF lab surveys (magnav.calibration.heading)."""

import numpy as np
import pandas as pd
import pytest

from magnav.calibration.heading import HeadingFit, fit_heading_model, heading_features
from magnav.io.datasets import LAB_HEADINGS_DEG, lab_heading_fit, lab_survey, lab_surveys


# ---------------------------------------------------------------- heading model
def test_heading_model_recovers_known_coefficients():
    rng = np.random.default_rng(0)
    base = lab_survey(0)
    be = 40000.0 + 2000.0 * rng.standard_normal(len(base))
    c_true = np.array([350.0, -220.0, -90.0, 40.0])
    c0_true = 55.0
    surveys = {}
    for hdeg in LAB_HEADINGS_DEG:
        h = np.deg2rad(hdeg) + np.deg2rad(8.0) * rng.standard_normal(len(base))
        b = be + c0_true + heading_features(h) @ c_true + 2.0 * rng.standard_normal(len(base))
        surveys[hdeg] = pd.DataFrame({"x": base.x, "y": base.y, "theta": h, "scalar_mag": b})
    fit = fit_heading_model(surveys)
    got = np.array([fit.coef[f"c{i}"] for i in range(1, 5)])
    np.testing.assert_allclose(got, c_true, atol=2.0)
    # B_e is recovered up to the constant that c0 cannot be separated from
    diff = fit.map(base.x.to_numpy(), base.y.to_numpy()) - be
    assert np.std(diff) < 2.0
    # with the zero-mean constraint, c0 + B_e reproduce the data's level
    assert fit.coef["c0"] + np.mean(diff) == pytest.approx(c0_true, abs=1.0)
    assert fit.residual_std < 2.5 and fit.raw_spread_std > 200


def test_real_heading_surveys_residual_below_raw_spread():
    fit = lab_heading_fit()
    print(f"\nheading model: coef {fit.coef}; residual std {fit.residual_std:.1f} nT vs raw "
          f"heading-to-heading spread {fit.raw_spread_std:.1f} nT")
    assert fit.map.shape == (15, 25)
    assert fit.residual_std < 0.5 * fit.raw_spread_std
    assert 200 < fit.raw_spread_std < 600
    amp1 = np.hypot(fit.coef["c1"], fit.coef["c2"])
    assert 300 < amp1 < 700  # hundreds of nT, the robot's own field
    nominal = lab_heading_fit(heading="nominal")
    assert nominal.residual_std < 0.5 * nominal.raw_spread_std
    with pytest.raises(ValueError, match="heading"):
        fit_heading_model(lab_surveys(), heading="other")


def test_heading_features_by_hand():
    f = heading_features([0.0, np.pi / 2, np.pi / 4])
    np.testing.assert_allclose(f, [[1, 0, 1, 0], [0, 1, -1, 0],
                                   [np.sqrt(0.5), np.sqrt(0.5), 0, 1]], atol=1e-15)
    assert heading_features(0.3).shape == (1, 4)


def test_fit_needs_the_surveys():
    """The old magnav.lab.fit_heading_model() defaulted to the lab surveys; the model itself
    takes them explicitly (magnav.io.datasets.lab_heading_fit is the lab's fit)."""
    with pytest.raises(TypeError, match="lab_surveys"):
        fit_heading_model(None)
    assert isinstance(lab_heading_fit(), HeadingFit)
