"""The README's netCDF lines (write a survey grid, load it, run an episode), run as printed."""

from pathlib import Path

import numpy as np
import pandas as pd

import magnav

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_netcdf_lines() -> list[str]:
    """The three lines of the README's quick start from ``to_netcdf("survey.nc")`` on."""
    lines = README.read_text(encoding="utf-8").splitlines()
    first = next(i for i, s in enumerate(lines) if 'to_netcdf("survey.nc")' in s)
    block = lines[first:first + 3]
    assert 'load_field("survey.nc")' in block[1] and "run_episode(survey" in block[2], block
    assert lines[first + 3] == "```", "the netCDF lines are no longer the end of the quick start"
    return block


def test_readme_netcdf_lines_load_the_written_map_and_run_the_same_episode(tmp_path,
                                                                           monkeypatch):
    # A small grid that holds the paper's default start and goal (a 0.25 m synthetic map).
    field = magnav.gaussian_peak_map(resolution=0.25)
    monkeypatch.chdir(tmp_path)
    ns = {"magnav": magnav, "field": field}
    exec(compile("\n".join(readme_netcdf_lines()), str(README), "exec"), ns)  # noqa: S102

    assert (tmp_path / "survey.nc").stat().st_size > 0
    survey = ns["survey"]
    # The file gives the grid back bit for bit (a unit or axis-order slip would not).
    np.testing.assert_array_equal(survey.x, field.x)
    np.testing.assert_array_equal(survey.y, field.y)
    np.testing.assert_array_equal(survey.values, field.values)
    assert survey.units == "nT" and survey.crs is None
    assert survey.attrs["source"] == "survey.nc"
    # "the same run as df": the episode on the loaded map equals the one on the original map.
    df_nc = ns["df_nc"]
    df = magnav.run_episode(field, w_h=5.0, seed=0)
    assert df_nc.attrs["termination"] == df.attrs["termination"]
    pd.testing.assert_frame_equal(df_nc.drop(columns="cycle_s", errors="ignore"),
                                  df.drop(columns="cycle_s", errors="ignore"))
