"""Input checks at the boundary (magnav.validate): notebook parameters and the public API."""

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.outliers import iqr_bounds
from magnav.calibration.tolles_lawson import fit_details
from magnav.estimation.models import MeasurementModel
from magnav.estimation.particle_filter import Estimate, ParticleFilter
from magnav.io.logs import load_log
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.eer import EERPlanner
from magnav.sim import sweep as simulate
from magnav.sim.episode import StepCapWarning, run_episode
from magnav.sim.metrics import trajectory_metrics
from magnav.validate import (
    SCHEMA,
    ParameterError,
    check_episode_inputs,
    check_parameter,
    check_parameters,
)


def test_conversions_without_guessing():
    out = check_parameters({"goal": (4, 2.0), "n_particles": 250.0, "start": np.array([1, 2, 0]),
                            "max_steps": None, "seed": np.int64(3), "other": object()})
    assert out == {"goal": [4.0, 2.0], "n_particles": 250, "start": [1.0, 2.0, 0.0],
                   "max_steps": None, "seed": 3}
    assert type(out["n_particles"]) is int and type(out["seed"]) is int
    assert all(type(v) is float for v in out["goal"])
    assert check_parameter("w_h", 5) == 5.0 and type(check_parameter("w_h", 5)) is float
    assert check_parameter("log_dir", None) is None


@pytest.mark.parametrize("name, value, match", [
    ("goal", "[4.0,2.0]", r"^goal must be a list of 2 numbers \(x \[m\], y \[m\]\); got the "
                          r"string '\[4.0,2.0\]' \(papermill -p passes text"),
    ("goal", [4.0, 2.0, 1.0], r"^goal must be a list of 2 numbers.*got \[4.0, 2.0, 1.0\]$"),
    ("start", [0.5, "2", 0.0], r"^start must be a list of 3 numbers"),
    ("weights", [], r"^weights must be a non-empty list of numbers >= 0"),
    ("weights", [0.0, -1.0], r"^weights must be a non-empty list of numbers >= 0"),
    ("n_particles", 2.5, r"^n_particles must be an integer >= 2; got 2.5$"),
    ("n_particles", "250", r"^n_particles must be an integer >= 2; got the string '250'"),
    ("n_particles", True, r"^n_particles must be an integer >= 2; got True$"),
    ("seed", -1, r"^seed must be an integer >= 0; got -1$"),
    ("w_h", float("nan"), r"^w_h must be a finite number >= 0; got nan$"),
    ("sigma", 0.0, r"^sigma must be a finite number > 0; got 0.0$"),
    ("max_steps", 0, r"^max_steps must be an integer >= 1; got 0$"),
    ("terms", "bias", r"^terms must be a list of strings; got the string 'bias'"),
    ("map_spec", 3, r"^map_spec must be a non-empty string; got 3$"),
    ("show_heading_differences", 1, r"^show_heading_differences must be True or False"),
])
def test_bad_values_are_refused_in_one_line(name, value, match):
    with pytest.raises(ParameterError, match=match) as info:
        check_parameters({name: value})
    assert "\n" not in str(info.value)


def test_names_and_unknowns():
    with pytest.raises(KeyError, match="no parameter 'nope'"):
        check_parameter("nope", 1)
    with pytest.raises(KeyError, match="not given"):
        check_parameters({}, ["seed"])
    assert check_parameters({"seed": 1, "w_h": 2}, ["seed"]) == {"seed": 1}


def test_every_notebook_parameter_is_in_the_schema_and_its_default_passes():
    from magnav.repro.notebooks import notebook_parameters, registry_names

    for name in registry_names():
        own = notebook_parameters(name)
        missing = set(own) - set(SCHEMA)
        assert not missing, f"{name}: parameters {sorted(missing)} not in magnav.validate.SCHEMA"
        check_parameters(own)


def test_episode_inputs_on_the_map():
    field = gaussian_peak_map()
    check_episode_inputs(field, [0.5, 2.25, 0.0], [5.5, 2.25])
    with pytest.raises(ParameterError, match=r"^start \(-1, 2\) is not on the map: x in \[0, 6\]"):
        check_episode_inputs(field, [-1.0, 2.0, 0.0], [5.5, 2.25])
    with pytest.raises(ParameterError, match=r"^goal must be a list of 2 numbers"):
        check_episode_inputs(field, [0.5, 2.25, 0.0], "[4.0,2.0]")
    with pytest.raises(ParameterError, match=r"^w_h must be a finite number >= 0"):
        check_episode_inputs(field, [0.5, 2.25, 0.0], [5.5, 2.25], grid={"w_h": [1.0, "5"]})


@pytest.mark.notebooks
def test_papermill_string_parameter_fails_in_the_parent_with_one_line(tmp_path):
    """``-p pose '[2, 1.5]'`` reaches the notebook as text: its check cell names it."""
    import papermill as pm

    from magnav.repro.notebooks import NOTEBOOKS_DIR

    with pytest.raises(pm.PapermillExecutionError) as info:
        pm.execute_notebook(str(NOTEBOOKS_DIR / "fig02_frames_schematic.ipynb"),
                            str(tmp_path / "out.ipynb"), kernel_name="python3",
                            parameters={"pose": "[2, 1.5]", "results_dir": str(tmp_path)},
                            progress_bar=False, cwd=str(NOTEBOOKS_DIR))
    assert info.value.ename == "ParameterError"
    assert info.value.evalue.startswith("pose must be a list of 3 numbers")
    assert not (tmp_path / "figures").exists()  # nothing ran after the check


FIELD = gaussian_peak_map(resolution=0.1)
SMALL = dict(n_particles=30, n_hypotheses=5, max_steps=3)


def test_constructors_name_the_parameter():
    with pytest.raises(TypeError, match=r"n_particles must be an integer; got '250'"):
        ParticleFilter(FIELD, n_particles="250", rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match=r"sigma must be a number; got '150'"):
        MeasurementModel(sigma="150")
    with pytest.raises(TypeError, match=r"w_h must be a number"):
        EERPlanner(FIELD).plan(np.zeros((3, 3)) + 1, np.full(3, 1 / 3), (2, 2), w_h="5",
                               rng=np.random.default_rng(0))


def test_scattered_survey():
    rng = np.random.default_rng(0)
    gx, gy = np.meshgrid(np.arange(0, 3.01, 0.1), np.arange(0, 2.01, 0.1))
    x = gx.ravel() + 0.01 * rng.standard_normal(gx.size)  # 1 cm jitter
    y = gy.ravel() + 0.01 * rng.standard_normal(gx.size)
    b = 25_000.0 + 100.0 * x + 50.0 * y
    with pytest.raises(ValueError, match="scattered.*from_scattered"):
        GridMap.from_points(x, y, b)
    m = GridMap.from_scattered(x, y, b, 0.05)
    # a plane is reproduced exactly by linear interpolation inside the hull
    assert float(m(1.5, 1.0)) == pytest.approx(25_000.0 + 150.0 + 50.0, abs=1e-6)


def test_forty_thousand_scattered_points_do_not_allocate_a_huge_grid():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 100, 40_000), rng.uniform(0, 100, 40_000)
    with pytest.raises(ValueError, match="scattered"):
        GridMap.from_points(x, y, x + y)
    with pytest.raises(ValueError, match="coarser resolution"):
        GridMap.from_scattered(x, y, x + y, 0.001)


def test_tl_rank_and_sample_count():
    rng = np.random.default_rng(0)
    n = 200
    a = np.column_stack([np.ones(n), np.ones(n), rng.standard_normal(n)])  # two equal columns
    y = 3.0 + 2.0 * a[:, 2]
    with pytest.warns(UserWarning):
        res = fit_details(a, y, band=None, trim=0)
    assert res.rank == 2
    # the minimum-norm solution of the rank-2 system: the constant split equally
    np.testing.assert_allclose(res.coef, [1.5, 1.5, 2.0], atol=1e-8)
    with pytest.raises(ValueError, match="usable samples .* for 3 terms"):
        fit_details(a[:2], y[:2], band=None, trim=0)


def test_empty_log_and_iqr(tmp_path):
    p = tmp_path / "run.csv"
    p.write_text("")
    with pytest.raises(ValueError, match="run.csv is empty"):
        load_log(p)
    with pytest.raises(ValueError, match="non-empty"):
        iqr_bounds([])
    with pytest.raises(ValueError, match="NaN"):
        iqr_bounds([1.0, np.nan, 2.0])


