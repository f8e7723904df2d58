"""Emulated lab experiment and heading-compensated lab map."""

import warnings

import numpy as np
import pandas as pd
import pytest

from magnav.datasets import LAB_HEADINGS_DEG, lab_map, lab_survey
from magnav.lab import (
    LAB_GOAL,
    LAB_PLANNER_DEFAULTS,
    LAB_START,
    PAPER_W_D,
    RUN_TABLE_COLUMNS,
    OwnshipModel,
    calibrate_tl,
    drive_path,
    emulate_calibration_run,
    fit_heading_model,
    fit_path_to_extent,
    heading_features,
    iqr_outlier_table,
    iqr_outliers,
    outlier_text,
    run_lab_episode,
    run_lab_experiment,
    run_lab_runs,
    run_summary,
    run_table,
    run_table_text,
    sensor_readings,
    w_d_text,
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


# ---------------------------------------------------------------- w_d labels and run table
def test_w_d_text_says_where_the_weight_comes_from():
    assert PAPER_W_D == pytest.approx(1 / 500)
    assert LAB_PLANNER_DEFAULTS["w_d"] == 0.1
    assert w_d_text(0.1) == "w_d = 0.1/mm (inferred; paper 1/500)"
    assert w_d_text(1 / 500) == "w_d = 1/500 per mm (paper)"
    assert w_d_text(0.05, tex=True) == "$w_d$ = 0.05/mm (paper 1/500)"
    assert w_d_text(float("nan")) == "w_d not logged"


def _fake_run(xy, *, w_h, termination, reached, est_off=0.0, det=1e-6):
    xy = np.asarray(xy, dtype=float)
    df = pd.DataFrame({"x": xy[:, 0], "y": xy[:, 1], "x_est": xy[:, 0] + est_off,
                       "y_est": xy[:, 1], "det_cov": np.full(len(xy), det)})
    df.attrs.update({"w_h": w_h, "w_d": 0.1, "goal": list(LAB_GOAL), "goal_tolerance": 0.15,
                     "termination": termination, "reached_goal": reached,
                     "start": list(LAB_START)})
    return df


def test_run_table_rows_and_text():
    gx, gy = LAB_GOAL
    arrived = _fake_run([[0.0, 0.0], [gx - 0.1, gy]], w_h=0.0, termination="goal",
                        reached=True, est_off=0.03, det=1e-6)
    lost = _fake_run([[0.0, 0.0], [gx - 3.0, gy - 4.0]], w_h=0.5, termination="left_map",
                     reached=False, det=1e-4)
    empty = _fake_run(np.zeros((0, 2)), w_h=1.0, termination="left_map", reached=False)
    row = run_summary(arrived)
    assert row["w_d"] == 0.1 and row["w_d_source"] == "inferred" and row["steps"] == 2
    assert row["final_dist_goal_m"] == pytest.approx(0.1)
    assert row["rmse_m"] == pytest.approx(0.03) and row["mean_log10_det_cov"] == pytest.approx(-6)
    assert row["reached_goal"] is True
    del arrived.attrs["reached_goal"]  # falls back to distance < goal_tolerance
    assert run_summary(arrived)["reached_goal"] is True
    e = run_summary(empty)
    assert e["steps"] == 0 and np.isnan(e["rmse_m"])
    assert e["final_dist_goal_m"] == pytest.approx(np.hypot(gx - LAB_START[0], gy - LAB_START[1]))

    table = run_table({(PAPER_W_D, 0.5): lost, (0.1, 0.0): arrived, (0.1, 0.5): lost,
                       (PAPER_W_D, 1.0): empty})
    assert tuple(table.columns) == RUN_TABLE_COLUMNS
    assert list(zip(table.w_d, table.w_h, strict=True)) == [(0.1, 0.0), (0.1, 0.5),
                                                            (PAPER_W_D, 0.5), (PAPER_W_D, 1.0)]
    assert table.w_d_source.tolist() == ["inferred", "inferred", "paper", "paper"]
    assert table.termination.tolist() == ["goal", "left_map", "left_map", "left_map"]
    assert table.final_dist_goal_m[1] == pytest.approx(5.0)
    text = run_table_text(table).splitlines()
    assert len(text) == 2
    assert text[0].startswith("w_d = 0.1/mm (inferred; paper 1/500): w_h = 0 goal after 2 steps")
    assert "Of the 1 runs with w_h > 0, 0 reached the goal and 1 left the map." in text[0]
    assert text[1].startswith("w_d = 1/500 per mm (paper)")
    assert "0 reached the goal and 2 left the map" in text[1]


def test_outlier_text_is_built_from_the_table():
    e = np.array([1.0, 2.0, 3.0, 2.0, 30.0, 2.0, 1.0, 3.0, 2.0, -30.0, 2.0, np.inf, np.nan])
    res = np.zeros(e.size, dtype=int)
    res[[4, 8]] = 1
    df = pd.DataFrame({"entropy": np.ones(e.size), "entropy_printed": e, "resampled": res})
    table, _ = iqr_outlier_table({0.0: df, 5.0: df})
    lines = outlier_text(table).splitlines()
    assert lines[0] == "corrected estimator: 0 outliers in 2 runs."
    assert lines[1].startswith("printed estimator: 6 outliers in 2 runs (4 above the upper "
                               "fence): 2 at resampling steps, 2 after one, 2 elsewhere")


def test_run_lab_runs_reuses_the_calibration():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        exp = run_lab_experiment(None, w_h_values=(0.5,), seed=0, laps=1, max_steps=12,
                                 **SMALL)
        again = run_lab_runs(exp, (0.5,), seed=0, max_steps=12, **SMALL)
        paper = run_lab_runs(exp, (0.5,), seed=0, max_steps=12, w_d=PAPER_W_D, **SMALL)
    pd.testing.assert_frame_equal(again[0.5], exp.runs[0.5])
    assert exp.runs[0.5].attrs["w_d"] == 0.1 and paper[0.5].attrs["w_d"] == PAPER_W_D
    table = run_table({(0.1, 0.5): exp.runs[0.5], (PAPER_W_D, 0.5): paper[0.5]})
    assert table.steps.tolist() == [len(exp.runs[0.5]), len(paper[0.5])]
    assert set(table.termination) <= {"goal", "left_map", "max_steps"}
