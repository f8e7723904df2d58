"""Bilinear interpolation on a regular grid (magnav.maps.bilinear): the array form, the float
form bit for bit, node values exact, the snap."""

import numpy as np
import pytest

from magnav.maps.bilinear import SNAP, bilinear_point, bilinear_points

X0, Y0, DX, DY, NX, NY = -1.0, 0.5, 0.25, 0.1, 9, 6
RNG = np.random.default_rng(0)
VALS = RNG.normal(25_000.0, 500.0, (NY, NX))
FLAT = VALS.ravel()
ARGS = (X0, Y0, DX, DY, NX, NY, FLAT)
X1, Y1 = X0 + (NX - 1) * DX, Y0 + (NY - 1) * DY


def test_bilinear_function_is_reproduced():
    """A function a + b x + c y + d x y is bilinear in every cell: reproduced exactly."""
    gx, gy = X0 + DX * np.arange(NX), Y0 + DY * np.arange(NY)
    f = lambda x, y: 3.0 + 2.0 * x - 5.0 * y + 0.5 * x * y  # noqa: E731
    flat = f(gx[None, :], gy[:, None]).ravel()
    px, py = RNG.uniform(X0, X1, 500), RNG.uniform(Y0, Y1, 500)
    got = bilinear_points(px, py, X0, Y0, DX, DY, NX, NY, flat)
    np.testing.assert_allclose(got, f(px, py), rtol=1e-13, atol=1e-12)


def test_cell_corners_by_hand():
    """At the centre of cell (i, j) the value is the mean of its four nodes."""
    i, j = 3, 2
    px, py = np.array([X0 + (i + 0.5) * DX]), np.array([Y0 + (j + 0.5) * DY])
    want = VALS[j:j + 2, i:i + 2].mean()
    assert bilinear_points(px, py, *ARGS)[0] == pytest.approx(want, rel=1e-14)


def test_nodes_come_back_bit_for_bit_also_on_the_far_edges():
    jj, ii = np.meshgrid(np.arange(NY), np.arange(NX), indexing="ij")
    px, py = X0 + ii.ravel() * DX, Y0 + jj.ravel() * DY  # rounding in (x - x0) / dx: snapped
    np.testing.assert_array_equal(bilinear_points(px, py, *ARGS), FLAT)
    for a, b, v in zip(px, py, FLAT, strict=True):
        assert bilinear_point(float(a), float(b), *ARGS) == v


def test_float_path_is_the_array_path_bit_for_bit():
    px = np.r_[RNG.uniform(X0, X1, 2000), X1, X0, X0 + 1e-15, X1 - 1e-13]
    py = np.r_[RNG.uniform(Y0, Y1, 2000), Y1, Y0, Y1, Y0 + 3 * SNAP]
    vec = bilinear_points(px, py, *ARGS)
    for a, b, v in zip(px, py, vec, strict=True):
        assert bilinear_point(float(a), float(b), *ARGS) == v


def test_without_snap_the_weights_are_used_as_computed():
    px, py = np.array([X0 + 3 * DX]), np.array([Y0 + 2 * DY])
    snapped = bilinear_points(px.copy(), py.copy(), *ARGS)
    raw = bilinear_points(px.copy(), py.copy(), *ARGS, snap=False)
    assert snapped[0] == VALS[2, 3]
    assert raw[0] == pytest.approx(VALS[2, 3], rel=1e-12)
