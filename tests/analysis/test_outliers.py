"""IQR outlier marking: hand-computed fences, kinds of input, NaN policy, causal rolling."""

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.outliers import iqr_bounds, iqr_filter, iqr_outlier_table, iqr_outliers


def test_global_matches_hand_computed_fences():
    x = np.array([1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 30.0, -20.0, 3.2])
    q1, q3 = np.percentile(x, [25, 75])
    lo, hi = q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1)
    assert iqr_bounds(x) == pytest.approx((lo, hi))
    filt, mask = iqr_filter(x)
    expected = (x < lo) | (x > hi)
    np.testing.assert_array_equal(mask, expected)
    assert mask.sum() == 2 and mask[8] and mask[9]
    assert np.isnan(filt[mask]).all()
    np.testing.assert_array_equal(filt[~mask], x[~mask])
    assert isinstance(filt, np.ndarray) and mask.dtype == bool and filt.shape == x.shape
    # a larger k keeps everything here
    _, m3 = iqr_filter(x, k=20.0)
    assert not m3.any()


def test_series_in_series_out_with_index():
    s = pd.Series([1.0, 1.1, 0.9, 1.0, 9.0, 1.05], index=list("abcdef"), name="entropy")
    filt, mask = iqr_filter(s)
    assert isinstance(filt, pd.Series) and isinstance(mask, pd.Series)
    assert list(filt.index) == list("abcdef") and filt.name == "entropy"
    assert mask.dtype == bool and mask["e"] and mask.sum() == 1
    assert np.isnan(filt["e"]) and s["e"] == 9.0  # input untouched


def test_nan_policy():
    x = np.array([1.0, 2.0, np.nan, 3.0, 100.0, 2.5])
    with pytest.raises(ValueError, match="NaN value.*position 2"):
        iqr_filter(x)
    filt, mask = iqr_filter(x, nan_policy="omit")
    assert not mask[2] and np.isnan(filt[2])
    finite = x[~np.isnan(x)]
    lo, hi = iqr_bounds(finite)
    np.testing.assert_array_equal(mask, ~np.isnan(x) & ((x < lo) | (x > hi)))
    with pytest.raises(ValueError, match="infinite"):
        iqr_filter(np.array([1.0, np.inf]))


def test_rolling_is_causal_and_matches_trailing_window():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(200)
    x[50] = 8.0
    w = 30
    filt, mask = iqr_filter(x, rolling=w)
    # hand-computed trailing window decisions
    for i in range(len(x)):
        win = x[max(0, i - w + 1): i + 1]
        if win.size < 4:
            assert not mask[i]
            continue
        q1, q3 = np.percentile(win, [25, 75])
        iqr = q3 - q1
        assert mask[i] == ((x[i] < q1 - 1.5 * iqr) or (x[i] > q3 + 1.5 * iqr)), i
    assert mask[50]
    # a future spike does not change any past output
    y = x.copy()
    y[150] = 50.0
    filt_y, mask_y = iqr_filter(y, rolling=w)
    np.testing.assert_array_equal(mask_y[:150], mask[:150])
    np.testing.assert_array_equal(filt_y[:150], filt[:150])
    assert mask_y[150]


def test_bad_arguments():
    with pytest.raises(ValueError, match="1-D"):
        iqr_filter(np.ones((3, 3)))
    with pytest.raises(ValueError, match="k must"):
        iqr_filter(np.ones(5), k=-1)
    with pytest.raises(ValueError, match="rolling"):
        iqr_filter(np.ones(5), rolling=1)
    with pytest.raises(ValueError, match="min_periods"):
        iqr_filter(np.ones(5), rolling=3, min_periods=5)
    with pytest.raises(ValueError, match="nan_policy"):
        iqr_filter(np.ones(5), nan_policy="drop")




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


def test_iqr_bounds_of_empty_or_nan_input():
    with pytest.raises(ValueError, match="non-empty"):
        iqr_bounds([])
    with pytest.raises(ValueError, match="NaN"):
        iqr_bounds([1.0, np.nan, 2.0])
