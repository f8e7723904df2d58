"""The lab log schema (magnav.io.log_schema): every column documented once, with a unit."""

from magnav.io.log_schema import (
    DESCRIPTIONS,
    FIELD_RANGE_NT,
    FIGURE_LOG_COLUMNS,
    OPTIONAL_COLUMNS,
    REQUIRED_COLUMNS,
    SCHEMA_VERSION,
    UNITS,
)


def test_required_columns_are_the_robots_raw_log_in_order():
    assert REQUIRED_COLUMNS == ("t", "x", "y", "theta", "v_cmd", "omega_cmd", "bt", "bx", "by",
                                "bz")


def test_every_column_has_one_unit_and_one_description():
    documented = REQUIRED_COLUMNS + OPTIONAL_COLUMNS
    assert len(set(documented)) == len(documented)  # required and optional do not overlap
    assert set(UNITS) == set(DESCRIPTIONS) == set(documented)
    assert all(isinstance(d, str) and d for d in DESCRIPTIONS.values())
    for col in ("bt", "bx", "by", "bz", "bt_comp", "be_ref"):
        assert UNITS[col] == "nT"
    assert UNITS["entropy"] == UNITS["entropy_printed"] == UNITS["eer"] == "bit"
    assert UNITS["resampled"] == UNITS["update_skipped"] == "bool"


def test_figure_columns_are_the_required_ones_and_the_filter_outputs():
    assert FIGURE_LOG_COLUMNS[:len(REQUIRED_COLUMNS)] == REQUIRED_COLUMNS
    extra = FIGURE_LOG_COLUMNS[len(REQUIRED_COLUMNS):]
    assert set(extra) <= set(OPTIONAL_COLUMNS) and len(set(extra)) == len(extra)
    assert {"x_est", "y_est", "det_cov", "entropy", "entropy_printed", "resampled"} <= set(extra)


def test_version_and_field_range():
    assert SCHEMA_VERSION.startswith("magnav-lab-log/")
    lo, hi = FIELD_RANGE_NT
    assert lo < 25_000.0 and 65_000.0 < hi  # the earth's field is inside; mT or pT is not
