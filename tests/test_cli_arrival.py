"""``python -m magnav sweep`` with the confident stop's parameters in a [sweep] file: they run,
a bad one is refused with one line naming it before anything runs; the terminal approach's
radius and a shorter list of speeds are accepted."""

import pandas as pd
import pytest

from magnav.cli import main

CONFIG = """
[sweep]
map = "synthetic"
start = [0.5, 2.25, 0.0]
goal = [5.5, 2.25]
seeds = [0, 1]

[grid]
w_h = [0]

[params]
n_particles = 30
max_steps = 6
planner = "straight"
stop_on = "confident"
arrival_confidence = 0.9
roughening = 0.1
terminal_speeds = [1.0, 0.5, 0.25]
"""


def _run(tmp_path, text, name="s"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return main(["sweep", str(path), "--store", str(tmp_path / name), "--n-jobs", "1",
                 "--no-progress"])


def test_a_confident_sweep_runs(tmp_path, capsys):
    assert _run(tmp_path, CONFIG) == 0
    assert "2 runs in" in capsys.readouterr().out
    steps = pd.read_parquet(tmp_path / "s" / "steps")
    assert {"p_goal", "credible_level", "approach"} <= set(steps.columns)
    runs = pd.read_parquet(tmp_path / "s" / "runs")
    assert {"arrived", "false_arrival", "not_confident", "arrival_probability"} <= set(
        runs.columns)
    assert (runs.termination == "max_steps").all()  # 6 steps of a 5 m way


@pytest.mark.parametrize(("old", "new", "message"), [
    ("arrival_confidence = 0.9", "arrival_confidence = 1.5", "[params] arrival_confidence"),
    ('stop_on = "confident"', 'stop_on = "sure"', "[params] stop_on"),
    ("roughening = 0.1", "roughening = -0.1", "[params] roughening"),
    ("terminal_speeds = [1.0, 0.5, 0.25]", "terminal_speeds = [1.0, 0.5, 0.0]",
     "[params] terminal_speeds"),
])
def test_a_bad_confident_parameter_is_refused_with_one_line(tmp_path, capsys, old, new,
                                                            message):
    assert old in CONFIG
    assert _run(tmp_path, CONFIG.replace(old, new)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {message}")
    assert not (tmp_path / "s").exists()  # nothing ran


def test_a_sweep_may_set_the_terminal_radius(tmp_path):
    assert _run(tmp_path, CONFIG + "terminal_radius = 0.5\n") == 0


def test_a_sweep_may_give_two_terminal_speeds(tmp_path):
    assert _run(tmp_path, CONFIG.replace("terminal_speeds = [1.0, 0.5, 0.25]",
                                         "terminal_speeds = [1.0, 0.5]")) == 0
