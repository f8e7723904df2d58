"""magnav.analysis.tl_tables: the two TL fits of Fig. 3 and their residual table."""

import numpy as np
import pytest

from magnav.analysis import tl_tables as tt
from magnav.calibration.tolles_lawson import TollesLawson
from magnav.lab.emulator import OwnshipModel, emulate_calibration_run
from magnav.lab.experiment import calibrate_tl, lab_field
from tests.helpers import magnavjl_tl

COLUMNS = ["dataset", "mode", "terms", "n_samples", "raw_std_nT", "residual_std_nT",
           "residual_mean_nT", "injected_noise_nT", "cond", "collinear", "reference",
           "std_vs_magnav_nT"]


@pytest.fixture(scope="module")
def lab():
    return tt.lab_tl_run(seed=0, laps=1)


@pytest.fixture(scope="module")
def flight():
    return tt.flight_tl_run()


def test_lab_run_is_the_reference_mode_fit_of_the_emulated_drive(lab):
    field = lab_field("raw")
    cal = emulate_calibration_run(field, seed=0, model=OwnshipModel(), laps=1)
    tl = calibrate_tl(cal, field, ridge=1e-3)
    be_hat = tl.transform(cal.bx, cal.by, cal.bz, cal.bt, velocity=cal["v_cmd"].to_numpy(),
                          detrend=None)
    np.testing.assert_array_equal(lab.compensated, be_hat)
    np.testing.assert_array_equal(lab.residual, be_hat - cal.be_ref.to_numpy())
    np.testing.assert_array_equal(lab.t, cal.t)
    r = lab.row
    assert r["mode"] == "reference" and r["n_samples"] == len(cal)
    assert r["terms"] == "permanent+induced5+bias+velocity"
    assert r["residual_std_nT"] == pytest.approx(float(np.std(lab.residual)))
    assert r["injected_noise_nT"] == lab.noise == OwnshipModel().scalar_noise
    # the fit removes the platform field down to about the injected noise
    assert r["residual_std_nT"] < 2.0 * lab.noise < r["raw_std_nT"]
    assert np.isnan(r["std_vs_magnav_nT"])


def test_flight_run_is_the_classic_fit_of_magnavjl_data(flight):
    T = magnavjl_tl()
    comp = TollesLawson(ridge=1e-3, fs=float(T.fs), band=(0.1, 0.9), trim=20).fit_transform(
        T.flux_a_x, T.flux_a_y, T.flux_a_z, T.mag_1_uc, detrend=None)
    np.testing.assert_array_equal(flight.compensated, comp)
    np.testing.assert_array_equal(flight.reference, T.mag_1_c)
    assert flight.t[1] == pytest.approx(1.0 / float(T.fs))
    r = flight.row
    assert r["mode"] == "classic" and r["n_samples"] == T.mag_1_uc.size
    assert r["std_vs_magnav_nT"] == pytest.approx(float(np.std(comp - T.mag_1_c)))
    assert f"{r['std_vs_magnav_nT']:.4f} nT" in r["reference"]
    assert np.isnan(r["residual_mean_nT"]) and np.isnan(r["injected_noise_nT"])
    assert np.isnan(flight.noise)


def test_table_has_one_row_per_run_in_order(lab, flight):
    table = tt.tl_residual_table(lab, flight)
    assert list(table.columns) == COLUMNS
    assert list(table["mode"]) == ["reference", "classic"]
    assert tt.tl_residual_table(flight).shape == (1, len(COLUMNS))


def test_table_rounds_the_nanotesla_columns_to_a_micro_nanotesla(lab, flight):
    table = tt.tl_residual_table(lab, flight)
    assert tt.NT_DECIMALS == 6
    for col in ("raw_std_nT", "residual_std_nT", "residual_mean_nT", "std_vs_magnav_nT"):
        for value, run in zip(table[col], (lab, flight), strict=True):
            exact = run.row[col]
            if np.isnan(exact):
                assert np.isnan(value)
                continue
            assert value == round(exact, 6) and abs(value - exact) <= 5e-7
    assert table["cond"].tolist() == [lab.row["cond"], flight.row["cond"]]  # not rounded


def test_terms_without_velocity_need_no_speed():
    run = tt.lab_tl_run(seed=1, laps=1, terms=["permanent", "induced5", "bias"])
    assert run.row["terms"] == "permanent+induced5+bias" and np.isfinite(run.row["cond"])
