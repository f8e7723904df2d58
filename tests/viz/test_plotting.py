"""Tests for magnav.viz.plotting: reproducible saving, name rule, ellipses, trajectories."""


import matplotlib.pyplot as plt
import numpy as np
import pytest

from magnav.estimation.information import information_summary
from magnav.maps.synthetic import gaussian_peak_map
from magnav.viz.plotting import (
    WH_PALETTE,
    covariance_ellipse,
    plot_information_map,
    plot_map,
    plot_trajectory,
    wh_colors,
)
from tests.helpers import fake_episode


def test_covariance_ellipse_axes_and_angle():
    fig, ax = plt.subplots()
    th = np.deg2rad(30.0)
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    cov = R @ np.diag([4.0, 1.0]) @ R.T
    e = covariance_ellipse(ax, (1.0, 2.0), cov, nsigma=2.0)
    assert e.center == pytest.approx((1.0, 2.0))
    assert e.width == pytest.approx(8.0) and e.height == pytest.approx(4.0)
    assert (e.angle % 180.0) == pytest.approx(30.0)
    assert e in ax.patches
    with pytest.raises(ValueError):
        covariance_ellipse(ax, (0, 0), np.eye(3))
    plt.close(fig)


def test_plot_trajectory_artists():
    fig, ax = plt.subplots()
    out = plot_trajectory(ax, fake_episode(41), label="a", ellipses_every=10)
    assert out["truth"].get_linestyle() == "-" and out["estimate"].get_linestyle() == "--"
    assert len(out["ellipses"]) == 5  # rows 0, 10, 20, 30, 40
    assert len(out["markers"]) == 2
    bare = plot_trajectory(ax, fake_episode(41), estimate=False, ellipses_every=20, lw=1.6,
                           markers=False, ellipse_kw={"edgecolor": "red", "lw": 1.0})
    assert bare["markers"] == [] and bare["estimate"] is None
    assert bare["truth"].get_linewidth() == 1.6
    assert all(e.get_linewidth() == 1.0 and e.get_edgecolor()[:3] == (1.0, 0.0, 0.0)
               for e in bare["ellipses"])
    plt.close(fig)


def test_plot_map_returns_mappable():
    fig, ax = plt.subplots()
    m = gaussian_peak_map(resolution=0.25)
    mappable = plot_map(ax, m)
    assert mappable.get_array().size == m.values.size
    assert ax.get_aspect() == 1.0
    plt.close(fig)


def test_wh_colors_fixed():
    c = wh_colors([0, 0.5, 1, 5, 10])
    assert c == {0: WH_PALETTE[0.0], 0.5: WH_PALETTE[0.5], 1: WH_PALETTE[1.0],
                 5: WH_PALETTE[5.0], 10: WH_PALETTE[10.0]}
    assert wh_colors([5, 0])[5] == c[5]
    extra = wh_colors([2.0, 0])
    assert extra[2.0] not in WH_PALETTE.values()


SIGMA = 150.0


def test_plot_information_map_draws_the_crlb():
    f = gaussian_peak_map(resolution=0.25)
    fig, ax = plt.subplots()
    m = plot_information_map(ax, f, SIGMA)
    np.testing.assert_allclose(np.asarray(m.get_array()).reshape(f.shape),
                               information_summary(f, SIGMA)["crlb_std_min"])
    assert fig.axes[-1].get_ylabel().endswith("[m]")
    with pytest.raises(ValueError, match="quantity"):
        plot_information_map(ax, f, SIGMA, quantity="nope")
    plt.close(fig)
