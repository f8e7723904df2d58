"""A sweep warns once for its runs that ended at the default step cap (magnav.sim.sweep), not once
per run: the workers silence each run's StepCapWarning, its termination is in the table."""

import warnings

import pytest

from magnav.sim.episode import StepCapWarning
from magnav.sim.sweep import run_sweep
from tests.helpers import FLAT_START, default_cap_goal, flat_map

KW = dict(n_jobs=1, progress=False, planner="straight", n_particles=60, start=FLAT_START)


def _sweep(d, seeds=(0, 1, 2), **kw):
    goal = (FLAT_START[0] + d, FLAT_START[1])
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        runs, _ = run_sweep(flat_map(), {"w_h": [0.0], "seed": list(seeds)}, goal=goal,
                            **{**KW, **kw})
    return runs, [w for w in seen if issubclass(w.category, StepCapWarning)]


def test_one_warning_for_the_sweep_with_the_count_of_each_termination():
    runs, seen = _sweep(0.3, stop_on="confident")  # default cap: 3 x 0.3 / 0.02 + 50 = 95
    assert (runs.steps == 95).all()
    assert runs.termination.isin(["max_steps", "not_confident"]).all()
    assert len(seen) == 1  # not one per run
    msg = str(seen[0].message)
    assert msg.startswith("3 of 3 runs ended at the default step cap without claiming the goal")
    assert str(runs.termination.value_counts().to_dict()) in msg


@pytest.mark.parametrize("within", [True, False])
def test_the_warning_names_each_termination(within):
    runs, seen = _sweep(default_cap_goal(within), seeds=(0,), stop_on="confident")
    want = "not_confident" if within else "max_steps"
    assert runs.termination.tolist() == [want]
    assert len(seen) == 1 and "1 of 1 runs" in str(seen[0].message)
    assert f"{{'{want}': 1}}" in str(seen[0].message)


@pytest.mark.parametrize("kw", [{"stop_on": "confident", "max_steps": 30},  # a cap given
                                {"stop_on": "estimate"}])                    # every run arrives
def test_no_warning(kw):
    runs, seen = _sweep(0.3, **kw)
    assert seen == []
    if kw["stop_on"] == "estimate":
        assert (runs.termination == "goal").all()
