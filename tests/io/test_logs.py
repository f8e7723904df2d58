"""Lab logs (magnav.io.logs): validation errors naming the column and row, write/load round
trip, column maps and ROS time."""

import numpy as np
import pandas as pd
import pytest

from magnav.io.log_schema import DESCRIPTIONS, OPTIONAL_COLUMNS, REQUIRED_COLUMNS, UNITS
from magnav.io.logs import load_log, write_log


def _log(n=20, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.1
    th = np.linspace(-1.0, 2.0, n)
    b = 45000.0
    return pd.DataFrame({
        "t": t, "x": np.linspace(-1, 1, n), "y": np.linspace(0, 0.5, n), "theta": th,
        "v_cmd": np.full(n, 0.2), "omega_cmd": np.full(n, 0.1),
        "bt": b + 100 * rng.standard_normal(n),
        "bx": b * 0.5 * np.cos(th), "by": -b * 0.5 * np.sin(th), "bz": np.full(n, -b * 0.84),
        "entropy": np.r_[np.nan, rng.random(n - 1)], "resampled": rng.random(n) < 0.3,
    })


def test_valid_log_loads_and_orders_columns():
    df = _log()
    df["note"] = "x"  # an undocumented column is kept, at the end
    out = load_log(df[["note", *reversed(df.columns[:-1])]])
    assert tuple(out.columns[:len(REQUIRED_COLUMNS)]) == REQUIRED_COLUMNS
    assert list(out.columns[len(REQUIRED_COLUMNS):]) == ["entropy", "resampled", "note"]
    assert len(out) == len(df)
    assert np.isnan(out.entropy.iloc[0])  # NaN allowed in optional columns, kept
    assert out.attrs["units"]["bt"] == "nT"
    assert set(UNITS) >= set(REQUIRED_COLUMNS) | set(OPTIONAL_COLUMNS)


def test_missing_column_is_named():
    with pytest.raises(ValueError, match=r"missing required column\(s\) \['bz'\]"):
        load_log(_log().drop(columns="bz"))


def test_time_not_increasing_names_row():
    df = _log()
    df.loc[7, "t"] = df.loc[6, "t"]
    with pytest.raises(ValueError, match=r"not strictly increasing at row 7"):
        load_log(df)
    df = _log()
    df.loc[3, "t"] = 0.05
    with pytest.raises(ValueError, match=r"row 3"):
        load_log(df)


def test_nan_reading_names_column_and_row():
    df = _log()
    df.loc[5, "by"] = np.nan
    with pytest.raises(ValueError, match=r"column 'by' has 1 NaN/inf value\(s\), first at row 5"):
        load_log(df)


def test_non_numeric_value_named():
    df = _log().astype({"x": object})
    df.loc[4, "x"] = "oops"
    with pytest.raises(ValueError, match=r"column 'x' has a non-numeric value 'oops' at row 4"):
        load_log(df)


@pytest.mark.parametrize("scale, hint", [(1e-3, "microtesla"), (1e-9, "tesla"),
                                         (1e-5, "gauss"), (1e3, "picotesla")])
def test_field_units_by_order_of_magnitude(scale, hint):
    df = _log()
    df["bt"] *= scale
    with pytest.raises(ValueError, match=f"column 'bt'.*{hint}"):
        load_log(df)
    df = _log()
    df[["bx", "by", "bz"]] *= scale
    with pytest.raises(ValueError, match=f"'bx', 'by', 'bz'.*{hint}"):
        load_log(df)


def test_angle_position_rate_units():
    df = _log()
    df["theta"] = np.rad2deg(df["theta"])
    with pytest.raises(ValueError, match="column 'theta'.*degrees"):
        load_log(df)
    df = _log()
    df["x"] *= 1000.0
    with pytest.raises(ValueError, match="column 'x'.*millimetres"):
        load_log(df)
    df = _log()
    df["omega_cmd"] = 15.0
    with pytest.raises(ValueError, match="omega_cmd.*deg/s"):
        load_log(df)
    df = _log()
    df["v_cmd"] = 200.0
    with pytest.raises(ValueError, match="v_cmd.*mm/s"):
        load_log(df)
    # the checks can be switched off (nothing is converted)
    df = _log()
    df["x"] *= 1000.0
    assert load_log(df, check_units=False)["x"].max() == pytest.approx(1000.0)


def test_write_load_round_trip(tmp_path):
    df = _log()
    df.attrs.update({"emulated": True, "seed": 3, "start": (0.0, 1.0, 1.57)})
    path = write_log(df, tmp_path / "sub" / "run.csv", metadata={"w_h": 0.5})
    text = path.read_text()
    assert text.startswith("# magnav-lab-log/1\n")
    assert "# bt [nT]: scalar magnetometer (raw)" in text and "# t [s]: time" in text
    back = load_log(path)
    ref = load_log(df)
    pd.testing.assert_frame_equal(back, ref, check_exact=False, rtol=1e-9)
    assert back.attrs["emulated"] is True and back.attrs["seed"] == 3
    assert back.attrs["start"] == [0.0, 1.0, 1.57] and back.attrs["w_h"] == 0.5
    assert back.attrs["source"] == str(path)


def test_write_refuses_invalid_log(tmp_path):
    df = _log()
    df.loc[2, "bt"] = np.nan
    with pytest.raises(ValueError, match="'bt'"):
        write_log(df, tmp_path / "bad.csv")
    assert not (tmp_path / "bad.csv").exists()


def test_column_map_and_ros_nanosecond_time(tmp_path):
    df = _log()
    stamps = 1_700_000_000_123_456_789 + np.arange(len(df), dtype=np.int64) * 100_000_000
    ros = df.rename(columns={"x": "/odom/pose/x", "y": "/odom/pose/y", "bt": "/mag/scalar"})
    ros["field.header.stamp"] = stamps
    ros = ros.drop(columns="t")
    path = tmp_path / "bag.csv"
    ros.to_csv(path, index=False)
    cmap = {"field.header.stamp": "t", "/odom/pose/x": "x", "/odom/pose/y": "y",
            "/mag/scalar": "bt"}
    with pytest.raises(ValueError, match="time_unit='ns'"):
        load_log(path, column_map=cmap)
    out = load_log(path, column_map=cmap, time_unit="ns", zero_time=True)
    np.testing.assert_allclose(out.t, df.t, atol=1e-9)
    np.testing.assert_allclose(out.x, df.x)
    absolute = load_log(path, column_map=cmap, time_unit="ns")
    assert absolute.t.iloc[0] == pytest.approx(1.7e9 + 0.123456789, abs=1e-6)
    np.testing.assert_allclose(np.diff(absolute.t), 0.1, atol=1e-6)
    with pytest.raises(ValueError, match="not in the log"):
        load_log(path, column_map={"nope": "t"})
    with pytest.raises(ValueError, match="time_unit"):
        load_log(path, time_unit="ms")


def test_missing_file_and_empty_log(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_log(tmp_path / "none.csv")
    with pytest.raises(ValueError, match="no rows"):
        load_log(_log().iloc[:0])


def test_printed_entropy_is_documented(tmp_path):
    assert "entropy_printed" in OPTIONAL_COLUMNS and UNITS["entropy_printed"] == "bit"
    assert "printed" in DESCRIPTIONS["entropy_printed"]
    df = _log()
    df["entropy_printed"] = np.r_[np.nan, 1000.0 + np.arange(len(df) - 1)]
    out = load_log(write_log(df, tmp_path / "p.csv"))
    i = list(out.columns).index("entropy")
    assert out.columns[i + 1] == "entropy_printed"
    assert out.attrs["units"]["entropy_printed"] == "bit"
    np.testing.assert_array_equal(out.entropy_printed.to_numpy(), df.entropy_printed.to_numpy())


def test_time_in_milliseconds_is_caught(tmp_path):
    import numpy as np
    import pandas as pd


    n = 20
    df = pd.DataFrame({c: np.zeros(n) for c in REQUIRED_COLUMNS})
    df["t"] = np.arange(n) * 100.0  # ms
    df["x"] = np.linspace(0, 1, n)
    df["bt"] = 45000.0
    df["bx"], df["by"], df["bz"] = 20000.0, 1000.0, 40000.0
    with pytest.raises(ValueError, match="milliseconds"):
        load_log(df)
    df["t"] = np.arange(n) * 0.1
    assert len(load_log(df)) == n


def test_empty_log_file(tmp_path):
    p = tmp_path / "run.csv"
    p.write_text("")
    with pytest.raises(ValueError, match="run.csv is empty"):
        load_log(p)
