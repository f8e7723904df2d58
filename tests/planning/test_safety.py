"""magnav.planning.safety: turning circles inside the map, the edge margin of the motion noise."""

import math

import numpy as np
import pytest

from magnav.planning.safety import edge_margin, recoverable, turn_slack

EXTENT = (0.0, 6.0, 0.0, 4.5)


def test_slack_is_the_better_circles_distance_from_the_shrunk_bounds_by_hand():
    # heading +x at (5.5, 2.25), radius 0.23: circles centred at (5.5, 2.48) and (5.5, 2.02);
    # the x bound is 6 - 0.1 - 0.23 = 5.67, so both have slack 0.17 (y is far from its bounds)
    s = turn_slack(5.5, 2.25, 0.0, 0.23, EXTENT, 0.1)
    assert s == pytest.approx(0.17)
    # radius 0.46: bound 5.44 < 5.5: not recoverable, by 0.06
    assert turn_slack(5.5, 2.25, 0.0, 0.46, EXTENT, 0.1) == pytest.approx(-0.06)
    assert not recoverable(5.5, 2.25, 0.0, 0.46, EXTENT, 0.1)
    # heading +y near the right edge: the left circle (centre x - r) fits, the right does not
    s = turn_slack(5.6, 2.25, math.pi / 2, 0.3, EXTENT, 0.0)
    assert s == pytest.approx(min(5.3 - 0.3, 6.0 - 0.3 - 5.3, 2.25 - 0.3, 4.5 - 0.3 - 2.25))


def test_a_circle_that_fits_keeps_every_point_of_it_on_the_map():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 6, 400), rng.uniform(0, 4.5, 400)
    th = rng.uniform(-math.pi, math.pi, 400)
    r = 0.46
    ok = recoverable(x, y, th, r, EXTENT, 0.0)
    assert 0 < ok.sum() < ok.size
    phi = np.linspace(0, 2 * math.pi, 73)
    for xi, yi, ti in zip(x[ok], y[ok], th[ok], strict=True):
        best = False
        for side in (1.0, -1.0):  # the circle the slack vouches for holds every point
            cx, cy = xi - side * r * math.sin(ti), yi + side * r * math.cos(ti)
            px, py = cx + r * np.cos(phi), cy + r * np.sin(phi)
            best |= bool(((px >= -1e-12) & (px <= 6 + 1e-12) & (py >= -1e-12)
                          & (py <= 4.5 + 1e-12)).all())
        assert best


def test_edge_margin_is_three_sigma_of_the_half_turn_random_walk():
    # paper: 0.01 m per step, 25 deg/s, 10 Hz: pi / (0.436 * 0.1) = 72 steps, 3 * 0.01 * sqrt(72)
    m = edge_margin((0.01, 0.01, math.radians(0.15)), math.radians(25.0), 0.1)
    assert m == pytest.approx(3 * 0.01 * math.sqrt(math.pi / (math.radians(25.0) * 0.1)))
    assert 0.24 < m < 0.26
    assert edge_margin((0.02, 0.02, 0.0), math.radians(25.0), 0.1) == pytest.approx(2 * m)


def test_bad_radius_is_refused():
    with pytest.raises(ValueError, match="radius"):
        turn_slack(1.0, 1.0, 0.0, -0.1, EXTENT)
    with pytest.raises(ValueError, match="radius"):
        turn_slack(1.0, 1.0, 0.0, float("nan"), EXTENT)
