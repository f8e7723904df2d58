"""The Tolles-Lawson least squares (magnav.calibration.tl_fit): MagNav.jl's coefficients, rank
and sample count, bad input."""


import numpy as np
import pytest

from magnav.calibration.design import design_matrix
from magnav.calibration.tl_fit import TLFit, fit, fit_details
from tests.helpers import magnavjl_tl, magnavjl_tl_params


def test_tl_rank_and_sample_count():
    rng = np.random.default_rng(0)
    n = 200
    a = np.column_stack([np.ones(n), np.ones(n), rng.standard_normal(n)])  # two equal columns
    y = 3.0 + 2.0 * a[:, 2]
    with pytest.warns(UserWarning):
        res = fit_details(a, y, band=None, trim=0)
    assert res.rank == 2
    # the minimum-norm solution of the rank-2 system: the constant split equally
    np.testing.assert_allclose(res.coef, [1.5, 1.5, 2.0], atol=1e-8)
    with pytest.raises(ValueError, match="usable samples .* for 3 terms"):
        fit_details(a[:2], y[:2], band=None, trim=0)


def test_params_file_values():
    p = magnavjl_tl_params()
    assert p == {"band": (0.1, 0.9), "trim": 20, "ridge": 1e-3, "bt_scale": 50000.0}


def test_ridge_fit_on_stored_filtered_arrays_reproduces_coefficients():
    T, p = magnavjl_tl(), magnavjl_tl_params()
    res = fit_details(T.A_a_f_t, T.mag_1_uc_f_t, ridge=p["ridge"], band=None, trim=0)
    print(f"\nTL_a_1 max rel diff {np.max(np.abs(res.coef / T.TL_a_1 - 1)):.2e}, "
          f"cond {res.cond:.4g}, cond with ridge {res.cond_ridge:.4g}")
    np.testing.assert_allclose(res.coef, T.TL_a_1, rtol=1e-8, atol=0)
    np.testing.assert_allclose(fit(T.A_a_f_t, T.mag_1_uc_f_t, ridge=p["ridge"], band=None,
                                   trim=0), res.coef, rtol=0, atol=0)
    assert res.n_used == 960 and res.rank == 18 and res.collinear_columns == []
    # the ridge matters here: without it the coefficients differ
    c0 = fit(T.A_a_f_t, T.mag_1_uc_f_t, ridge=0.0, band=None, trim=0)
    assert np.max(np.abs(c0 / T.TL_a_1 - 1)) > 1e-3


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------
def _vec(n=50):
    t = np.linspace(0, 2 * np.pi, n)
    return 20000 * np.cos(t), 20000 * np.sin(t), np.full(n, 40000.0)


def test_bad_input_fit():
    bx, by, bz = _vec()
    A = design_matrix(bx, by, bz, terms=("permanent",))
    with pytest.raises(ValueError, match="target has length"):
        fit(A, np.ones(10))
    with pytest.raises(ValueError, match="ridge"):
        fit(A, np.ones(50), ridge=-1.0, band=None)
    with pytest.raises(ValueError, match="trim"):
        fit(A, np.ones(50), band=None, trim=25)
    with pytest.raises(ValueError, match="finite"):
        fit(np.where(A > 0.5, np.nan, A), np.ones(50), band=None)


def test_exact_fit_without_filter_or_trim_recovers_the_coefficients():
    """A noise-free linear target: fit and fit_details return the generating coefficients and
    the details (TLFit) describe the solve."""
    rng = np.random.default_rng(3)
    A = np.column_stack([np.ones(120), rng.standard_normal((120, 3))])
    c = np.array([5.0, -2.0, 0.5, 3.0])
    res = fit_details(A, A @ c, band=None, trim=0)
    assert isinstance(res, TLFit)
    np.testing.assert_allclose(res.coef, c, rtol=1e-10)
    np.testing.assert_allclose(fit(A, A @ c, band=None, trim=0), res.coef, rtol=0, atol=0)
    assert res.rank == 4 and res.n_used == 120 and res.residual_std < 1e-9
    trimmed = fit_details(A, A @ c, band=None, trim=10)
    assert trimmed.n_used == 100
