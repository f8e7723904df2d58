"""Keeping off the map's edge (magnav.planning.safety): the turning circles' slack by hand, a
recoverable pose really can circle on the map, the margin of the paper's motion noise."""

import math

import numpy as np
import pytest

from magnav.estimation.models import MotionModel
from magnav.planning.safety import edge_margin, recoverable, turn_slack

EXTENT = (0.0, 6.0, 0.0, 4.5)
RHO = 0.2 / math.radians(25.0)


def test_edge_margin_of_the_paper_noise():
    # 3 x 0.01 m x sqrt(pi / (25 deg/s x 0.1 s)) = 3 x 0.01 x sqrt(72)
    assert edge_margin((0.01, 0.01, math.radians(0.15)), math.radians(25.0), 0.1) == \
        pytest.approx(0.03 * math.sqrt(72.0))
    assert edge_margin((0.02, 0.02, 0.0), math.radians(25.0), 0.1, n_sigma=1.0) == \
        pytest.approx(0.02 * math.sqrt(72.0))
    # a per-axis noise: the mean of the two variances
    assert edge_margin((0.03, 0.04, 0.0), 1.0, 0.1, n_sigma=1.0) == pytest.approx(
        math.sqrt((0.03 ** 2 + 0.04 ** 2) / 2) * math.sqrt(math.pi / 0.1))


def test_turn_slack_by_hand():
    # in the middle heading east: circles centred at (3, 2.25 +- r); bounds x in [m + r,
    # 6 - m - r], y in [m + r, 4.5 - m - r]
    r, m = 0.5, 0.1
    s = turn_slack(3.0, 2.25, 0.0, r, EXTENT, m)
    # left circle centre (3, 2.75): min(3 - 0.6, 5.4 - 3, 2.75 - 0.6, 3.9 - 2.75) = 1.15
    assert s == pytest.approx(1.15)
    # 0.3 m from the east edge heading east: both circles' centres at x = 5.7 > 5.4
    assert turn_slack(5.7, 2.25, 0.0, r, EXTENT, m) == pytest.approx(5.4 - 5.7)
    # the same place heading north: the left circle's centre at x = 5.2
    assert turn_slack(5.7, 2.25, math.pi / 2, r, EXTENT, m) == pytest.approx(5.4 - 5.2)
    # a zero radius: the distance of the point itself from the shrunk map
    assert turn_slack(1.0, 0.3, 1.0, 0.0, EXTENT, 0.1) == pytest.approx(0.2)


def test_broadcast_and_bad_radius():
    x = np.array([3.0, 5.7, 5.7])
    th = np.array([0.0, 0.0, math.pi / 2])
    s = turn_slack(x, 2.25, th, 0.5, EXTENT, 0.1)
    assert s.shape == (3,)
    np.testing.assert_array_equal(recoverable(x, 2.25, th, 0.5, EXTENT, 0.1), s >= 0)
    assert recoverable(x, 2.25, th, 0.5, EXTENT, 0.1).tolist() == [True, False, True]
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="radius"):
            turn_slack(1.0, 1.0, 0.0, bad, EXTENT)


def test_a_recoverable_pose_can_circle_on_the_map_forever():
    motion = MotionModel()
    rng = np.random.default_rng(0)
    om = math.radians(25.0)
    checked = 0
    for _ in range(300):
        pose = np.array([rng.uniform(0.0, 6.0), rng.uniform(0.0, 4.5), rng.uniform(-3.2, 3.2)])
        if not recoverable(*pose, RHO, EXTENT):
            continue
        # the better circle: the one with the larger slack
        nx, ny = -math.sin(pose[2]), math.cos(pose[2])
        slacks = [min(pose[0] + s * RHO * nx - RHO, 6.0 - RHO - pose[0] - s * RHO * nx,
                      pose[1] + s * RHO * ny - RHO, 4.5 - RHO - pose[1] - s * RHO * ny)
                  for s in (1.0, -1.0)]
        assert max(slacks) == pytest.approx(float(turn_slack(*pose, RHO, EXTENT)))
        side = 1.0 if slacks[0] >= slacks[1] else -1.0
        p = pose.copy()
        for _ in range(150):  # more than a full circle (144 steps)
            p = motion.mean(p, 0.2, side * om)
            assert -1e-9 <= p[0] <= 6.0 + 1e-9 and -1e-9 <= p[1] <= 4.5 + 1e-9
        checked += 1
    assert checked > 50
