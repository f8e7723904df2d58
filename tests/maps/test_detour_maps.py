"""The detour maps (magnav.maps.detour_maps): reproducible per seed, every anomaly at least three
widths beside the start-goal line and the first beside the goal, the line itself on nearly flat
ground; ``load_field("detour:<seed>")``."""

import numpy as np
import pytest

from magnav.io.datasets import FIELD_SPECS, load_field
from magnav.maps.detour_maps import DETOUR_EXTENT, detour_anomaly_map, detour_parameters
from magnav.params import PAPER_GOAL, PAPER_START, SYNTHETIC_BASE_NT

SEEDS = range(12)
S, G = np.asarray(PAPER_START, dtype=float), np.asarray(PAPER_GOAL, dtype=float)
U = (G - S) / np.hypot(*(G - S))
NORMAL = np.array([-U[1], U[0]])


def _along_and_lateral(centres):
    rel = centres - S
    return rel @ U, rel @ NORMAL


@pytest.mark.parametrize("seed", SEEDS)
def test_reproducible_per_seed(seed):
    a, b = detour_parameters(seed), detour_parameters(seed)
    np.testing.assert_array_equal(a, b)
    m1, m2 = detour_anomaly_map(seed), detour_anomaly_map(seed)
    np.testing.assert_array_equal(m1.values, m2.values)
    other = detour_parameters(seed + 100)
    assert a.shape != other.shape or not np.array_equal(a, other)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_anomalies_lie_beside_the_line_the_first_beside_the_goal(seed):
    p = detour_parameters(seed)
    assert 2 <= len(p) <= 4 and p.shape[1] == 4
    along, lateral = _along_and_lateral(p[:, :2])
    width = p[:, 3]
    assert (width > 0).all() and (np.abs(p[:, 2]) >= 1000.0).all()
    assert (np.abs(lateral) >= 3.0 * width - 1e-12).all()  # at least three widths away
    length = np.hypot(*(G - S))
    assert (along > 0.0).all() and (along < length + 0.5).all()  # beside the segment
    # the first within the last metre before the goal; the others before it
    assert length - 1.0 <= along[0] <= length + 0.5
    assert np.abs(along[0] - length) <= np.abs(along[1:] - length).min()
    x0, x1, y0, y1 = DETOUR_EXTENT
    assert ((p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)).all()


@pytest.mark.parametrize("seed", SEEDS)
def test_the_line_is_on_nearly_flat_ground(seed):
    f = detour_anomaly_map(seed)
    t = np.linspace(0.0, 1.0, 401)[:, None]
    line = S + t * (G - S)
    gx, gy = f.gradient(line[:, 0], line[:, 1])
    on_line = np.hypot(gx, gy).max()
    xx, yy = np.meshgrid(f.x, f.y)
    ax, ay = f.gradient(xx.ravel(), yy.ravel())
    peak = np.hypot(ax, ay).max()
    assert on_line < 0.1 * peak
    # the anomalies' own peak gradient, |a| / (r sqrt(e)), is where the map's is
    p = detour_parameters(seed)
    assert peak == pytest.approx((np.abs(p[:, 2]) / p[:, 3] * np.exp(-0.5)).max(), rel=0.5)
    # the base field away from the anomalies
    assert f(0.05, 0.05) == pytest.approx(SYNTHETIC_BASE_NT, abs=1.0)
    assert f.extent == DETOUR_EXTENT


def test_load_field_and_bad_seeds():
    assert "detour:<seed>" in FIELD_SPECS
    np.testing.assert_array_equal(load_field("detour:3").values, detour_anomaly_map(3).values)
    assert load_field("detour:3", method="cubic").method == "cubic"
    for spec in ("detour:x", "detour:-1", "detour:"):
        with pytest.raises(ValueError, match="detour:"):
            load_field(spec)
    for seed in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="seed"):
            detour_parameters(seed)
