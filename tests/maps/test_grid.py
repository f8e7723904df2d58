"""Tests for magnav.maps.grid: GridMap interpolation, gradients, outside handling, validation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map


def _grid(f, nx=13, ny=9, x=(-1.0, 2.0), y=(0.5, 3.0), **kw):
    gx = np.linspace(*x, nx)
    gy = np.linspace(*y, ny)
    xx, yy = np.meshgrid(gx, gy)
    return GridMap(gx, gy, f(xx, yy), **kw)


def _random_points(m, n=500, seed=0):
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = m.extent
    return rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)


def plane(x, y):
    return 3.0 + 2.5 * x - 1.25 * y


def bilin(x, y):
    return 3.0 + 2.5 * x - 1.25 * y + 0.75 * x * y


def cubic_poly(x, y):
    return 1.0 + x - 2 * y + 0.5 * x**3 - 0.3 * y**3 + 0.2 * x**2 * y


# ------------------------------------------------------------------ interpolation
def test_linear_reproduces_plane():
    m = _grid(plane)
    px, py = _random_points(m, seed=1)
    np.testing.assert_allclose(m(px, py), plane(px, py), rtol=0, atol=1e-9)


def test_linear_reproduces_bilinear_function():
    m = _grid(bilin)
    px, py = _random_points(m, seed=2)
    np.testing.assert_allclose(m(px, py), bilin(px, py), rtol=0, atol=1e-9)


def test_linear_is_not_exact_for_curved_field():
    # guards the tests above against a trivially "exact" evaluator
    m = _grid(lambda x, y: x**2)
    assert m(0.125, 1.0) != pytest.approx(0.125**2, abs=1e-6)


@pytest.mark.parametrize("f", [plane, cubic_poly])
def test_cubic_reproduces_cubic_polynomial(f):
    m = _grid(f, method="cubic")
    px, py = _random_points(m, seed=3)
    np.testing.assert_allclose(m(px, py), f(px, py), rtol=0, atol=1e-8)


def test_nodes_are_returned_exactly():
    rng = np.random.default_rng(4)
    gx, gy = np.linspace(0, 1.3, 14), np.linspace(-2, 0.7, 10)
    v = rng.normal(size=(10, 14))
    for method in ("linear", "cubic"):
        m = GridMap(gx, gy, v, method=method)
        xx, yy = np.meshgrid(gx, gy)
        np.testing.assert_allclose(m(xx, yy), v, rtol=0, atol=1e-12 if method == "cubic" else 0)


def test_broadcasting_and_shapes():
    m = _grid(plane)
    px = np.linspace(-1, 2, 5)[:, None]
    py = np.linspace(0.5, 3, 4)[None, :]
    out = m(px, py)
    assert out.shape == (5, 4)
    np.testing.assert_allclose(out, plane(px, py), atol=1e-9)
    assert m(0.3, 1.0).shape == ()
    assert m(np.zeros((2, 3)), 1.0).shape == (2, 3)
    gx, gy = m.gradient(px, py)
    assert gx.shape == gy.shape == (5, 4)


def test_properties():
    m = _grid(plane, nx=13, ny=9)
    assert m.shape == (9, 13) == m.values.shape
    assert m.extent == (-1.0, 2.0, 0.5, 3.0)
    assert m.dx == pytest.approx(0.25) and m.dy == pytest.approx(2.5 / 8)
    assert m.x.shape == (13,) and m.y.shape == (9,)
    with pytest.raises(ValueError):
        m.values[0, 0] = 1.0  # read-only
    np.testing.assert_array_equal(m.contains([-1.0, 2.0, 2.01, 0.0], [0.5, 3.0, 1.0, np.nan]),
                                  [True, True, False, False])


def test_values_are_copied():
    gx, gy = np.linspace(0, 1, 3), np.linspace(0, 1, 2)
    v = np.ones((2, 3))
    m = GridMap(gx, gy, v)
    v[:] = 7.0
    assert m(0.5, 0.5) == pytest.approx(1.0)


# ------------------------------------------------------------------ gradients
@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_gradient_of_plane_is_exact(method):
    m = _grid(plane, method=method)
    px, py = _random_points(m, seed=5)
    gx, gy = m.gradient(px, py)
    np.testing.assert_allclose(gx, 2.5, atol=1e-8)
    np.testing.assert_allclose(gy, -1.25, atol=1e-8)


def test_gradient_of_bilinear_function_is_exact():
    m = _grid(bilin)
    px, py = _random_points(m, seed=6)
    gx, gy = m.gradient(px, py)
    np.testing.assert_allclose(gx, 2.5 + 0.75 * py, atol=1e-9)
    np.testing.assert_allclose(gy, -1.25 + 0.75 * px, atol=1e-9)


def _sin_field(x, y):
    return np.sin(x) * np.cos(0.7 * y)


def _sin_grad(x, y):
    return np.cos(x) * np.cos(0.7 * y), -0.7 * np.sin(x) * np.sin(0.7 * y)


def test_cubic_gradient_of_smooth_field():
    m = _grid(_sin_field, nx=121, ny=101, x=(0.0, 6.0), y=(0.0, 5.0), method="cubic")
    px, py = _random_points(m, seed=7)
    gx, gy = m.gradient(px, py)
    ex, ey = _sin_grad(px, py)
    # dx = 0.05 m: a cubic spline's derivative error is O(dx^3) ~ 1e-4 here
    np.testing.assert_allclose(gx, ex, atol=1e-3)
    np.testing.assert_allclose(gy, ey, atol=1e-3)


def test_linear_gradient_converges_with_refinement():
    errors = []
    for n in (16, 32, 64, 128):
        m = _grid(_sin_field, nx=n + 1, ny=n + 1, x=(0.0, 6.0), y=(0.0, 5.0))
        px, py = _random_points(m, seed=8)
        gx, gy = m.gradient(px, py)
        ex, ey = _sin_grad(px, py)
        errors.append(max(np.max(np.abs(gx - ex)), np.max(np.abs(gy - ey))))
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)
    # first order: halving the spacing roughly halves the worst error
    assert np.all(errors[1:] / errors[:-1] < 0.7)
    assert errors[-1] < 0.05


def test_linear_gradient_matches_finite_difference_inside_cells():
    m = _grid(_sin_field, nx=11, ny=11, x=(0.0, 6.0), y=(0.0, 5.0))
    px, py = np.array([0.31, 2.77, 5.1]), np.array([0.2, 3.33, 4.1])
    h = 1e-6
    gx, gy = m.gradient(px, py)
    np.testing.assert_allclose(gx, (m(px + h, py) - m(px - h, py)) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(gy, (m(px, py + h) - m(px, py - h)) / (2 * h), atol=1e-5)


# ------------------------------------------------------------------ outside handling
@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_boundary_points_are_inside(method):
    m = _grid(plane, method=method)
    x0, x1, y0, y1 = m.extent
    px = np.array([x0, x1, x1, x0, x1, 0.3])
    py = np.array([y0, y0, y1, y1, 1.7, y1])
    np.testing.assert_allclose(m(px, py), plane(px, py), atol=1e-9)
    gx, gy = m.gradient(px, py)
    np.testing.assert_allclose(gx, 2.5, atol=1e-8)


def test_outside_raise_names_first_point():
    m = gaussian_peak_map()
    px = np.array([1.0, 2.0, 6.1, 7.0])
    py = np.array([1.0, 2.0, 0.2, 0.2])
    msg = (r"query point \(6\.1, 0\.2\) \[index 2\] is outside the map "
           r"x in \[0, 6\], y in \[0, 4\.5\]")
    with pytest.raises(ValueError, match=msg):
        m(px, py)
    with pytest.raises(ValueError, match=r"\(6\.1, 0\.2\)"):
        m.gradient(px, py)
    with pytest.raises(ValueError, match=r"\(-0\.5, 1\)"):
        gaussian_peak_map(method="cubic")(-0.5, 1.0)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_outside_nan(method):
    m = _grid(plane, method=method, outside="nan")
    px = np.array([0.0, 2.5, -3.0, 1.0])
    py = np.array([1.0, 1.0, 1.0, 3.5])
    out = m(px, py)
    assert np.isnan(out[1:]).all()
    assert out[0] == pytest.approx(plane(0.0, 1.0))
    gx, gy = m.gradient(px, py)
    assert np.isnan(gx[1:]).all() and np.isnan(gy[1:]).all()
    assert gx[0] == pytest.approx(2.5)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_outside_nearest_equals_boundary_value(method):
    m = _grid(cubic_poly, method=method, outside="nearest")
    px = np.array([5.0, -4.0, 0.3, 10.0, np.inf])
    py = np.array([1.0, 1.7, -9.0, 10.0, 1.0])
    bx = np.array([2.0, -1.0, 0.3, 2.0, 2.0])
    by = np.array([1.0, 1.7, 0.5, 3.0, 1.0])
    np.testing.assert_array_equal(m(px, py), m(bx, by))
    assert np.isfinite(m(px, py)).all()
    gx, gy = m.gradient(px, py)
    ex, ey = m.gradient(bx, by)
    np.testing.assert_array_equal(gx, ex)
    np.testing.assert_array_equal(gy, ey)


@pytest.mark.parametrize("outside", ["raise", "nan", "nearest"])
def test_nan_query_raises(outside):
    m = _grid(plane, outside=outside)
    with pytest.raises(ValueError, match="NaN query coordinate"):
        m(np.array([0.0, np.nan]), 1.0)
    with pytest.raises(ValueError, match="NaN query coordinate"):
        m.gradient(0.0, np.nan)


# ------------------------------------------------------------------ validation
def _ok():
    return np.linspace(0, 1, 5), np.linspace(0, 2, 4), np.zeros((4, 5))


def test_unsorted_grid():
    x, y, v = _ok()
    with pytest.raises(ValueError, match="x is not strictly increasing"):
        GridMap(x[::-1], y, v)
    with pytest.raises(ValueError, match="y is not strictly increasing"):
        GridMap(x, np.array([0.0, 1.0, 1.0, 2.0]), v)


def test_non_uniform_grid():
    x, y, v = _ok()
    with pytest.raises(ValueError, match="x is non-uniform"):
        GridMap(np.array([0.0, 0.25, 0.5, 0.8, 1.0]), y, v)
    with pytest.raises(ValueError, match="y is non-uniform"):
        GridMap(x, np.array([0.0, 1.0, 1.5, 2.0]), v)


def test_wrong_values_shape():
    x, y, v = _ok()
    with pytest.raises(ValueError, match=r"shape \(5, 4\).*\(4, 5\)"):
        GridMap(x, y, v.T)


def test_non_finite_values():
    x, y, v = _ok()
    v[1, 2] = np.nan
    v[0, 0] = np.inf
    with pytest.raises(ValueError, match="2 NaN/inf"):
        GridMap(x, y, v)


def test_bad_axes_and_options():
    x, y, v = _ok()
    with pytest.raises(ValueError, match="1-D"):
        GridMap(np.zeros((5, 1)), y, v)
    with pytest.raises(ValueError, match="at least 2"):
        GridMap(np.array([0.0]), y, v[:, :1])
    with pytest.raises(ValueError, match="at least 4"):
        GridMap(np.linspace(0, 1, 3), y, v[:, :3], method="cubic")
    with pytest.raises(ValueError, match="method"):
        GridMap(x, y, v, method="quintic")
    with pytest.raises(ValueError, match="outside"):
        GridMap(x, y, v, outside="wrap")


# ------------------------------------------------------------------ property test
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), nx=st.integers(2, 8), ny=st.integers(2, 8),
       scale=st.floats(1e-3, 1e4))
def test_linear_stays_within_value_range(seed, nx, ny, scale):
    rng = np.random.default_rng(seed)
    gx = np.linspace(0.0, scale, nx)
    gy = np.linspace(-scale, 0.0, ny)
    v = rng.normal(25000.0, 1000.0, size=(ny, nx))
    m = GridMap(gx, gy, v, outside="nearest")
    px = rng.uniform(-0.2 * scale, 1.2 * scale, 50)
    py = rng.uniform(-1.2 * scale, 0.2 * scale, 50)
    out = m(px, py)
    tol = 1e-9 * np.abs(v).max()
    assert np.all(out >= v.min() - tol) and np.all(out <= v.max() + tol)


def test_scalar_reading_is_the_array_path_bit_for_bit():
    """GridMap(x, y) with two floats takes the float path of magnav.maps.bilinear: the same bits as
    the array path, on nodes, cell edges, the far edges and random points."""
    field = gaussian_peak_map()
    rng = np.random.default_rng(4)
    x0, x1, y0, y1 = field.extent
    xs = np.r_[rng.uniform(x0, x1, 3000), field.x, np.full(5, x1), x0 + 1e-15, 0.3]
    ys = np.r_[rng.uniform(y0, y1, 3000), np.resize(field.y, field.x.size), np.full(5, y1),
               y0, 0.1 * 3]
    vec = field(xs, ys)
    for a, b, want in zip(xs, ys, vec, strict=True):
        got = field(float(a), float(b))
        assert got.shape == () and got.tobytes() == want.tobytes()
        assert field(np.float64(a), np.float64(b)).tobytes() == want.tobytes()
    with pytest.raises(ValueError, match="outside the map"):
        field(x1 + 0.1, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        field(float("nan"), 1.0)
