"""Tests for magnav.estimation.information: Fisher map, PCRB against filterpy Kalman filters,
Monte Carlo."""

import numpy as np
import pandas as pd
import pytest
from filterpy.kalman import KalmanFilter

from magnav.estimation.information import (
    SUMMARY_KEYS,
    episode_pcrb,
    fisher_information_map,
    information_summary,
    mse_bound_ratio,
    pcrb,
    position_det,
)
from magnav.estimation.models import unicycle_mean
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_DEFAULTS, PAPER_START
from magnav.sim.episode import run_episode

SIGMA = 150.0
DT = 0.1
INIT_STD = (0.1, 0.1, np.deg2rad(5.0))
MOTION_STD = (0.01, 0.01, np.deg2rad(0.15))
GX, GY = 40.0, -25.0  # planar map gradient [nT/m]


def _planar_map(method="linear"):
    x = np.linspace(0.0, 6.0, 61)
    y = np.linspace(0.0, 4.5, 46)
    xx, yy = np.meshgrid(x, y)
    return GridMap(x, y, 25000.0 + GX * xx + GY * yy, method=method)


def _bump_map():
    # base 0 so that finite differences of the field lose few digits to rounding
    return gaussian_peak_map(base=0.0, method="cubic")


def _trajectory(rng, n, v, start=(0.8, 2.0, 0.3)):
    """True poses (n+1, 3) and controls (n, 2) of the noisy unicycle (random omega)."""
    omega = rng.uniform(-0.5, 0.5, n)
    s = [np.asarray(start, dtype=float)]
    for k in range(n):
        nxt = unicycle_mean(s[-1], v, omega[k], DT) + rng.standard_normal(3) * MOTION_STD
        s.append(nxt)
    return np.array(s), np.column_stack([np.full(n, v), omega])


def _kf(P0):
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.P = np.array(P0, dtype=float)
    kf.Q = np.diag(np.square(MOTION_STD))
    kf.R = np.array([[SIGMA**2]])
    return kf


def _kf_covariances(states, controls, jacobians, P0):
    kf = _kf(P0)
    out = []
    for k in range(len(controls)):
        F, H = jacobians(states, controls, k)
        kf.F = F
        kf.H = H
        kf.predict()
        kf.update(np.array([[0.0]]))  # the covariance does not depend on z
        out.append(kf.P.copy())
    return np.array(out)


# ---------------------------------------------------------------------------- Fisher map
def test_fisher_map_on_planar_field_is_g_gT_over_sigma2():
    J = fisher_information_map(_planar_map(), SIGMA)
    g = np.array([GX, GY])
    assert J.shape == (46, 61, 2, 2)
    np.testing.assert_allclose(J, np.broadcast_to(np.outer(g, g) / SIGMA**2, J.shape),
                               rtol=1e-9)
    s = information_summary(_planar_map(), SIGMA)
    assert set(s) == set(SUMMARY_KEYS)
    np.testing.assert_allclose(s["trace"], (GX**2 + GY**2) / SIGMA**2, rtol=1e-9)
    np.testing.assert_allclose(s["crlb_std_min"], SIGMA / np.hypot(GX, GY), rtol=1e-9)
    assert np.all(s["det"] == 0.0) and np.all(s["min_eig"] == 0.0)  # rank one


def test_fisher_map_on_bump_matches_finite_differences():
    f = _bump_map()
    J = fisher_information_map(f, SIGMA)
    xx, yy = np.meshgrid(f.x[1:-1], f.y[1:-1])
    h = 1e-5
    gx = (f(xx + h, yy) - f(xx - h, yy)) / (2 * h)
    gy = (f(xx, yy + h) - f(xx, yy - h)) / (2 * h)
    inner = J[1:-1, 1:-1]
    scale = np.max(np.abs(inner))
    np.testing.assert_allclose(inner[..., 0, 0], gx * gx / SIGMA**2, atol=1e-7 * scale)
    np.testing.assert_allclose(inner[..., 0, 1], gx * gy / SIGMA**2, atol=1e-7 * scale)
    np.testing.assert_allclose(inner[..., 1, 1], gy * gy / SIGMA**2, atol=1e-7 * scale)


def test_fisher_map_on_bilinear_bump_uses_forward_node_differences():
    f = gaussian_peak_map(resolution=0.25)
    J = fisher_information_map(f, SIGMA)
    v = f.values
    gx = np.diff(v, axis=1) / f.dx  # cell to the right of each node (not the last column)
    np.testing.assert_allclose(J[:, :-1, 0, 0], gx**2 / SIGMA**2, rtol=1e-9, atol=1e-18)


def test_windowed_summary_is_the_patch_sum():
    f = gaussian_peak_map(resolution=0.25)
    J = fisher_information_map(f, SIGMA)
    s = information_summary(f, SIGMA, window=3)
    j, i = 7, 5
    Jw = J[j - 1:j + 2, i - 1:i + 2].sum(axis=(0, 1))
    lam = np.linalg.eigvalsh(Jw)
    np.testing.assert_allclose([s["min_eig"][j, i], s["max_eig"][j, i]], lam, rtol=1e-9)
    np.testing.assert_allclose(s["det"][j, i], np.linalg.det(Jw), rtol=1e-7)
    np.testing.assert_allclose(s["crlb_std_min"][j, i], 1 / np.sqrt(lam[1]), rtol=1e-9)
    corner = J[:2, :2].sum(axis=(0, 1))  # truncated at the edge
    np.testing.assert_allclose(s["trace"][0, 0], np.trace(corner), rtol=1e-9)


def test_flat_map_has_no_information():
    x, y = np.linspace(0, 1, 5), np.linspace(0, 1, 4)
    s = information_summary(GridMap(x, y, np.full((4, 5), 25000.0)), SIGMA)
    assert np.all(s["trace"] == 0) and np.all(np.isposinf(s["crlb_std_min"]))


# ---------------------------------------------------------------------------- PCRB
def test_pcrb_linear_gaussian_equals_kalman_filter():
    rng = np.random.default_rng(1)
    states, controls = _trajectory(rng, 80, v=0.0)
    H = np.array([[GX, GY, 0.0]])
    P0 = np.diag(np.square(INIT_STD))
    ref = _kf_covariances(states, controls, lambda s, u, k: (np.eye(3), H), P0)
    got = pcrb(_planar_map(), states, controls, init_std=INIT_STD, motion_std=MOTION_STD,
               sigma=SIGMA, dt=DT)
    assert got.shape == (80, 3, 3)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(got, np.swapaxes(got, 1, 2))


def _fd_jacobians(field):
    def jac(states, controls, k):
        s, (v, w) = states[k], controls[k]
        F = np.empty((3, 3))
        h = 1e-6
        for d in range(3):
            e = np.zeros(3)
            e[d] = h
            diff = unicycle_mean(s + e, v, w, DT) - unicycle_mean(s - e, v, w, DT)
            diff[2] = (diff[2] + np.pi) % (2 * np.pi) - np.pi
            F[:, d] = diff / (2 * h)
        x, y = states[k + 1, :2]
        hs = 1e-5
        H = np.array([[(field(x + hs, y) - field(x - hs, y)) / (2 * hs),
                       (field(x, y + hs) - field(x, y - hs)) / (2 * hs), 0.0]])
        return F, H
    return jac


@pytest.mark.parametrize("init_std", [INIT_STD, (0.1, 0.1, 0.0)])
def test_pcrb_nonlinear_equals_kalman_filter_with_true_state_jacobians(init_std):
    f = _bump_map()
    rng = np.random.default_rng(2)
    states, controls = _trajectory(rng, 100, v=0.2)
    assert np.all(f.contains(states[:, 0], states[:, 1]))
    P0 = np.diag(np.square(init_std))
    ref = _kf_covariances(states, controls, _fd_jacobians(f), P0)
    got = pcrb(f, states, controls, init_std=init_std, motion_std=MOTION_STD, sigma=SIGMA,
               dt=DT)
    np.testing.assert_allclose(got, ref, rtol=1e-7, atol=1e-10)
    # the heading couples into position (F's heading column), so the bound is not diagonal
    assert abs(got[-1, 1, 2]) > 1e-4


def test_pcrb_satisfies_tichavsky_information_recursion():
    f = _bump_map()
    states, controls = _trajectory(np.random.default_rng(3), 30, v=0.2)
    P = pcrb(f, states, controls, init_std=INIT_STD, motion_std=MOTION_STD, sigma=SIGMA, dt=DT)
    Qi = np.diag(1 / np.square(MOTION_STD))
    Jk = np.diag(1 / np.square(INIT_STD))
    for k in range(30):
        th, v = states[k, 2], controls[k, 0]
        F = np.array([[1, 0, -v * np.sin(th) * DT], [0, 1, v * np.cos(th) * DT], [0, 0, 1]])
        gx, gy = f.gradient(states[k + 1, 0], states[k + 1, 1])
        H = np.array([gx, gy, 0.0])
        D22 = Qi + np.outer(H, H) / SIGMA**2
        Jk = D22 - Qi @ F @ np.linalg.solve(Jk + F.T @ Qi @ F, F.T @ Qi)
        np.testing.assert_allclose(np.linalg.inv(P[k]), Jk, rtol=1e-8)


def test_episode_pcrb_and_position_det_on_a_frame():
    f = _bump_map()
    states, controls = _trajectory(np.random.default_rng(4), 20, v=0.2)
    df = pd.DataFrame({"x": states[1:, 0], "y": states[1:, 1], "theta": states[1:, 2],
                       "v": controls[:, 0], "omega": controls[:, 1],
                       "x_est": states[1:, 0] + 0.1, "y_est": states[1:, 1]})
    df.attrs.update(start=states[0].tolist(), init_std=list(INIT_STD),
                    motion_std=list(MOTION_STD), sigma=SIGMA, dt=DT)
    b = episode_pcrb(f, df)
    np.testing.assert_array_equal(b, pcrb(f, states, controls, init_std=INIT_STD,
                                          motion_std=MOTION_STD, sigma=SIGMA, dt=DT))
    np.testing.assert_allclose(position_det(b), np.linalg.det(b[:, :2, :2]), rtol=1e-12)
    expect = 0.01 / np.mean(b[:, 0, 0] + b[:, 1, 1])
    assert mse_bound_ratio(df, b) == pytest.approx(expect, rel=1e-12)
    assert mse_bound_ratio([df, df], [b, b]) == pytest.approx(expect, rel=1e-12)
    del df.attrs["sigma"]
    with pytest.raises(ValueError, match="sigma"):
        episode_pcrb(f, df)


def test_monte_carlo_filter_error_is_not_below_the_bound():
    """Particle-filter MSE over the PCRB trace on the paper's map, true start ~ prior."""
    f = gaussian_peak_map()
    mean0 = np.array([*PAPER_START, 0.0])
    std0 = np.asarray(PAPER_DEFAULTS["init_std"])
    rng = np.random.default_rng(2024)
    dfs, bounds, per_run = [], [], []
    for seed in range(12):
        start = mean0 + std0 * rng.standard_normal(3)  # the bound assumes x0 ~ N(mean0, P0)
        df = run_episode(f, start=start, init_mean=mean0, w_h=0.0, seed=seed,
                         n_particles=200, max_steps=60)
        b = episode_pcrb(f, df)
        dfs.append(df)
        bounds.append(b)
        per_run.append(mse_bound_ratio(df, b))
    ratio = mse_bound_ratio(dfs, bounds)
    se = np.std(per_run, ddof=1) / np.sqrt(len(per_run))
    assert ratio > 1.0 - 3.0 * se, (ratio, se)
    assert ratio < 2.0, ratio  # a near-optimal filter on a near-linear problem


# ---------------------------------------------------------------------------- validation
def _args():
    states, controls = _trajectory(np.random.default_rng(5), 5, v=0.2)
    return _bump_map(), states, controls


def _call(**over):
    f, states, controls = _args()
    kw = dict(states=states, controls=controls, init_std=INIT_STD, motion_std=MOTION_STD,
              sigma=SIGMA, dt=DT)
    kw.update(over)
    return pcrb(f, **kw)


@pytest.mark.parametrize("over, exc, name", [
    (dict(states=np.zeros((6, 2))), ValueError, "states"),
    (dict(controls=np.zeros((4, 2))), ValueError, "controls"),
    (dict(controls=np.zeros((5, 3))), ValueError, "controls"),
    (dict(states=np.full((6, 3), np.nan)), ValueError, "states"),
    (dict(controls=np.array([[0.2, np.inf]] * 5)), ValueError, "controls"),
    (dict(states=np.array([[0.5, 2.0, 0.0]] * 5 + [[7.0, 2.0, 0.0]])), ValueError, r"states\[5\]"),
    (dict(sigma="150"), TypeError, "sigma"),
    (dict(sigma=0.0), ValueError, "sigma"),
    (dict(sigma=np.nan), ValueError, "sigma"),
    (dict(dt=-0.1), ValueError, "dt"),
    (dict(init_std=(0.1, -0.1, 0.0)), ValueError, "init_std"),
    (dict(init_std=(0.1, 0.1)), ValueError, "init_std"),
    (dict(motion_std=(0.01, 0.0, 0.01)), ValueError, "motion_std"),
])
def test_pcrb_rejects_bad_input(over, exc, name):
    with pytest.raises(exc, match=name):
        _call(**over)


def test_fisher_map_rejects_bad_sigma():
    with pytest.raises(TypeError, match="sigma"):
        fisher_information_map(_planar_map(), "150")
    with pytest.raises(ValueError, match="sigma"):
        information_summary(_planar_map(), -1.0)
    with pytest.raises(ValueError, match="window"):
        information_summary(_planar_map(), SIGMA, window=2)


