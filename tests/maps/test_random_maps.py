"""Seeded random anomaly maps and the map names of load_field."""

import numpy as np
import pytest

from magnav.io.datasets import load_field
from magnav.maps.random_maps import anomaly_parameters, random_anomaly_map


def test_same_seed_same_map_and_the_formula():
    a, b, c = random_anomaly_map(4), random_anomaly_map(4), random_anomaly_map(5)
    assert np.array_equal(a.values, b.values) and not np.array_equal(a.values, c.values)
    par = anomaly_parameters(4)
    assert 2 <= len(par) <= 4
    assert np.all((np.abs(par[:, 2]) >= 300) & (np.abs(par[:, 2]) <= 1500))
    assert np.all((par[:, 3] >= 0.4) & (par[:, 3] <= 1.2))
    # independent evaluation at a node
    x, y = a.x[17], a.y[9]
    want = 25000.0 + sum(s * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * r * r))
                         for cx, cy, s, r in par)
    assert a.values[9, 17] == pytest.approx(want, rel=1e-12)
    assert np.array_equal(load_field("random:4").values, a.values)


def test_signs_vary_over_seeds():
    signs = np.concatenate([np.sign(anomaly_parameters(s)[:, 2]) for s in range(10)])
    assert (signs > 0).any() and (signs < 0).any()


def test_random_field_kind():
    f = random_anomaly_map(1, kind="field", amplitude=(100.0, 400.0), corr_length=0.5)
    assert f.values.std() == pytest.approx(400.0, rel=1e-9)
    assert f.values.mean() == pytest.approx(25000.0, abs=1e-6)
    # correlated: neighbouring nodes 0.1 m apart are far more alike than the field's spread
    assert np.abs(np.diff(f.values, axis=1)).mean() < 0.3 * 400.0


def test_bad_input_raises():
    with pytest.raises(ValueError, match="kind"):
        random_anomaly_map(1, kind="x")
    with pytest.raises(ValueError, match="seed"):
        random_anomaly_map(-1)
    with pytest.raises(ValueError, match="amplitude"):
        random_anomaly_map(1, amplitude=(5.0, 1.0))
    with pytest.raises(ValueError, match="whole number"):
        random_anomaly_map(1, resolution=0.07)
    with pytest.raises(ValueError, match="random:"):
        load_field("random:x")


def test_magnavjl_map():
    f = load_field("magnavjl")
    # projected onto a transverse Mercator, trimmed to the inscribed rectangle (magnavjl_map)
    assert f.shape == (99, 99)
    assert f.dx == pytest.approx(865.47, abs=0.01) and f.dy == pytest.approx(1110.17, abs=0.01)
    assert -600 < f.values.min() < -580 and 900 < f.values.max() < 950
