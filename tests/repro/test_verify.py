"""``make verify`` (magnav.repro.verify): regenerated tables against the committed ones within a
relative tolerance; text and integers exact; NaN equals NaN only."""

import subprocess

import numpy as np
import pandas as pd
import pytest

from magnav.io.tables import write_table
from magnav.repro.verify import (
    ATOL,
    COLUMN_ATOL,
    DEFAULT_RTOL,
    committed_table,
    compare_tables,
    main,
    verify,
)


def _table(**cols):
    base = {"name": ["a", "b", "c"], "n": [1, 2, 3], "x": [1.0, -2.5, 1e-13],
            "y": [np.nan, 3.0, 4.0]}
    return pd.DataFrame({**base, **cols})


def test_equal_within_the_tolerance():
    old = _table()
    assert DEFAULT_RTOL == 1e-9 and ATOL == 1e-12
    new = old.assign(x=old.x * (1 + 5e-10), y=old.y * (1 - 5e-10))
    assert compare_tables(new, old) == []
    assert compare_tables(old.assign(x=[1.0, -2.5, 0.0]), old) == []  # zero up to rounding


def test_each_difference_is_one_sentence_naming_the_worst_cell():
    old = _table()
    new = old.assign(x=[1.0 + 1e-6, -2.5 * (1 + 1e-3), 1e-13], name=["a", "B", "c"])
    diffs = compare_tables(new, old)
    assert len(diffs) == 2
    assert diffs[0].startswith("column 'name': 1 cell(s) differ; first row 1: 'B'")
    assert diffs[1].startswith("column 'x': 2 cell(s) beyond rtol 1e-09 + atol 1e-12; worst "
                               "row 1")
    assert compare_tables(new, old, column_rtol={"x": 1e-2})[1:] == []


def test_a_column_rounded_to_fixed_decimals_agrees_within_one_unit_of_the_last():
    old = _table(x=[0.043191, -0.000213, 305.595605])
    # another CPU's solver rounding moves a value across a rounding boundary: one unit of 1e-6
    new = old.assign(x=[0.043192, -0.000213, 305.595605])
    assert compare_tables(new, old) != []
    assert compare_tables(new, old, column_atol={"x": 1e-6}) == []
    assert compare_tables(old.assign(x=[0.043194, -0.000213, 305.595605]), old,
                          column_atol={"x": 1e-6})[0].startswith("column 'x'")
    assert set(COLUMN_ATOL["tl_residuals.csv"]) == {
        "raw_std_nT", "residual_std_nT", "residual_mean_nT", "injected_noise_nT",
        "std_vs_magnav_nT"}


def test_nan_equals_nan_only_and_the_shape_must_match():
    old = _table()
    assert compare_tables(old.assign(y=[1.0, 3.0, 4.0]), old)[0].startswith("column 'y'")
    assert compare_tables(old.assign(x=[np.nan, -2.5, 1e-13]), old)[0].startswith("column 'x'")
    assert compare_tables(old[["n", "name", "x", "y"]], old)[0].startswith("columns differ")
    assert compare_tables(old.iloc[:2], old) == ["2 rows vs 3 committed"]
    assert compare_tables(old.assign(n=[1, 2, 4]), old)[0].startswith("column 'n'")


def test_verify_a_folder_against_a_reference_and_the_command(tmp_path, capsys):
    new, ref = tmp_path / "new", tmp_path / "ref"
    write_table(_table(), new / "same.csv")
    write_table(_table(), ref / "same.csv")
    write_table(_table(x=[9.0, 9.0, 9.0]), new / "off.csv")
    write_table(_table(), ref / "off.csv")
    write_table(_table(), new / "extra.csv")
    report = verify(new, reference=ref)
    assert report["same.csv"] == [] and len(report["off.csv"]) == 1
    assert report["extra.csv"] == ["not committed (a new table?)"]
    assert main(["--tables", str(new), "--reference", str(ref)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == "verify: 1 of 3 tables agree within rtol 1e-09; 2 differ"
    (new / "off.csv").unlink()
    (new / "extra.csv").unlink()
    assert main(["--tables", str(new), "--reference", str(ref)]) == 0
    with pytest.raises(FileNotFoundError, match="make figures"):
        verify(tmp_path / "empty")


def test_committed_table_is_the_version_at_head(tmp_path):
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@example.invalid"]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    path = write_table(_table(), tmp_path / "results" / "tables" / "t.csv")
    subprocess.run([*git, "-C", str(tmp_path), "add", "."], check=True)
    subprocess.run([*git, "-C", str(tmp_path), "commit", "-qm", "t"], check=True)
    write_table(_table(x=[0.0, 0.0, 0.0]), path)  # regenerated, different
    old = committed_table(path, tmp_path)
    pd.testing.assert_frame_equal(old, pd.read_csv(tmp_path / "results" / "tables" / "t.csv")
                                  .assign(x=_table().x))
    assert committed_table(tmp_path / "results" / "tables" / "new.csv", tmp_path) is None
    assert len(verify(path.parent, repo=tmp_path)["t.csv"]) == 1
