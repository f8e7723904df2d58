"""The cell list of the truncated predictive sums (magnav._numba.cells), directly and through
magnav._numba.predictive.log_predictive_cells."""

from __future__ import annotations

import numpy as np
import pytest

from magnav._numba.cells import DEFAULT_SIDE, column_sums
from magnav._numba.predictive import log_predictive_cells
from magnav.estimation.models import MotionModel
from magnav.estimation.predictive import log_predictive_exact
from tests.helpers import check_truncated_sums, predictive_cloud

MOTION = MotionModel()
PERIOD = 60.0  # scaled heading period of the direct tests (r must stay below P / 4)


def _scaled_cloud(n, m, spread, seed, theta=0.0):
    rng = np.random.default_rng(seed)
    y = rng.normal(0.0, spread, (n, 3))
    mu = y[rng.integers(0, n, m)] + rng.normal(0.0, 1.0, (m, 3))
    for a in (y, mu):
        a[:, 2] = np.remainder(a[:, 2] + theta + 0.5 * PERIOD, PERIOD) - 0.5 * PERIOD
    return y, mu, rng.random(m)


@pytest.mark.parametrize("side", [0.3, 0.5, DEFAULT_SIDE, 2.0])
@pytest.mark.parametrize(("spread", "theta"), [(2.0, 0.0),  # compact: a few big columns
                                               (2.0, 0.5 * PERIOD),  # straddling the seam
                                               (25.0, 0.0)])  # wide: the column grid capped
def test_column_sums_keep_every_pair_within_the_cutoff(side, spread, theta):
    """s_i holds every mean within r once, W_in its weight (a column or heading window that
    misses a neighbour, a seam window counted twice or a wrong group window turns this red)."""
    r = 4.0
    y, mu, wt = _scaled_cloud(301, 257, spread, seed=int(10 * spread + side), theta=theta)
    s, w_in, pairs = column_sums(y, mu, wt, r, PERIOD, side)
    check_truncated_sums(s, w_in, y, mu, wt, r, PERIOD)
    assert 0 < pairs <= 301 * 257 * 1.1  # a group window visits a few extra pairs


def test_column_sums_skip_far_pairs():
    """Two clumps far apart in x-y: no pair across them is visited."""
    rng = np.random.default_rng(3)
    a = rng.normal(0.0, 1.0, (100, 3))
    b = a + [100.0, 0.0, 0.0]
    y, mu = np.vstack([a, b]), np.vstack([a, b])
    s, w_in, pairs = column_sums(y, mu, np.ones(200), 3.0, PERIOD, DEFAULT_SIDE)
    assert pairs <= 2 * 100 * 100 * 1.1
    assert np.all(w_in <= 100.0 + 1e-9)
    check_truncated_sums(s, w_in, y, mu, np.ones(200), 3.0, PERIOD)


@pytest.mark.parametrize(("std", "side"), [((0.01, 0.01, 0.004), 1.0),  # converged: big columns
                                          ((3.0, 3.0, 3.0), 0.5),  # wide: capped column grid
                                          ((0.1, 0.1, 0.0873), 0.34)])
def test_cells_any_layout_within_bound(std, side):
    """Whatever the column side or cloud shape, the truncated sum sits in [exact - delta, exact]
    (a bug in the windows, the seam or the sort loses or double-counts terms: turns this red)."""
    kw = {"motion": MOTION, "v": 0.2, "omega": 0.1}
    x_new, x_old, lw, _ = predictive_cloud(700, 4, (2.0, 2.0, -np.pi + 0.002), std)
    lp, delta, info = log_predictive_cells(x_new, x_old, lw, side=side, **kw)
    lp_ref = log_predictive_exact(x_new, x_old, lw, **kw)
    assert np.all(lp <= lp_ref + 1e-12) and np.all(lp_ref - lp <= delta + 1e-12)
    assert info["pairs"] <= 700 * 700


def test_cells_recompute_rows_beyond_tolerance():
    """A tiny cutoff leaves large per-row bounds: those rows must be summed exactly."""
    kw = {"motion": MOTION, "v": 0.2, "omega": 0.0}
    x_new, x_old, lw, _ = predictive_cloud(200, 3)
    lp, delta, info = log_predictive_cells(x_new, x_old, lw, cutoff_sigma=1.0,
                                                    row_tol=1e-6, **kw)
    lp_ref = log_predictive_exact(x_new, x_old, lw, **kw)
    assert info["exact_rows"] > 0 and np.all(delta <= 1e-6)
    assert np.all(lp_ref - lp <= delta + 1e-12)
