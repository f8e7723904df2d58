"""The Tolles-Lawson compensator (magnav.calibration.tolles_lawson.TollesLawson): MagNav.jl
reference data, a synthetic ground-robot calibration, bad input."""

import warnings

import numpy as np
import pytest
import scipy.io
import scipy.signal

from magnav.calibration.design import TLConditioningWarning, column_names, design_matrix
from magnav.calibration.tl_fit import fit_details
from magnav.calibration.tolles_lawson import TollesLawson
from magnav.io.datasets import lab_path
from magnav.lab.emulator import drive_path
from tests.helpers import magnavjl_tl, magnavjl_tl_params

# --------------------------------------------------------------------------------------------
# MagNav.jl reference data (test/test_data/test_data_TL.mat and test_data_params.mat)
# --------------------------------------------------------------------------------------------


def test_full_pipeline_compensation_matches_magnav():
    T, p = magnavjl_tl(), magnavjl_tl_params()
    A = design_matrix(T.flux_a_x, T.flux_a_y, T.flux_a_z, bt_scale=p["bt_scale"])
    res = fit_details(A, T.mag_1_uc, ridge=p["ridge"], fs=float(T.fs), band=p["band"], order=4,
                      trim=p["trim"])
    ac = A @ res.coef
    d_c = np.std(T.mag_1_uc - ac - T.mag_1_c)
    d_cd_lin = np.std(T.mag_1_uc - scipy.signal.detrend(ac) - T.mag_1_c_d)
    d_cd_mean = np.std(T.mag_1_uc - (ac - ac.mean()) - T.mag_1_c_d)
    print(f"\nstd vs mag_1_c {d_c:.4f} nT; vs mag_1_c_d: linear detrend {d_cd_lin:.4f} nT, "
          f"mean-only detrend {d_cd_mean:.4f} nT; cond {res.cond:.4g}; "
          f"fit residual {res.residual_std:.4f} nT")
    assert d_c < 0.1
    # MagNav.jl's detrend() removes mean and slope; mag_1_c_d is built with it.
    assert d_cd_lin < 0.1
    # A mean-only detrend does not reproduce mag_1_c_d (about 2 nT): the reference is linear.
    ac_ref = T.A_a @ T.TL_a_1
    np.testing.assert_allclose(T.mag_1_uc - scipy.signal.detrend(ac_ref), T.mag_1_c_d,
                               atol=1e-8)
    assert np.std(T.mag_1_uc - (ac_ref - ac_ref.mean()) - T.mag_1_c_d) > 1.0

    # The estimator object does the same.
    tl = TollesLawson(ridge=p["ridge"], fs=float(T.fs), band=p["band"], trim=p["trim"],
                      bt_scale=p["bt_scale"])
    out = tl.fit_transform(T.flux_a_x, T.flux_a_y, T.flux_a_z, T.mag_1_uc, detrend=None)
    assert np.std(out - T.mag_1_c) < 0.1
    out_lin = tl.transform(T.flux_a_x, T.flux_a_y, T.flux_a_z, T.mag_1_uc, detrend="linear")
    assert np.std(out_lin - T.mag_1_c_d) < 0.1
    out_mean = tl.transform(T.flux_a_x, T.flux_a_y, T.flux_a_z, T.mag_1_uc)
    np.testing.assert_allclose(out_mean, T.mag_1_uc - (ac - ac.mean()), atol=1e-8)
    assert tl.summary_["mode"] == "classic" and tl.summary_["n_used"] == 960
    assert tl.summary_["cond"] == pytest.approx(res.cond)


# --------------------------------------------------------------------------------------------
# Synthetic ground robot on the UF lab's figure-8 calibration path
# --------------------------------------------------------------------------------------------
FS = 10.0
EARTH = np.array([24000.0, -2000.0, 40000.0])  # nT, world frame (x, y, z-down-ish)
NOISE = 1.0                                     # scalar magnetometer noise [nT]
VEC_NOISE = 0.1                                 # vector magnetometer noise [nT]
TRUE_TERMS = ("permanent", "induced", "bias", "velocity")
TRUE_COEF = np.array([400.0, -250.0, 150.0,                     # permanent [nT]
                      120.0, -40.0, 30.0, -80.0, 25.0, 60.0,    # induced [nT]
                      50.0,                                     # bias [nT]
                      300.0])                                   # velocity [nT s/m]


def _drive(speed="varying", laps=3):
    """A drive along the lab's figure-8 waypoints at 10 Hz: x, y, heading, speed."""
    d = drive_path(lab_path("figure8_path"), laps=laps, fs=FS, speed=speed)
    return (d[c].to_numpy() for c in ("x", "y", "theta", "v_cmd"))


def _robot(speed="varying", seed=0, jitter_deg=0.05):
    rng = np.random.default_rng(seed)
    x, y, theta, v = _drive(speed)
    n = theta.size
    roll, pitch = np.deg2rad(jitter_deg) * rng.standard_normal((2, n))
    cz, sz = np.cos(theta), np.sin(theta)
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    # body-to-world R = Rz(theta) Ry(pitch) Rx(roll); body field = R^T E
    R = np.empty((n, 3, 3))
    R[:, 0] = np.stack([cz * cp, cz * sp * sr - sz * cr, cz * sp * cr + sz * sr], axis=1)
    R[:, 1] = np.stack([sz * cp, sz * sp * sr + cz * cr, sz * sp * cr - cz * sr], axis=1)
    R[:, 2] = np.stack([-sp, cp * sr, cp * cr], axis=1)
    b_true = np.einsum("nji,j->ni", R, EARTH)
    b_e = np.linalg.norm(b_true, axis=1)  # uniform field: |B| is the reference B_e
    interf = design_matrix(*b_true.T, terms=TRUE_TERMS, velocity=v) @ TRUE_COEF
    bt = b_e + interf + NOISE * rng.standard_normal(n)
    b_meas = b_true + VEC_NOISE * rng.standard_normal((n, 3))
    return {"b": b_meas, "bt": bt, "be": b_e, "v": v, "interf": interf, "theta": theta,
            "xy": np.stack([x, y], axis=1)}


def test_drive_follows_figure8():
    d = _robot()
    steps = np.hypot(*np.diff(d["xy"], axis=0).T)
    assert np.max(steps) < 0.03  # <= 0.26 m/s at 10 Hz
    assert np.mean(steps) * FS == pytest.approx(0.2, abs=0.03)
    assert np.mean(d["v"] == 0) > 0.01  # the stops are there
    assert np.ptp(d["xy"][:, 0]) > 3.9 and np.ptp(d["xy"][:, 1]) > 1.4
    # heading follows the path tangent where the robot moves
    dxy = np.diff(d["xy"], axis=0)
    moving = np.hypot(*dxy.T) > 0.01
    err = np.angle(np.exp(1j * (np.arctan2(dxy[:, 1], dxy[:, 0]) - d["theta"][1:])))[moving]
    assert np.max(np.abs(err)) < 0.1
    assert np.std(d["interf"]) > 50 * NOISE  # the interference is far above the noise


def test_reference_calibration_reaches_noise_floor():
    d = _robot()
    terms = ("permanent", "induced5", "bias", "velocity")
    tl = TollesLawson(terms, ridge=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", TLConditioningWarning)  # this set stays below 1e8
        tl.fit(*d["b"].T, d["bt"], reference=d["be"], velocity=d["v"])
    comp = tl.transform(*d["b"].T, d["bt"], velocity=d["v"], detrend=None)
    raw = np.std(d["bt"] - d["be"])
    resid = comp - d["be"]
    pred_err = np.std(tl.interference(*d["b"].T, velocity=d["v"]) - d["interf"])
    v_coef = tl.coef_[tl.columns.index("V")]
    print(f"\nreduced set: raw {raw:.1f} nT -> residual std {np.std(resid):.3f} nT "
          f"(mean {np.mean(resid):+.3f}), noise {NOISE} nT; interference error {pred_err:.3f} nT;"
          f" cond {tl.cond_:.3g}; V coef {v_coef:.1f} (true {TRUE_COEF[-1]})")
    assert raw > 100
    assert np.std(resid) < 1.5 * NOISE
    assert abs(np.mean(resid)) < 0.5
    assert pred_err < 0.5 * NOISE
    assert v_coef == pytest.approx(TRUE_COEF[-1], abs=5.0)  # identifiable: the speed varies
    assert tl.summary_["mode"] == "reference" and tl.summary_["residual_std_nT"] < 1.5 * NOISE
    # without the velocity term the speed-dependent field stays in the residual
    tl_nov = TollesLawson(("permanent", "induced5", "bias"), ridge=1e-3)
    comp_nov = tl_nov.fit_transform(*d["b"].T, d["bt"], reference=d["be"], detrend=None)
    assert np.std(comp_nov - d["be"]) > 3 * NOISE


def test_full_planar_model_is_ill_conditioned_but_compensates():
    d = _robot(speed="constant")  # the paper's constant V: V is a multiple of the bias
    terms = ("permanent", "induced", "eddy", "bias", "velocity")
    tl = TollesLawson(terms, ridge=1e-3)
    assert len(tl.columns) == 20
    with pytest.warns(TLConditioningWarning, match="near-collinear columns") as rec:
        tl.fit(*d["b"].T, d["bt"], reference=d["be"], velocity=d["v"])
    msg = str(rec[0].message)
    comp = tl.transform(*d["b"].T, d["bt"], velocity=d["v"], detrend=None)
    resid = np.std(comp - d["be"])
    print(f"\nfull 20-term planar set, constant V: cond {tl.cond_:.3g}, rank "
          f"{tl.summary_['rank']}, collinear {tl.collinear_}; residual std {resid:.3f} nT")
    assert tl.cond_ > 1e12
    assert {"bias", "V"} <= set(tl.collinear_)
    assert "bias" in msg and "V" in msg
    assert resid < 1.5 * NOISE
    # the coefficients themselves are not recovered (bias, V, c_z and the induced diagonal
    # share one near-null space); only the compensation is
    i_v = tl.columns.index("V")
    assert abs(tl.coef_[i_v] - TRUE_COEF[-1]) > 10.0

    # with varying speed the full planar set is still badly conditioned (c_z barely moves)
    dv = _robot()
    A = design_matrix(*dv["b"].T, terms=terms, velocity=dv["v"])
    res = fit_details(A, dv["bt"] - dv["be"], ridge=1e-3, band=None, trim=0,
                      column_names=column_names(terms), warn=False)
    comp_v = dv["bt"] - A @ res.coef
    print(f"full 20-term planar set, varying V: cond {res.cond:.3g}, residual "
          f"{np.std(comp_v - dv['be']):.3f} nT")
    assert res.cond > 1e6
    assert np.std(comp_v - dv["be"]) < 1.5 * NOISE


def test_classic_mode_on_robot_data_runs_and_reduces_interference():
    d = _robot()
    tl = TollesLawson(("permanent", "induced5", "velocity"), ridge=1e-3)
    out = tl.fit_transform(*d["b"].T, d["bt"], velocity=d["v"])
    assert tl.summary_["mode"] == "classic"
    assert np.std(out - d["be"]) < 0.5 * np.std(d["bt"] - d["be"])


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------
def _vec(n=50):
    t = np.linspace(0, 2 * np.pi, n)
    return 20000 * np.cos(t), 20000 * np.sin(t), np.full(n, 40000.0)


def test_bad_input_estimator():
    bx, by, bz = _vec()
    tl = TollesLawson(("permanent", "velocity"))
    bt = np.hypot(np.hypot(bx, by), bz)
    with pytest.raises(RuntimeError, match="not fitted"):
        tl.transform(bx, by, bz, bt, velocity=np.ones(50))
    with pytest.raises(ValueError, match="velocity"):
        tl.fit(bx, by, bz, bt, reference=bt)
    tl.fit(bx, by, bz, bt + 0.01 * bx, reference=bt, velocity=np.linspace(0, 1, 50))
    with pytest.raises(ValueError, match="velocity"):
        tl.transform(bx, by, bz, bt)
    with pytest.raises(ValueError, match="detrend"):
        tl.transform(bx, by, bz, bt, velocity=np.ones(50), detrend="quadratic")
    with pytest.raises(ValueError, match="unknown"):
        TollesLawson(("permanent", "eddy9"))
