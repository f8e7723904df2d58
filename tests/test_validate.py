"""magnav.validate: notebook parameters converted or refused in one line, in the parent process."""

import numpy as np
import pytest

from magnav import simulate
from magnav.maps import gaussian_peak_map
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
    from magnav.notebooks import notebook_parameters, registry_names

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


def test_run_sweep_refuses_before_any_worker_starts(monkeypatch):
    def worker(*a, **k):  # would fail loudly if a run were dispatched
        raise AssertionError("a run was dispatched")

    monkeypatch.setattr(simulate, "_run_one", worker)
    field = gaussian_peak_map()
    with pytest.raises(ParameterError, match=r"^goal \(9, 2\) is not on the map"):
        simulate.run_sweep(field, {"w_h": [0.0], "seed": [0]}, n_jobs=2, progress=False,
                           goal=[9.0, 2.0])
    with pytest.raises(ParameterError, match=r"^start must be a list of 3 numbers.*string"):
        simulate.run_sweep(field, {"w_h": [0.0], "seed": [0]}, n_jobs=2, progress=False,
                           start="[0.5, 2.25, 0]")


@pytest.mark.notebooks
def test_papermill_string_parameter_fails_in_the_parent_with_one_line(tmp_path):
    """``-p pose '[2, 1.5]'`` reaches the notebook as text: its check cell names it."""
    import papermill as pm

    from magnav.notebooks import NOTEBOOKS_DIR

    with pytest.raises(pm.PapermillExecutionError) as info:
        pm.execute_notebook(str(NOTEBOOKS_DIR / "fig02_frames_schematic.ipynb"),
                            str(tmp_path / "out.ipynb"), kernel_name="python3",
                            parameters={"pose": "[2, 1.5]", "results_dir": str(tmp_path)},
                            progress_bar=False, cwd=str(NOTEBOOKS_DIR))
    assert info.value.ename == "ParameterError"
    assert info.value.evalue.startswith("pose must be a list of 3 numbers")
    assert not (tmp_path / "figures").exists()  # nothing ran after the check
