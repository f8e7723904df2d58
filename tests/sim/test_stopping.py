"""The stopping rules (magnav.sim.stopping): the claim's lower bound by hand, each rule's test,
the cap's termination; through run_episode, a confident run claims "goal" at its first step
whose bound reaches the confidence and never before, and a run that cannot (a flat map) ends
"not_confident" or "max_steps" by where its estimate is, warning at the default cap."""

import math
import warnings

import numpy as np
import pytest
from scipy.stats import norm

from magnav.analysis.benchmark import scenario
from magnav.maps.grid import GridMap
from magnav.sim.episode import StepCapWarning, run_episode
from magnav.sim.stopping import CLAIM_Z, STOP_RULES, TERMINATIONS, StopRule, claim_bound


def test_the_rules_and_the_terminations():
    assert STOP_RULES == ("estimate", "truth", "confident")
    assert set(TERMINATIONS) == {"goal", "not_confident", "max_steps", "left_map"}
    assert CLAIM_Z == pytest.approx(norm.ppf(0.95), abs=1e-15)


def test_claim_bound_by_hand():
    assert claim_bound(0.99, 100.0) == pytest.approx(0.99 - 1.6448536269514722 * math.sqrt(
        0.99 * 0.01 / 100.0), abs=1e-15)
    assert claim_bound(0.99, 100.0) == pytest.approx(0.973634, abs=1e-6)
    assert claim_bound(0.97, 2500.0) == pytest.approx(0.97 - CLAIM_Z * math.sqrt(
        0.97 * 0.03) / 50.0, abs=1e-15)
    assert claim_bound(0.9, math.inf) == 0.9   # no Monte Carlo error
    assert claim_bound(1.0, 3.0) == 1.0         # every particle inside: no spread
    assert claim_bound(0.0, 10.0) == 0.0
    assert claim_bound(1.0 + 2e-16, 5.0) == pytest.approx(1.0)  # rounding above 1: no NaN
    assert claim_bound(0.99, 0.0) == 0.0        # no effective particle: no claim
    assert claim_bound(0.99, float("nan")) == 0.0
    # the bound grows with the effective sample size towards p_goal
    b = [claim_bound(0.97, e) for e in (10, 100, 1000, 1e5)]
    assert all(x < y for x, y in zip(b, b[1:], strict=False)) and b[-1] < 0.97


@pytest.mark.parametrize(("kw", "match"), [
    ({"stop_on": "confidence"}, "stop_on"), ({"stop_on": "Estimate"}, "stop_on"),
    ({"goal_tolerance": 0.0}, "goal_tolerance"), ({"goal_tolerance": -0.1}, "goal_tolerance"),
    ({"goal_tolerance": math.inf}, "goal_tolerance"),
    ({"goal_tolerance": math.nan}, "goal_tolerance"),
    ({"arrival_confidence": 0.0}, "arrival_confidence"),
    ({"arrival_confidence": 1.0}, "arrival_confidence"),
    ({"arrival_confidence": 95.0}, "arrival_confidence"),
])
def test_bad_rules_are_refused(kw, match):
    args = {"stop_on": "confident", "goal_tolerance": 0.15, **kw}
    with pytest.raises(ValueError, match=match):
        StopRule(**args)


def test_each_rule_looks_at_its_own_evidence():
    goal = (1.0, 1.0)
    near, far = (1.1, 1.0), (1.2, 1.0)  # 0.1 and 0.2 m from the goal
    est = StopRule("estimate", 0.15)
    assert est.arrived(far, near, goal, p_goal=0.0, ess=1.0)       # the estimate is there
    assert not est.arrived(near, far, goal, p_goal=1.0, ess=1e9)
    truth = StopRule("truth", 0.15)
    assert truth.arrived(near, far, goal, p_goal=0.0, ess=1.0)     # the truth is there
    assert not truth.arrived(far, near, goal, p_goal=1.0, ess=1e9)
    conf = StopRule("confident", 0.15, 0.95)
    assert conf.confident and not est.confident and not truth.confident
    # neither the truth nor the estimate: only the bound of the belief's probability
    assert conf.arrived(far, far, goal, p_goal=0.99, ess=1000.0)   # 0.99 - 0.0052 >= 0.95
    assert not conf.arrived(near, near, goal, p_goal=0.99, ess=10.0)  # 0.99 - 0.0518 < 0.95
    assert not conf.arrived(near, near, goal, p_goal=0.949, ess=math.inf)
    assert conf.arrived(near, near, goal, p_goal=0.95, ess=math.inf)  # reaches: >=
    # the tolerance is an open disk (0.25: exactly on the circle in binary)
    assert StopRule("estimate", 0.25).within((1.0, 1.25), (1.0, 1.0)) is False
    assert StopRule("estimate", 0.25).within((1.0, 1.2), (1.0, 1.0)) is True


def test_at_the_cap():
    goal = (1.0, 1.0)
    conf = StopRule("confident", 0.15)
    assert conf.at_cap((1.1, 1.0), goal) == "not_confident"
    assert conf.at_cap((1.2, 1.0), goal) == "max_steps"
    assert conf.at_cap(None, goal) == "max_steps"
    for rule in ("estimate", "truth"):  # never "not_confident": they do not ask for confidence
        assert StopRule(rule, 0.15).at_cap((1.0, 1.0), goal) == "max_steps"


# ------------------------------------------------------------------ through run_episode
LAB = scenario("lab")


def _lab(seed, planner="straight", **kw):
    return run_episode(LAB["field"], start=LAB["start"], goal=LAB["goal"], seed=seed,
                       w_h=0.0, planner=planner, n_particles=100,
                       **{**LAB["params"], "stop_on": "confident", **kw})


@pytest.fixture(scope="module")
def lab_runs():
    with warnings.catch_warnings():
        warnings.simplefilter("error", StepCapWarning)  # these runs arrive before the cap
        return [_lab(seed) for seed in range(3)]


def test_a_confident_run_claims_the_goal_at_its_first_confident_step(lab_runs):
    for df in lab_runs:
        assert df.attrs["termination"] == "goal" and df.attrs["stopped_at_goal"]
        bound = np.array([claim_bound(p, e) for p, e in zip(df.p_goal, df.ess, strict=True)])
        assert bound[-1] >= 0.95, "stopped with 'goal' below the confidence"
        assert (bound[:-1] < 0.95).all(), "ran on after the belief was confident"
        assert df.attrs["arrival_probability"] == df.p_goal.iloc[-1] >= 0.95
        # the terminal approach took over near the goal, and only there (estimate within
        # twice the turn radius, 0.2 / radians(25) m)
        assert df.approach.any() and not df.approach.iloc[0]
        first = int(np.argmax(df.approach.to_numpy()))
        d_prev = math.hypot(df.x_est.iloc[first - 1] - LAB["goal"][0],
                            df.y_est.iloc[first - 1] - LAB["goal"][1])
        assert d_prev < 2 * 0.2 / math.radians(25.0)


def _first_within(df, tol=0.15):
    d = np.hypot(df.x_est - LAB["goal"][0], df.y_est - LAB["goal"][1]).to_numpy()
    return int(np.argmax(d < tol)) if (d < tol).any() else None


def test_the_claim_is_not_the_estimate_rule(lab_runs):
    """The paper's rule stops at the first step whose estimate is inside the tolerance; the
    confident runs went on past theirs."""
    for df in lab_runs:
        first = _first_within(df)
        assert first is not None and first < len(df) - 1
    paper = _lab(0, stop_on="estimate")
    assert paper.attrs["termination"] == "goal" and len(paper) == _first_within(paper) + 1


X = np.linspace(0.0, 3.0, 31)
Y = np.linspace(0.0, 2.0, 21)
#: Uniform field: the filter never learns anything, the belief only widens; never confident.
FLAT = GridMap(X, Y, np.full((Y.size, X.size), 25000.0))


def _flat(d, max_steps, seed=0):
    return run_episode(FLAT, start=(1.0, 1.0, 0.0), goal=(1.0 + d, 1.0), seed=seed, w_h=0.0,
                       planner="straight", n_particles=60, stop_on="confident",
                       max_steps=max_steps)


@pytest.mark.parametrize(("d", "cap"), [(0.3, 14), (0.3, 30), (0.3, 95), (0.6, 14), (0.6, 30),
                                        (1.0, 30)])
def test_a_run_that_never_gets_confident_ends_at_the_cap(d, cap):
    df = _flat(d, cap)
    assert len(df) == cap
    assert (df.p_goal < 0.95).all()
    est = (df.x_est.iloc[-1], df.y_est.iloc[-1])
    within = math.hypot(est[0] - 1.0 - d, est[1] - 1.0) < 0.15
    assert df.attrs["termination"] == ("not_confident" if within else "max_steps")
    assert not df.attrs["stopped_at_goal"]


def test_both_cap_terminations_occur_and_the_default_cap_warns():
    outcomes = {(d, cap): _flat(d, cap).attrs["termination"] for d, cap in
                [(0.3, 14), (0.3, 95), (1.0, 30)]}
    assert outcomes == {(0.3, 14): "not_confident", (0.3, 95): "max_steps",
                        (1.0, 30): "max_steps"}
    # the default cap (3 x 0.3 / 0.02 + 50 = 95 steps): ends "max_steps", warns
    with pytest.warns(StepCapWarning, match="max_steps=95 without reaching the goal"):
        df = _flat(0.3, None)
    assert df.attrs["termination"] == "max_steps"
    # goal 1 m away: the default cap 200 ends with the estimate back at the goal
    with pytest.warns(StepCapWarning, match=r"at the goal without the confidence.*p_goal"):
        df = _flat(1.0, None)
    assert df.attrs["termination"] == "not_confident" and len(df) == 200
    with warnings.catch_warnings():
        warnings.simplefilter("error", StepCapWarning)
        _flat(1.0, 200)  # the same cap given: quiet


@pytest.mark.parametrize("rule", ["estimate", "truth"])
def test_the_other_rules_never_end_not_confident(rule):
    df = run_episode(FLAT, start=(1.0, 1.0, 0.0), goal=(1.3, 1.0), seed=0, w_h=0.0,
                     planner="straight", n_particles=60, stop_on=rule, max_steps=200)
    assert df.attrs["termination"] == "goal"  # the paper's rules stop at the circle
    assert not df.approach.any()  # no terminal approach without the confident stop
    df = run_episode(FLAT, start=(1.0, 1.0, math.pi), goal=(1.3, 1.0), seed=0, w_h=0.0,
                     planner="straight", n_particles=60, stop_on=rule, max_steps=5)
    assert df.attrs["termination"] == "max_steps"


def test_run_episode_checks_the_rule():
    with pytest.raises(ValueError, match="stop_on"):
        run_episode(FLAT, start=(1.0, 1.0, 0.0), goal=(1.3, 1.0), seed=0, w_h=0.0,
                    stop_on="sure", max_steps=5)
    with pytest.raises(ValueError, match="arrival_confidence"):
        run_episode(FLAT, start=(1.0, 1.0, 0.0), goal=(1.3, 1.0), seed=0, w_h=0.0,
                    stop_on="confident", arrival_confidence=1.0, max_steps=5)
    with pytest.raises(ValueError, match="terminal_speeds"):
        run_episode(FLAT, start=(1.0, 1.0, 0.0), goal=(1.3, 1.0), seed=0, w_h=0.0,
                    stop_on="confident", terminal_speeds=(1.0, 0.0), max_steps=5)
