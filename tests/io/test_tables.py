"""The committed tables (magnav.io.tables.write_table): CSV at 10 significant digits."""

import math

import numpy as np
import pandas as pd
import pytest

from magnav.io.tables import TABLE_DIGITS, write_table


def _table():
    return pd.DataFrame({"name": ["a", "b", "c"], "n": [1, 20, 300],
                         "x": [math.pi, 1.0 / 3.0, -2.0e-7 / 3.0],
                         "y": [123456789.123456, 0.1 + 0.2, np.nan]})


def test_floats_at_ten_significant_digits(tmp_path):
    path = write_table(_table(), tmp_path / "sub" / "t.csv")  # the folder is created
    assert path == tmp_path / "sub" / "t.csv" and TABLE_DIGITS == 10
    text = path.read_bytes().decode()
    assert "\r" not in text and text.endswith("\n")
    assert text.splitlines() == ["name,n,x,y",
                                 "a,1,3.141592654,123456789.1",
                                 "b,20,0.3333333333,0.3",
                                 "c,300,-6.666666667e-08,"]


def test_round_trip_within_the_stated_precision(tmp_path):
    """Another CPU's last-digit noise disappears: two tables that differ by 1e-14 relative
    are written to the same bytes, and what is read back is within 5e-10 relative."""
    t = _table()
    a = write_table(t, tmp_path / "a.csv")
    noisy = t.assign(x=t.x * (1 + 1e-14))
    b = write_table(noisy, tmp_path / "b.csv")
    assert a.read_bytes() == b.read_bytes()
    back = pd.read_csv(a)
    assert list(back.columns) == list(t.columns) and back.name.tolist() == t.name.tolist()
    assert back.n.tolist() == t.n.tolist()  # integers are written whole
    np.testing.assert_allclose(back.x, t.x, rtol=5e-10, atol=0)
    np.testing.assert_allclose(back.y, t.y, rtol=5e-10, atol=0)  # NaN stays NaN


def test_other_digits_and_bad_digits(tmp_path):
    path = write_table(pd.DataFrame({"x": [math.pi]}), tmp_path / "t.csv", digits=3)
    assert path.read_text().splitlines() == ["x", "3.14"]
    for bad in (0, 18, 2.5, True, "10"):
        with pytest.raises(ValueError, match=r"digits must be an int in \[1, 17\]"):
            write_table(_table(), tmp_path / "bad.csv", digits=bad)
    assert not (tmp_path / "bad.csv").exists()
