"""The planar heading model of the UF lab surveys (magnav.calibration.heading)."""

import numpy as np
import pandas as pd
import pytest

from magnav.calibration.heading import fit_heading_model, heading_features
from magnav.calibration.heading import fit_heading_model as lab_fit_heading_model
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


def test_lab_wrapper_and_data_fit_are_the_same_fit():
    """magnav.lab.experiment.fit_heading_model() (kept for old callers) is the fit of the four surveys."""
    a, b = lab_fit_heading_model(), fit_heading_model(lab_surveys())
    np.testing.assert_array_equal(a.map.values, b.map.values)
    assert a.coef == b.coef
    with pytest.raises(TypeError, match="lab_surveys"):
        fit_heading_model(None)
