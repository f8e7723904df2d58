"""The paper's Fig. 2 schematic (magnav.viz.schematic.plot_frames_schematic)."""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.viz.schematic import plot_frames_schematic


@pytest.mark.parametrize("theta", [0.6, -1.0])
def test_robot_at_its_pose_rotated_by_its_heading(theta):
    fig, ax = plt.subplots()
    art = plot_frames_schematic(ax, pose=(2.0, 1.5, theta))
    body = art["robot"].get_xy()[:4]
    np.testing.assert_allclose(body.mean(axis=0), [2.0, 1.5], atol=1e-12)  # centred on (x, y)
    front = 0.5 * (body[1] + body[2]) - (2.0, 1.5)  # the body's +x side
    assert math.atan2(front[1], front[0]) == pytest.approx(theta)
    arc = art["arc"]
    assert (arc.theta1, arc.theta2) == pytest.approx(sorted((0.0, math.degrees(theta))))
    x, y, w, h = art["workspace"].get_bbox().bounds
    assert (x, y, x + w, y + h) == pytest.approx((0.0, 0.0, 6.0, 4.5))
    labels = {t.get_text() for t in ax.texts}
    assert {r"$W$", r"$x_I$", r"$y_I$", r"$F_W$", r"$x_B$", r"$y_B$", r"$\theta$"} <= labels
    assert ax.get_xlabel() == "x [m]" and ax.get_aspect() == 1.0
    plt.close(fig)


def test_a_map_underneath_sets_the_workspace():
    field = gaussian_peak_map(resolution=0.25, x_range=(0.0, 4.0), y_range=(0.0, 3.0))
    fig, ax = plt.subplots()
    art = plot_frames_schematic(ax, field=field)
    x, y, w, h = art["workspace"].get_bbox().bounds
    assert (x + w, y + h) == pytest.approx((4.0, 3.0))
    assert len(ax.images) + len(ax.collections) >= 1  # the map is drawn
    assert len(fig.axes) == 1  # no colour bar
    plt.close(fig)
