"""The terminal approach (magnav.planning.terminal): the speed rule against turning circles
built by hand, the heading choice, when it engages, keeping off the map's edge, bad input."""

import math

import numpy as np
import pytest

from magnav.estimation.models import MotionModel
from magnav.planning.terminal import TerminalApproach

RHO = 0.2 / math.radians(25.0)  # turn radius at the paper's 0.2 m/s and 25 deg/s: 0.458 m
OMEGAS = np.radians([-25.0, -15.0, -5.0, 5.0, 15.0, 25.0])


def test_defaults():
    t = TerminalApproach()
    assert t.turn_radius == pytest.approx(RHO)
    assert t.radius == pytest.approx(2.0 * RHO)
    np.testing.assert_allclose(t.speeds, [1.0, 0.5, 0.25])
    np.testing.assert_allclose(t.omegas, OMEGAS)
    assert t.params() == {"speeds": [1.0, 0.5, 0.25], "radius": pytest.approx(2.0 * RHO)}
    # the speeds are tried fastest first, in whatever order they are given
    np.testing.assert_allclose(TerminalApproach(speeds=(0.25, 1.0, 0.5)).speeds,
                               [1.0, 0.5, 0.25])


def _inside_a_circle(pose, goal, r):
    """Whether ``goal`` lies strictly inside one of the two turning circles of radius r."""
    x, y, th = pose
    nx, ny = -math.sin(th), math.cos(th)
    return min(math.hypot(goal[0] - (x + s * r * nx), goal[1] - (y + s * r * ny))
               for s in (1.0, -1.0)) < r


@pytest.mark.parametrize(("goal", "fraction"), [
    ((1.0, 0.0), 1.0),      # dead ahead, far: full speed
    ((0.05, 0.0), 1.0),     # dead ahead, close: the circles are tangent there
    ((-0.3, 0.0), 1.0),     # straight behind: outside both circles (turn round, come back)
    ((0.0, 0.5), 0.5),      # abeam at 0.5 m: inside the 0.46 m circle, outside the 0.23 m one
    ((0.0, -0.3), 0.25),    # abeam at 0.3 m on the right: only the 0.115 m circle leaves it
    ((-0.05, 0.1), 0.25),   # just behind and close: inside every circle, the slowest
    ((-0.02, -0.05), 0.25),
])
def test_speed_is_the_fastest_whose_circles_leave_the_goal_outside(goal, fraction):
    t = TerminalApproach()
    pose = (0.0, 0.0, 0.0)
    assert t.speed(np.array(pose), goal) == pytest.approx(fraction * 0.2)
    # the same by the circles built here
    fastest = next((f for f in (1.0, 0.5, 0.25) if not _inside_a_circle(pose, goal, f * RHO)),
                   0.25)
    assert fastest == fraction


def test_speed_rule_turns_with_the_pose():
    """The circles are tangent to the heading: rotate and move the whole case, same speed."""
    t = TerminalApproach()
    rng = np.random.default_rng(0)
    for _ in range(200):
        th = rng.uniform(-math.pi, math.pi)
        origin = rng.uniform(-2.0, 2.0, 2)
        local = rng.uniform(-1.0, 1.0, 2)
        c, s = math.cos(th), math.sin(th)
        goal = origin + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        want = t.speed(np.array([0.0, 0.0, 0.0]), local)
        assert t.speed(np.array([*origin, th]), goal) == pytest.approx(want)
        pose = (*origin, th)
        fastest = next((f for f in (1.0, 0.5, 0.25) if not _inside_a_circle(pose, goal,
                                                                             f * RHO)), 0.25)
        assert want == pytest.approx(0.2 * fastest)


@pytest.mark.parametrize(("goal", "omega_deg"), [
    ((1.0, 0.005), 5.0),     # slightly left: bearing 0.29 deg, 5 deg/s turns by 0.5 deg
    ((1.0, -0.005), -5.0),
    ((0.2, 0.3), 25.0),      # far to the left: the sharpest left turn
    ((0.2, -0.3), -25.0),
    ((1.0, 0.02), 15.0),     # bearing 1.15 deg: 15 deg/s (1.5) is closer than 5 (0.5)
])
def test_heading_choice_points_closest_to_the_bearing(goal, omega_deg):
    t = TerminalApproach()
    mean = np.array([0.0, 0.0, 0.0])
    r = t.plan(mean, goal)
    assert math.degrees(r.omega) == pytest.approx(omega_deg)
    bearing = math.atan2(goal[1], goal[0])
    np.testing.assert_allclose(r.cost, np.abs(bearing - OMEGAS * 0.1), atol=1e-15)
    np.testing.assert_allclose(r.d, math.hypot(*goal))
    assert np.isnan(r.eer) and np.isnan(r.eers).all() and r.index == int(np.argmin(r.cost))
    assert r.v == pytest.approx(t.speed(mean, goal))


def test_heading_error_is_wrapped():
    """A goal just behind, heading almost pi: the error of each turn rate is wrapped, so the
    turn towards the shorter side wins."""
    t = TerminalApproach()
    mean = np.array([0.0, 0.0, math.pi - 0.01])  # facing west, a hair to the north
    r = t.plan(mean, (-1.0, -0.01))               # the goal west, a hair to the south
    assert (r.cost <= math.pi).all()
    assert r.omega > 0  # turning left (through pi) is the short way round


def test_engaged_within_the_radius_of_the_estimate():
    t = TerminalApproach()
    goal = (1.0, 1.0)
    assert t.engaged(np.array([1.0 + 0.9, 1.0, 3.0]), goal)       # 0.9 < 0.917
    assert not t.engaged(np.array([1.0, 1.0 + 0.95, 0.0]), goal)
    assert t.engaged(np.array([1.0, 1.0, 0.0]), goal)
    small = TerminalApproach(radius=0.25)
    assert small.radius == 0.25
    assert small.engaged(np.array([1.2, 1.0, 0.0]), goal)
    assert not small.engaged(np.array([1.0, 1.25, 0.0]), goal)   # on the circle: not within
    # the default radius scales with the cruise speed (twice the turn radius)
    assert TerminalApproach(v=0.4).radius == pytest.approx(4.0 * RHO)


# ------------------------------------------------------------------ the map's edge
EXTENT = (0.0, 3.0, 0.0, 2.0)
MOTION = MotionModel()


def _drive(t, pose, goal, steps=300):
    """The nominal (noise-free) path of the approach from ``pose``: (steps + 1, 3)."""
    p = np.array(pose, dtype=float)
    out = [p.copy()]
    for _ in range(steps):
        r = t.plan(p, goal)
        p = MOTION.mean(p, r.v, r.omega)
        out.append(p.copy())
    return np.array(out)


def _off(path, margin=0.0):
    x0, x1, y0, y1 = EXTENT
    return bool(((path[:, 0] < x0 + margin) | (path[:, 0] > x1 - margin)
                 | (path[:, 1] < y0 + margin) | (path[:, 1] > y1 - margin)).any())


#: Goals near an edge or a corner, approached from inside: without the map the approach swings
#: off it when it turns back through the goal.
EDGE_CASES = [((2.92, 1.0), (2.3, 1.0, 0.0)), ((2.9, 1.9), (2.3, 1.3, 0.8)),
              ((0.1, 0.1), (0.8, 0.6, -2.5))]


@pytest.mark.parametrize(("goal", "pose"), EDGE_CASES)
def test_the_approach_keeps_off_the_map_edge(goal, pose):
    free = _drive(TerminalApproach(), pose, goal)
    assert _off(free), "the case does not test the edge"
    kept = _drive(TerminalApproach(extent=EXTENT), pose, goal)
    assert not _off(kept, margin=0.05)  # inside, with most of the 0.1 m margin to spare


def test_the_edge_check_does_not_stop_an_approach_that_has_room():
    goal, pose = (2.85, 1.0), (2.3, 1.0, 0.0)  # 0.15 m from the edge: room to pass through it
    kept = _drive(TerminalApproach(extent=EXTENT), pose, goal)
    assert not _off(kept)
    d = np.hypot(kept[:, 0] - goal[0], kept[:, 1] - goal[1])
    assert (d < 0.05).sum() >= 10  # it passes through the goal's centre, again and again
    # in the middle of the map the extent changes nothing
    mid = ((1.5, 1.0), (0.9, 0.7, 0.3))
    np.testing.assert_array_equal(_drive(TerminalApproach(extent=EXTENT), mid[1], mid[0], 120),
                                  _drive(TerminalApproach(), mid[1], mid[0], 120))


def test_the_approach_passes_through_the_centre_and_comes_back():
    """Away from any edge: through the goal at cruise speed, then loops back at a slower
    speed and passes again (it cannot hold a point)."""
    goal = (1.5, 1.0)
    path = _drive(TerminalApproach(), (0.8, 1.0, 0.0), goal, steps=400)
    d = np.hypot(path[:, 0] - goal[0], path[:, 1] - goal[1])
    close = np.flatnonzero(d < 0.03)
    assert close.size and close[0] < 40  # straight through first
    assert (np.diff(close) > 20).any()   # and back again after a loop
    assert d[close[0]:].max() < 2 * RHO  # the loops stay near the goal


@pytest.mark.parametrize(("kw", "match"), [
    ({"speeds": (1.0, 0.0)}, "terminal_speeds"), ({"speeds": (1.5,)}, "terminal_speeds"),
    ({"speeds": ()}, "terminal_speeds"), ({"radius": 0.0}, "terminal_radius"),
    ({"radius": float("inf")}, "terminal_radius"), ({"omegas_deg": (0.0,)}, "omegas_deg"),
    ({"omegas_deg": ()}, "omegas_deg"), ({"omegas_deg": (5.0, float("nan"))}, "omegas_deg"),
])
def test_bad_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        TerminalApproach(**kw)
