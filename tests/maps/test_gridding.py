"""Survey points to a grid (magnav.maps.gridding): node grids with gaps, scattered surveys."""


import numpy as np
import pytest

from magnav.maps.grid import GridMap
from magnav.maps.gridding import grid_from_points, grid_from_scattered


def test_scattered_survey():
    rng = np.random.default_rng(0)
    gx, gy = np.meshgrid(np.arange(0, 3.01, 0.1), np.arange(0, 2.01, 0.1))
    x = gx.ravel() + 0.01 * rng.standard_normal(gx.size)  # 1 cm jitter
    y = gy.ravel() + 0.01 * rng.standard_normal(gx.size)
    b = 25_000.0 + 100.0 * x + 50.0 * y
    with pytest.raises(ValueError, match="scattered.*from_scattered"):
        GridMap.from_points(x, y, b)
    m = GridMap.from_scattered(x, y, b, 0.05)
    # a plane is reproduced exactly by linear interpolation inside the hull
    assert float(m(1.5, 1.0)) == pytest.approx(25_000.0 + 150.0 + 50.0, abs=1e-6)


def test_forty_thousand_scattered_points_do_not_allocate_a_huge_grid():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 100, 40_000), rng.uniform(0, 100, 40_000)
    with pytest.raises(ValueError, match="scattered"):
        GridMap.from_points(x, y, x + y)
    with pytest.raises(ValueError, match="coarser resolution"):
        GridMap.from_scattered(x, y, x + y, 0.001)



def _survey(seed=9):
    gx = np.linspace(-3, 3, 25)
    gy = np.linspace(-1.75, 1.75, 15)
    xx, yy = np.meshgrid(gx, gy)
    b = 40000.0 + 100.0 * xx - 50.0 * yy ** 2
    rng = np.random.default_rng(seed)
    order = rng.permutation(xx.size)
    return xx.ravel()[order], yy.ravel()[order], b.ravel()[order], (gx, gy, b)


def test_from_points_any_order():
    x, y, b, (gx, gy, grid) = _survey()
    # coordinate noise below the rounding resolution is absorbed
    m = GridMap.from_points(x + 1e-9, y - 1e-9, b)
    assert m.shape == (15, 25)
    np.testing.assert_allclose(m.x, gx, atol=1e-12)
    np.testing.assert_array_equal(m.values, grid)
    np.testing.assert_array_equal(m(x, y), b)


def test_from_points_missing_node():
    x, y, b, _ = _survey()
    with pytest.raises(ValueError, match=r"1 of 25\*15 = 375 grid nodes are missing, e\.g\. \("):
        GridMap.from_points(x[1:], y[1:], b[1:])


def test_from_points_duplicate_node():
    x, y, b, _ = _survey()
    x2, y2, b2 = np.append(x, x[3]), np.append(y, y[3]), np.append(b, 0.0)
    with pytest.raises(ValueError, match=rf"duplicate node: \({x[3]:g}, {y[3]:g}\)"):
        GridMap.from_points(x2, y2, b2)


@pytest.mark.parametrize("which", [0, 1, 2])
def test_from_points_nan(which):
    arrays = list(_survey()[:3])
    arrays[which] = arrays[which].copy()
    arrays[which][5] = np.nan
    with pytest.raises(ValueError, match=f"{'xyb'[which]} contains 1 NaN"):
        GridMap.from_points(*arrays)


def test_from_points_length_mismatch():
    x, y, b, _ = _survey()
    with pytest.raises(ValueError, match="equal length"):
        GridMap.from_points(x, y, b[:-1])


def test_grid_from_points_returns_the_sorted_axes_and_node_values():
    x = np.array([1.0, 0.0, 1.0, 0.0, 2.0, 2.0])
    y = np.array([5.0, 5.0, 4.0, 4.0, 4.0, 5.0])
    b = np.array([11.0, 10.0, 1.0, 0.0, 2.0, 12.0])  # b = x + 10 (y - 4)
    xs, ys, grid = grid_from_points(x, y, b)
    np.testing.assert_array_equal(xs, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(ys, [4.0, 5.0])
    np.testing.assert_array_equal(grid, [[0.0, 1.0, 2.0], [10.0, 11.0, 12.0]])
    with pytest.raises(ValueError, match="1-D of equal length"):
        grid_from_points(x[:, None], y, b)


def test_grid_from_scattered_spans_the_bounding_box_and_fills_outside_the_hull():
    rng = np.random.default_rng(2)
    x, y = rng.uniform(0.0, 2.0, 400), rng.uniform(0.0, 1.0, 400)
    b = 25_000.0 + 100.0 * x - 30.0 * y
    xs, ys, grid = grid_from_scattered(x, y, b, 0.1)
    assert xs[0] == pytest.approx(x.min()) and ys[0] == pytest.approx(y.min())
    assert np.all(np.diff(xs) == pytest.approx(0.1)) and grid.shape == (ys.size, xs.size)
    assert np.all(np.isfinite(grid))  # the corners outside the hull: nearest values
    xx, yy = np.meshgrid(xs, ys)
    inside = (xx > 0.2) & (xx < 1.8) & (yy > 0.2) & (yy < 0.8)
    np.testing.assert_allclose(grid[inside], (25_000.0 + 100.0 * xx - 30.0 * yy)[inside],
                               atol=1e-6)
    with pytest.raises(ValueError):
        grid_from_scattered(x, y, b, 0.1, fill="raise")
