"""The Tolles-Lawson design matrix against MagNav.jl (magnav.calibration.design)."""


import numpy as np
import pytest

from magnav.calibration.design import TERM_COLUMNS, column_names, design_matrix, fdm
from magnav.calibration.tl_fit import fit
from tests.helpers import magnavjl_tl, magnavjl_tl_params


def _vec(n=50):
    t = np.linspace(0, 2 * np.pi, n)
    return 20000 * np.cos(t), 20000 * np.sin(t), np.full(n, 40000.0)


def test_design_matrix_matches_magnav():
    T, p = magnavjl_tl(), magnavjl_tl_params()
    A = design_matrix(T.flux_a_x, T.flux_a_y, T.flux_a_z, bt_scale=p["bt_scale"])
    assert A.shape == T.A_a.shape == (1000, 18)
    assert np.max(np.abs(A - T.A_a)) < 1e-10
    assert column_names() == [c for t in ("permanent", "induced", "eddy") for c in TERM_COLUMNS[t]]


def test_fdm_and_bias_column():
    np.testing.assert_allclose(fdm([1.0, 2.0, 4.0, 8.0]), [1.0, 1.5, 3.0, 4.0])
    np.testing.assert_allclose(fdm([3.0, 5.0]), [2.0, 2.0])
    T = magnavjl_tl()
    A = design_matrix(T.flux_a_x, T.flux_a_y, T.flux_a_z,
                      terms=("bias", "eddy8", "induced5", "permanent"))
    assert A.shape == (1000, 3 + 5 + 8 + 1)
    np.testing.assert_array_equal(A[:, -1], 1.0)
    full = design_matrix(T.flux_a_x, T.flux_a_y, T.flux_a_z)
    np.testing.assert_array_equal(A[:, :8], full[:, :8])          # cz*Bz/s dropped
    np.testing.assert_array_equal(A[:, 8:16], full[:, 9:17])      # cz*dBz/s dropped
    # the bias column stays constant through the band-pass: its coefficient is still finite
    c = fit(A, T.mag_1_uc, ridge=1e-3)
    assert np.all(np.isfinite(c))


def test_bad_input_design_matrix():
    bx, by, bz = _vec()
    with pytest.raises(ValueError, match="length 49, expected 50"):
        design_matrix(bx, by, bz[:-1])
    bad = bx.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        design_matrix(bad, by, bz)
    z = [a.copy() for a in (bx, by, bz)]
    for a in z:
        a[7] = 0.0
    with pytest.raises(ValueError, match="zero magnitude.*first index 7"):
        design_matrix(*z)
    with pytest.raises(ValueError, match="velocity"):
        design_matrix(bx, by, bz, terms=("permanent", "velocity"))
    with pytest.raises(ValueError, match="unknown Tolles-Lawson term.*'inducd'"):
        design_matrix(bx, by, bz, terms=("permanent", "inducd"))
    with pytest.raises(ValueError, match="overlap"):
        design_matrix(bx, by, bz, terms=("induced", "induced5"))
    with pytest.raises(ValueError, match="1-D"):
        design_matrix(np.c_[bx, bx], by, bz)
    with pytest.raises(ValueError, match="bt has length"):
        design_matrix(bx, by, bz, bt=np.ones(10))
    with pytest.raises(ValueError, match="velocity has length"):
        design_matrix(bx, by, bz, terms=("velocity",), velocity=np.ones(3))
    with pytest.raises(ValueError, match="bt_scale"):
        design_matrix(bx, by, bz, bt_scale=0.0)
