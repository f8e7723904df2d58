"""The planner interface, the straight planner and the Gaussian belief tools."""

import math

import numpy as np
import pytest

from magnav.estimation.information import episode_pcrb, mse_bound_ratio, pcrb, position_det
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_DEFAULTS
from magnav.planning.base import PLANNERS, make_planner
from magnav.planning.eer import EERPlanner
from magnav.planning.gaussian import (
    apply_transfer,
    belief_moments,
    chain_transfer,
    propagate,
    step_information,
    step_transfer,
)
from magnav.planning.receding import RecedingPlanner
from magnav.planning.roadmap import RoadmapPlanner
from magnav.planning.straight import StraightPlanner
from magnav.sim.episode import run_episode
from magnav.sim.metrics import summarize_episode

FIELD = gaussian_peak_map(resolution=0.1)
STD = (0.01, 0.01, math.radians(0.15))


def _cloud(x, y, th, n=50, seed=0):
    rng = np.random.default_rng(seed)
    p = np.column_stack([x + 0.01 * rng.standard_normal(n), y + 0.01 * rng.standard_normal(n),
                         th + 0.01 * rng.standard_normal(n)])
    return p, np.full(n, 1.0 / n)


def test_registry_builds_every_planner():
    cfg = dict(PAPER_DEFAULTS)
    kinds = {"eer": EERPlanner, "straight": StraightPlanner, "roadmap": RoadmapPlanner,
             "receding": RecedingPlanner}
    assert set(PLANNERS) == set(kinds)
    for name, cls in kinds.items():
        assert isinstance(make_planner(name, FIELD, cfg), cls)
    assert make_planner("roadmap", FIELD, {**cfg, "planner_weight": 2.0}).lam == 2.0
    with pytest.raises(ValueError, match="'nope'"):
        make_planner("nope", FIELD, cfg)
    with pytest.raises(ValueError, match="plan"):
        make_planner(object(), FIELD, cfg)


def test_user_planner_object_runs_and_is_recorded():
    class Left(StraightPlanner):
        name = "left"
        resets = 0

        def reset(self):
            Left.resets += 1

        def params(self):
            return {"k": 1}

        def _costs(self, mean, cov, goal):
            return -self.omegas, np.zeros(self.omegas.size)

    df = run_episode(FIELD, w_h=0.0, seed=0, planner=Left(FIELD), n_particles=30, max_steps=5)
    assert Left.resets == 1
    assert df.attrs["planner"] == "left" and df.attrs["planner_params"] == {"k": 1}
    assert np.allclose(df.omega, math.radians(25.0))
    assert summarize_episode(df)["planner"] == "left"


def test_straight_turns_toward_the_goal():
    p, w = _cloud(1.0, 1.0, 0.0)
    pl = StraightPlanner(FIELD)
    for goal, want in (((1.0, 3.0), 25.0), ((1.0, 0.2), -25.0), ((5.0, 1.0), None)):
        r = pl.plan(p, w, goal, rng=np.random.default_rng(0), w_h=3.0)
        if want is None:  # goal dead ahead: the smallest turn
            assert abs(math.degrees(r.omega)) == 5.0
        else:
            assert math.degrees(r.omega) == want
        assert len(r.table) == 6 and r.table.chosen.sum() == 1


def test_belief_moments_wraps_heading():
    p = np.array([[0.0, 0.0, math.pi - 0.1], [2.0, 0.0, -math.pi + 0.1]])
    mean, cov = belief_moments(p, np.array([0.5, 0.5]))
    assert mean[0] == pytest.approx(1.0)
    assert abs(abs(mean[2]) - math.pi) < 1e-9
    assert cov[2, 2] == pytest.approx(0.01, rel=1e-6)
    assert cov[0, 0] == pytest.approx(1.0, rel=1e-6)


def _trajectory(k=40, omega=0.2):
    s = [np.array([1.0, 1.5, 0.3])]
    for _ in range(k):
        x, y, th = s[-1]
        s.append(np.array([x + 0.02 * math.cos(th), y + 0.02 * math.sin(th), th + omega * 0.1]))
    return np.array(s), np.column_stack([np.full(k, 0.2), np.full(k, omega)])


def test_propagate_equals_the_bound_recursion():
    states, controls = _trajectory()
    P0 = np.diag([0.01, 0.02, 0.003])
    ref = pcrb(FIELD, states, controls, init_std=np.sqrt(np.diag(P0)), motion_std=STD,
               sigma=150.0, dt=0.1)
    gx, gy = FIELD.gradient(states[1:, 0], states[1:, 1])
    ld, P = propagate(P0, states[None, :-1, 2], np.stack([gx, gy], -1)[None], v=0.2, dt=0.1,
                      motion_std=STD, sigma=150.0)
    assert np.allclose(P[0], ref[-1], rtol=1e-9, atol=1e-15)
    assert np.allclose(ld[0], np.log(position_det(ref)), rtol=1e-9)
    # the covariance transfer of the same steps gives the same covariance from any start
    st = step_transfer(states[:-1, 2], np.stack([gx, gy], -1), v=0.2, dt=0.1, motion_std=STD,
                       sigma=150.0)
    assert np.allclose(apply_transfer(chain_transfer(st), P0), ref[-1], rtol=1e-6, atol=1e-14)


def test_step_information_is_the_gaussian_mutual_information():
    mean, cov = np.array([2.5, 1.2, 0.4]), np.diag([0.01, 0.02, 0.001])
    om = np.deg2rad(np.array([-25.0, 5.0, 25.0]))
    got = step_information(FIELD, mean, cov, v=0.2, omegas=om, dt=0.1, motion_std=STD,
                           sigma=150.0)
    F = np.eye(3)
    F[0, 2], F[1, 2] = -0.02 * math.sin(0.4), 0.02 * math.cos(0.4)
    Pm = F @ cov @ F.T + np.diag(np.square(STD))
    for j, w in enumerate(om):
        x, y = 2.5 + 0.02 * math.cos(0.4 + w * 0.1), 1.2 + 0.02 * math.sin(0.4 + w * 0.1)
        H = np.array([*np.ravel(FIELD.gradient(x, y)), 0.0])[None]
        Pp = Pm - Pm @ H.T @ H @ Pm / (H @ Pm @ H.T + 150.0**2)
        assert got[j] == pytest.approx(0.5 * math.log2(np.linalg.det(Pm) / np.linalg.det(Pp)))


def test_episode_frame_has_the_bound_and_the_ratio():
    df = run_episode(FIELD, w_h=0.0, seed=2, planner="straight", n_particles=40, max_steps=20)
    b = episode_pcrb(FIELD, df)
    assert np.allclose(df.pcrb_det, position_det(b))
    assert np.allclose(df.pcrb_trace, b[:, 0, 0] + b[:, 1, 1])
    assert summarize_episode(df)["mse_pcrb_ratio"] == pytest.approx(mse_bound_ratio(df, b))
    flat = GridMap(FIELD.x, FIELD.y, np.full(FIELD.values.shape, 25000.0))
    df = run_episode(flat, w_h=0.0, seed=2, planner="straight", n_particles=40, max_steps=3)
    assert df.attrs["planner"] == "straight"
