"""Saving figures byte-reproducibly with their parameters (magnav.viz.figures)."""

import hashlib

import matplotlib.pyplot as plt
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.viz.figures import format_params, save_figure
from magnav.viz.plotting import plot_map, plot_trajectory, wh_colors
from magnav.viz.schematic import plot_frames_schematic
from tests.helpers import fake_episode


def _figure():
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3), layout="constrained")
    plot_frames_schematic(a)
    plot_map(b, gaussian_peak_map(resolution=0.1))
    plot_trajectory(b, fake_episode(), label="w_h=5", color=wh_colors([5])[5], ellipses_every=10)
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


def test_formatmagnavjl_tl_params():
    s = format_params({"seed": 0, "sigma": 1.0, "dt": 0.1, "start": (0.5, 2.25),
                       "results_dir": "/tmp", "ok": True})
    assert s == "seed=0, sigma=1, dt=0.1, start=(0.5, 2.25), ok=True"
