"""magnav.viz.explore_app: the explorer's widgets, a run from them, the step slider, bad inputs."""

import matplotlib
import pandas as pd
import pytest
from matplotlib.figure import Figure

from magnav.viz import explore_app as xa
from magnav.viz.explore import CSV_CHOICE, MAP_CHOICES, PLANNER_NAMES, explore, load_map

matplotlib.use("Agg")

SMALL = {"n_particles": 60, "n_hypotheses": 8, "horizon": 5, "max_steps": 40}
START, GOAL = [0.5, 2.25, 0.0], [5.5, 2.25]


@pytest.fixture
def drawn(monkeypatch):
    """The panels replaced by stubs that record their calls (the figures are tested in
    test_explore.py); returns the list of (panel, step) calls."""
    calls = []
    fig = Figure()
    monkeypatch.setattr(xa, "draw_run", lambda exp: calls.append(("run", None)) or fig)
    monkeypatch.setattr(xa, "draw_decision",
                        lambda exp, step: calls.append(("decision", step)) or fig)
    return calls


def make(**kw):
    return xa.app("synthetic", w_h=5.0, seed=3, start=START, goal=GOAL, **{**SMALL, **kw})


def descriptions(ui):
    out = []
    for w in ui.controls.values():
        for x in (w if isinstance(w, list) else [w]):
            out.append(x.description)
    return out


def test_app_has_every_widget_with_its_initial_value():
    ui = make()
    assert descriptions(ui) == ["map", "CSV path", "planner", "w_h", "seed", "start x",
                                "start y", "start θ", "goal x", "goal y", "N", "M", "H",
                                "max steps", "Run episode", "step"]
    c = ui.controls
    assert c["map"].options == MAP_CHOICES and c["map"].value == "synthetic"
    assert c["planner"].options == PLANNER_NAMES and c["planner"].value == "eer"
    values = [v for _, v in c["w_h"].options]
    assert c["w_h"].value == 5.0 and {0.0, 0.5, 1.0, 5.0, 10.0} <= set(values)
    assert [w.value for w in c["start"]] == START and [w.value for w in c["goal"]] == GOAL
    assert (c["seed"].value, c["N"].value, c["M"].value, c["H"].value) == (3, 60, 8, 5)
    assert c["max_steps"].value == 40 and c["step"].value == 1
    assert ui.exploration is None  # nothing runs before run()
    # the layout: controls, the run's figure, the summary, the step slider, the decision
    assert ui.children[1:] == (ui.out_run, ui.summary, c["step"], ui.out_decision)


def test_a_csv_map_spec_selects_the_csv_choice():
    ui = xa.app("/some/survey.csv")
    assert ui.controls["map"].value == CSV_CHOICE
    assert ui.controls["csv"].value == "/some/survey.csv"
    assert xa.app(max_steps=None).controls["max_steps"].value == 0  # 0: the default cap


def test_run_is_explore_with_the_widgets_values(drawn):
    ui = make()
    ui.run()
    exp = ui.exploration
    ref = explore(load_map("synthetic"), w_h=5.0, seed=3, start=START, goal=GOAL, **SMALL)
    pd.testing.assert_frame_equal(exp.frame, ref.frame)
    step = ui.controls["step"]
    assert step.max == len(exp.decisions) and step.value == exp.most_informative_step()
    assert drawn == [("run", None), ("decision", step.value)]  # one draw each, no stale one
    assert "steps in" in ui.status.value and "termination" in ui.summary.value


def test_step_slider_redraws_only_the_decision_and_other_widgets_wait_for_the_button(drawn):
    ui = make()
    ui.run()
    drawn.clear()
    step = ui.controls["step"]
    step.value = 1 if step.value != 1 else 2
    assert drawn == [("decision", step.value)]
    ui.controls["w_h"].value = 0.0
    ui.controls["seed"].value = 4
    assert len(drawn) == 1  # no new run until the button
    before = ui.exploration
    ui.controls["run"].click()
    assert ui.exploration is not before and ui.exploration.frame.attrs["w_h"] == 0.0
    assert ui.exploration.frame.attrs["seed"] == 4


def test_bad_input_is_one_red_line_and_keeps_the_last_run(drawn):
    ui = make()
    ui.run()
    last = ui.exploration
    ui.controls["start"][0].value = 100.0  # off the map
    ui.run()
    assert ui.exploration is last
    assert "color:#b00" in ui.status.value and "not on the map" in ui.status.value
    ui.controls["map"].value = CSV_CHOICE  # and no path given
    ui.run()
    assert "survey CSV" in ui.status.value and ui.exploration is last


def test_a_run_without_decisions_draws_no_decision(drawn, capsys):
    ui = make(planner="straight")
    ui.run()
    assert ui.exploration.planner == "straight"
    ui.exploration.decisions.clear()  # a planner that records no decision table
    drawn.clear()
    ui.draw_step()
    assert drawn == [] and "records no decision table" in capsys.readouterr().out


def test_unknown_planner_is_refused():
    with pytest.raises(ValueError, match="planner must be one of"):
        xa.app(planner="nope")
