"""Emulated lab experiment and heading-compensated lab map."""

import warnings

import numpy as np
import pandas as pd
import pytest

from magnav.datasets import LAB_HEADINGS_DEG, lab_map, lab_survey
from magnav.lab import (
    LAB_START,
    OwnshipModel,
    calibrate_tl,
    drive_path,
    emulate_calibration_run,
    fit_heading_model,
    fit_path_to_extent,
    heading_features,
    iqr_outlier_table,
    iqr_outliers,
    run_lab_episode,
    run_lab_experiment,
    sensor_readings,
    wh_label,
)
from magnav.logs import REQUIRED_COLUMNS, load_log
from magnav.tolles_lawson import TLConditioningWarning

SMALL = {"n_particles": 60, "n_hypotheses": 8}


@pytest.fixture(scope="module")
def field():
    return lab_map(0)


@pytest.fixture(scope="module")
def calibration(field):
    cal = emulate_calibration_run(field, seed=1, laps=2)
    return cal, calibrate_tl(cal, field)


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
    fit = fit_heading_model()
    print(f"\nheading model: coef {fit.coef}; residual std {fit.residual_std:.1f} nT vs raw "
          f"heading-to-heading spread {fit.raw_spread_std:.1f} nT")
    assert fit.map.shape == (15, 25)
    assert fit.residual_std < 0.5 * fit.raw_spread_std
    assert 200 < fit.raw_spread_std < 600
    amp1 = np.hypot(fit.coef["c1"], fit.coef["c2"])
    assert 300 < amp1 < 700  # hundreds of nT, the robot's own field
    nominal = fit_heading_model(heading="nominal")
    assert nominal.residual_std < 0.5 * nominal.raw_spread_std
    with pytest.raises(ValueError, match="heading"):
        fit_heading_model(heading="other")


# ---------------------------------------------------------------- sensors and TL
def test_figure8_fits_lab_and_rescaling_is_reported():
    from magnav.datasets import lab_path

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


def test_tl_calibration_reaches_injected_noise(field, calibration):
    cal, tl = calibration
    noise = OwnshipModel().scalar_noise
    vel = cal.v_cmd.to_numpy()
    comp = tl.transform(cal.bx, cal.by, cal.bz, cal.bt, velocity=vel, detrend=None)
    resid = comp - cal.be_ref.to_numpy()
    raw = np.std(cal.bt - cal.be_ref)
    print(f"\nemulated lab TL: raw {raw:.1f} nT -> residual {np.std(resid):.2f} nT (noise "
          f"{noise} nT), cond {tl.cond_:.3g}")
    assert raw > 20 * noise
    assert np.std(resid) < 1.2 * noise
    assert abs(np.mean(resid)) < 1.0
    assert tl.summary_["mode"] == "reference"
    assert tl.cond_ < 1e8
    assert cal.attrs["emulated"] is True


def test_full_planar_model_is_worse_conditioned_but_compensates(field, calibration):
    cal, reduced = calibration
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TLConditioningWarning)
        tl = calibrate_tl(cal, field, terms=("permanent", "induced", "eddy", "bias",
                                             "velocity"))
    print(f"\nfull 20-term set: cond {tl.cond_:.3g} vs reduced {reduced.cond_:.3g}")
    assert tl.cond_ > 10 * reduced.cond_
    comp = tl.transform(cal.bx, cal.by, cal.bz, cal.bt, velocity=cal.v_cmd, detrend=None)
    assert np.std(comp - cal.be_ref) < 1.3 * OwnshipModel().scalar_noise


# ---------------------------------------------------------------- closed loop
def test_episode_reproducible_and_schema(field, calibration):
    _, tl = calibration
    a = run_lab_episode(field, tl, w_h=1.0, seed=3, max_steps=25, **SMALL)
    b = run_lab_episode(field, tl, w_h=1.0, seed=3, max_steps=25, **SMALL)
    pd.testing.assert_frame_equal(a, b)
    c = run_lab_episode(field, tl, w_h=1.0, seed=4, max_steps=25, **SMALL)
    assert not np.allclose(a.x, c.x)
    assert tuple(a.columns[:len(REQUIRED_COLUMNS)]) == REQUIRED_COLUMNS
    assert a.attrs["emulated"] is True and a.attrs["start"] == list(LAB_START)
    assert a.theta.iloc[0] == pytest.approx(np.pi / 2, abs=0.1)  # facing +y at the start
    # the filter input is the compensated reading: close to the map at the true pose
    assert np.std(a.bt_comp - a.be_ref) < 20.0
    assert abs(np.mean(a.bt - a.be_ref)) > 100.0  # the uncompensated offset
    with pytest.raises(TypeError, match="unknown parameter"):
        run_lab_episode(field, tl, w_h=0.0, seed=0, max_steps=2, bogus=1)


def test_experiment_writes_logs_that_load(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        exp = run_lab_experiment(tmp_path, w_h_values=(0.0, 0.5), seed=0, laps=1,
                                 max_steps=15, **SMALL)
    assert set(exp.files) == {"calibration", "wh0", "wh0p5"}
    assert wh_label(5.0) == "5" and wh_label(0.5) == "0p5"
    for name, path in exp.files.items():
        assert "emulated" in path.name
        log = load_log(path)
        assert log.attrs["emulated"] is True
        if name != "calibration":
            w = 0.0 if name == "wh0" else 0.5
            ref = load_log(exp.runs[w])
            pd.testing.assert_frame_equal(log, ref, check_exact=False, rtol=1e-8,
                                          check_dtype=False)
            assert {"entropy", "det_cov", "resampled", "eer"} <= set(log.columns)
    assert exp.tl_summary["residual_std_nT"] < 1.2 * exp.tl_summary["injected_noise_nT"]


def test_episode_records_printed_entropy(field, calibration):
    _, tl = calibration
    df = run_lab_episode(field, tl, w_h=0.0, seed=2, max_steps=30, **SMALL)
    i = list(df.columns).index("entropy")
    assert df.columns[i + 1] == "entropy_printed"
    assert np.all(df.entropy_printed > df.entropy)
    assert {"entropy_printed"} <= set(load_log(df).attrs["units"])
    # resampling at step k-1 resets the weights: the printed value drops at step k
    res = df.resampled.to_numpy() > 0
    jump = np.diff(df.entropy_printed.to_numpy())
    assert np.median(jump[res[:-1]]) < 0 < np.median(jump[~res[:-1]])


def test_iqr_outliers_timing_and_table():
    e = np.array([1.0, 2.0, 3.0, 2.0, 30.0, 2.0, 1.0, 3.0, 2.0, -30.0, 2.0, np.inf, np.nan])
    res = np.zeros(e.size, dtype=int)
    res[[4, 8]] = 1  # resampled at the end of steps 4 and 8
    df = pd.DataFrame({"entropy": np.ones(e.size), "entropy_printed": e, "resampled": res})
    m = iqr_outliers(df, "entropy_printed")
    assert np.flatnonzero(m.outlier).tolist() == [4, 9, 11]
    assert np.flatnonzero(m.high).tolist() == [4, 11]
    assert np.flatnonzero(m.at_resampling).tolist() == [4, 8]
    assert np.flatnonzero(m.after_resampling).tolist() == [5, 9]
    assert np.isnan(m.filtered[[4, 9, 11, 12]]).all() and not m.outlier[12]
    assert m.attrs["fences"] == pytest.approx((0.0, 4.0))
    table, marks = iqr_outlier_table({0.0: df, 5.0: df.drop(columns="entropy_printed")})
    assert table.estimator.tolist() == ["corrected", "corrected", "printed"]
    assert set(marks) == {("corrected", 0.0), ("corrected", 5.0), ("printed", 0.0)}
    row = table[table.estimator == "printed"].iloc[0]
    assert (row.n_points, row.n_outliers, row.n_outliers_at_resampling,
            row.n_outliers_after_resampling, row.n_outliers_elsewhere,
            row.n_resampled) == (12, 3, 1, 1, 1, 2)
    assert table[table.estimator == "corrected"].n_outliers.tolist() == [0, 0]
