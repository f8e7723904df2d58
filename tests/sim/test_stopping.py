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
from magnav.sim.episode import StepCapWarning, run_episode
from magnav.sim.loop import default_max_steps
from magnav.sim.stopping import CLAIM_Z, STOP_RULES, TERMINATIONS, StopRule, claim_bound
from tests.helpers import FLAT_START, default_cap_goal, estimate_within, flat_map, flat_run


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


def test_the_claim_waits_for_the_top_of_the_pass():
    """A confident claim is made once P_goal has stopped rising (P_k <= P_k-1), not at the
    first step over the threshold (the tolerance circle's edge)."""
    conf = StopRule("confident", 0.15, 0.95)
    g = (1.0, 1.0)
    assert not conf.arrived(g, g, g, p_goal=0.99, ess=math.inf, p_before=0.98)  # still rising
    assert conf.arrived(g, g, g, p_goal=0.99, ess=math.inf, p_before=0.99)
    assert conf.arrived(g, g, g, p_goal=0.99, ess=math.inf, p_before=0.995)
    assert conf.arrived(g, g, g, p_goal=0.99, ess=math.inf)  # no previous step given
    assert not conf.arrived(g, g, g, p_goal=0.9, ess=math.inf, p_before=0.99)  # past, too low
    # the paper's rules do not look at P_goal at all
    assert StopRule("estimate", 0.15).arrived(g, g, g, p_goal=0.0, ess=1.0, p_before=1.0)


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
    return [_lab(seed, max_steps=600) for seed in range(5)]


def _claims(df, confidence=0.95):
    """Whether each step's belief supports the claim (module docstring of magnav.sim.stopping):
    the lower bound reaches the confidence, at the top of the pass (P_goal no longer rising;
    nothing before the first step)."""
    p, ess = df.p_goal.to_numpy(), df.ess.to_numpy()
    bound = np.array([claim_bound(a, e) for a, e in zip(p, ess, strict=True)])
    before = np.concatenate([[0.0], p[:-1]])
    return (bound >= confidence) & (p <= before)


def test_a_confident_run_claims_the_goal_at_its_first_confident_step(lab_runs):
    arrived = [df for df in lab_runs if df.attrs["termination"] == "goal"]
    assert len(arrived) >= 3
    for df in lab_runs:
        claims = _claims(df)
        if df.attrs["termination"] == "goal":
            assert df.attrs["stopped_at_goal"]
            assert claims[-1], "stopped with 'goal' below the confidence"
            assert claim_bound(df.p_goal.iloc[-1], df.ess.iloc[-1]) >= 0.95
            assert not claims[:-1].any(), "ran on after the belief was confident"
            assert df.attrs["arrival_probability"] == df.p_goal.iloc[-1] >= 0.95
        else:  # never "goal" without the confidence
            assert df.attrs["termination"] in ("not_confident", "max_steps", "left_map")
            assert not claims.any()
    for df in arrived:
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
    for df in (d for d in lab_runs if d.attrs["termination"] == "goal"):
        first = _first_within(df)
        assert first is not None and first < len(df) - 1
    paper = _lab(0, stop_on="estimate")
    assert paper.attrs["termination"] == "goal" and len(paper) == _first_within(paper) + 1


FLAT = flat_map()
_flat = flat_run


@pytest.mark.parametrize(("d", "cap"), [(0.3, 14), (0.3, 30), (0.3, 95), (0.6, 14), (0.6, 30),
                                        (1.0, 30), (1.0, 95)])
def test_a_run_that_never_gets_confident_ends_at_the_cap(d, cap):
    df = _flat(d, cap)
    assert len(df) == cap
    assert (df.p_goal < 0.95).all()
    assert df.attrs["termination"] == ("not_confident" if estimate_within(df)[-1]
                                       else "max_steps")
    assert not df.attrs["stopped_at_goal"]


def test_both_cap_terminations_occur():
    """One run, cut at a step whose estimate is within the tolerance and at one outside it (a
    shorter cap gives the same steps: the planners do not know the cap)."""
    long = _flat(0.6, 300)
    within = estimate_within(long)
    assert within.any() and not within.all()
    k_in, k_out = int(np.argmax(within)) + 1, int(np.argmin(within[30:])) + 31
    assert not within[k_out - 1]
    a, b = _flat(0.6, k_in), _flat(0.6, k_out)
    np.testing.assert_array_equal(a.x_est, long.x_est[:k_in])
    assert (a.attrs["termination"], b.attrs["termination"]) == ("not_confident", "max_steps")


@pytest.mark.parametrize("within", [True, False])
def test_the_default_cap_warns_with_the_reason(within):
    d = default_cap_goal(within)
    cap = default_max_steps(FLAT_START, (FLAT_START[0] + d, 1.0), 0.2, 0.1)
    why = (r"at the goal without the confidence to claim it \(p_goal 0\.\d{3} < 0\.95\)"
           if within else "without reaching the goal")
    with pytest.warns(StepCapWarning, match=f"max_steps={cap} {why}"):
        df = _flat(d, None)
    assert df.attrs["termination"] == ("not_confident" if within else "max_steps")
    assert len(df) == cap
    with warnings.catch_warnings():
        warnings.simplefilter("error", StepCapWarning)
        _flat(d, cap)  # the same cap given: quiet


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
