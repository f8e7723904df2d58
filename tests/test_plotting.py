"""Tests for magnav.plotting: reproducible saving, name rule, ellipses, trajectories."""

import hashlib

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from magnav.maps import gaussian_peak_map
from magnav.plotting import (
    WH_PALETTE,
    covariance_ellipse,
    format_params,
    plot_frames_schematic,
    plot_map,
    plot_trajectory,
    save_figure,
    wh_colors,
)


def _episode(n=40):
    t = np.linspace(0.0, 1.0, n)
    df = pd.DataFrame({"t": t, "x": 0.5 + 5 * t, "y": 2.25 - np.sin(np.pi * t),
                       "x_est": 0.52 + 5 * t, "y_est": 2.2 - np.sin(np.pi * t),
                       "cov_xx": 0.02 + 0 * t, "cov_xy": 0.004 + 0 * t, "cov_yy": 0.01 + 0 * t})
    df.attrs.update(start=(0.5, 2.25), goal=(5.5, 2.25), seed=0)
    return df


def _figure():
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3), layout="constrained")
    plot_frames_schematic(a)
    plot_map(b, gaussian_peak_map(resolution=0.1))
    plot_trajectory(b, _episode(), label="w_h=5", color=wh_colors([5])[5], ellipses_every=10)
    return fig


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_save_figure_is_byte_reproducible(tmp_path):
    params = {"seed": 0, "N": 250, "M": 30, "w_h": (0, 0.5, 1, 5, 10), "results_dir": "/x"}
    hashes = []
    for run in range(2):
        fig = _figure()
        paths = save_figure(fig, tmp_path / str(run), "fig99a_repro_test", params=params)
        plt.close(fig)
        assert [p.name for p in paths] == ["fig99a_repro_test.pdf", "fig99a_repro_test.png"]
        assert all(p.parent.name == "figures" and p.stat().st_size > 0 for p in paths)
        hashes.append([_sha(p) for p in paths])
    assert hashes[0] == hashes[1]
    pdf = paths[0].read_bytes()
    assert b"CreationDate" not in pdf and b"seed=0, N=250" in pdf
    assert paths[1].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_caption_is_stamped_once(tmp_path):
    fig = _figure()
    save_figure(fig, tmp_path, "fig99_caption", params={"seed": 1})
    save_figure(fig, tmp_path, "fig99_caption", params={"seed": 2})
    caps = [t for t in fig.texts if t.get_gid() == "magnav-params-caption"]
    assert len(caps) == 1 and caps[0].get_text() == "seed=2"
    plt.close(fig)


@pytest.mark.parametrize("name", ["fig4_map", "fig04-map", "Fig04_map", "fig04_map.pdf",
                                  "fig04ab_map", "map", "bench-x", "fig04_"])
def test_bad_names_rejected(tmp_path, name):
    fig = plt.figure()
    with pytest.raises(ValueError, match="project rule"):
        save_figure(fig, tmp_path, name)
    plt.close(fig)
    assert not (tmp_path / "figures").exists()


@pytest.mark.parametrize("name", ["fig04_map", "fig04b_lab_map", "bench_filter_step"])
def test_good_names_accepted(tmp_path, name):
    fig = plt.figure()
    paths = save_figure(fig, tmp_path, name, formats=("png",))
    plt.close(fig)
    assert paths == [tmp_path / "figures" / f"{name}.png"]


def test_format_params():
    s = format_params({"seed": 0, "sigma": 1.0, "dt": 0.1, "start": (0.5, 2.25),
                       "results_dir": "/tmp", "ok": True})
    assert s == "seed=0, sigma=1, dt=0.1, start=(0.5, 2.25), ok=True"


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
    out = plot_trajectory(ax, _episode(41), label="a", ellipses_every=10)
    assert out["truth"].get_linestyle() == "-" and out["estimate"].get_linestyle() == "--"
    assert len(out["ellipses"]) == 5  # rows 0, 10, 20, 30, 40
    assert len(out["markers"]) == 2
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
