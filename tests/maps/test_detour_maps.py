"""The detour maps (magnav.maps.detour_maps): reproducible per seed, every dipole at least three
depths beside the start-goal line and the first beside the goal, each anomaly scaled to its
drawn peak with a positive and a negative lobe, the line itself on nearly flat ground;
``load_field("detour:<seed>")``."""

from functools import cache

import numpy as np
import pytest

from magnav.io.datasets import FIELD_SPECS, load_field
from magnav.maps.detour_maps import (
    DETOUR_EXTENT,
    detour_anomaly_map,
    detour_parameters,
    dipole_anomaly,
)
from magnav.params import PAPER_GOAL, PAPER_START, SYNTHETIC_BASE_NT

SEEDS = range(6)
S, G = np.asarray(PAPER_START, dtype=float), np.asarray(PAPER_GOAL, dtype=float)
LENGTH = float(np.hypot(*(G - S)))
U = (G - S) / LENGTH
NORMAL = np.array([-U[1], U[0]])


@cache
def _map(seed):
    return detour_anomaly_map(seed)


def _along_and_lateral(p):
    rel = p[:, :2] - S
    return rel @ U, rel @ NORMAL


@pytest.mark.parametrize("seed", SEEDS)
def test_reproducible_per_seed(seed):
    a, b = detour_parameters(seed), detour_parameters(seed)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(_map(seed).values, detour_anomaly_map(seed).values)
    other = detour_parameters(seed + 100)
    assert a.shape != other.shape or not np.array_equal(a, other)


@pytest.mark.parametrize("seed", range(20))
def test_the_dipoles_lie_beside_the_line_the_first_beside_the_goal(seed):
    p = detour_parameters(seed)
    assert 2 <= len(p) <= 4 and p.shape[1] == 6
    along, lateral = _along_and_lateral(p)
    depth, inc, dec, peak = p[:, 2], p[:, 3], p[:, 4], p[:, 5]
    assert ((depth >= 0.15) & (depth <= 0.2)).all()
    assert ((peak >= 1500.0) & (peak <= 2000.0)).all()
    assert ((inc >= -90.0) & (inc <= 90.0)).all() and ((dec >= -180.0) & (dec <= 180.0)).all()
    assert (np.abs(lateral) >= 3.0 * depth - 1e-12).all()  # at least three depths away
    assert (np.abs(lateral) <= 0.6 + 1e-12).all()
    # the first within 0.2 m (along the line) of the goal, the others well before it
    assert abs(along[0] - LENGTH) <= 0.2 + 1e-12
    assert ((along[1:] >= 0.2 * LENGTH - 1e-12) & (along[1:] <= LENGTH - 1.0 + 1e-12)).all()
    x0, x1, y0, y1 = DETOUR_EXTENT
    assert ((p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)).all()


@pytest.mark.parametrize("seed", SEEDS)
def test_the_map_is_the_base_plus_each_dipole_scaled_to_its_peak(seed):
    f = _map(seed)
    assert f.extent == DETOUR_EXTENT
    xx, yy = np.meshgrid(f.x, f.y)
    total = np.full(xx.shape, SYNTHETIC_BASE_NT)
    for d in detour_parameters(seed):
        a = dipole_anomaly(xx, yy, d)
        assert np.abs(a).max() == pytest.approx(d[5], rel=1e-12)
        # a dipole's total-field anomaly has a positive and a negative lobe
        assert a.min() < 0.0 < a.max()
        # and it is compact: negligible a metre away from the dipole
        far = np.hypot(xx - d[0], yy - d[1]) > 1.0
        assert np.abs(a[far]).max() < 0.02 * d[5]
        total += a
    np.testing.assert_allclose(f.values, total, rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_line_is_on_nearly_flat_ground(seed):
    f = _map(seed)
    t = np.linspace(0.0, 1.0, 501)[:, None]
    line = S + t * (G - S)
    gx, gy = f.gradient(line[:, 0], line[:, 1])
    on_line = np.hypot(gx, gy).max()
    xx, yy = np.meshgrid(f.x, f.y)
    ax, ay = f.gradient(xx.ravel(), yy.ravel())
    assert on_line < 0.05 * np.hypot(ax, ay).max()
    # the field on the line stays within a few per cent of the anomalies' peaks of the base
    peak = detour_parameters(seed)[:, 5].max()
    assert np.abs(f(line[:, 0], line[:, 1]) - SYNTHETIC_BASE_NT).max() < 0.1 * peak


def test_load_field_and_bad_seeds():
    assert "detour:<seed>" in FIELD_SPECS
    np.testing.assert_array_equal(load_field("detour:3").values, _map(3).values)
    assert load_field("detour:3", method="cubic").method == "cubic"
    for spec in ("detour:x", "detour:-1", "detour:"):
        with pytest.raises(ValueError, match="detour:"):
            load_field(spec)
    for seed in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="seed"):
            detour_parameters(seed)
