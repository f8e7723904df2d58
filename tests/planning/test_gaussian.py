"""Gaussian belief tools of the planners (magnav.planning.gaussian): the covariance recursion on
both backends, the transfer form, the per-action numbers, the belief planner base."""

import math

import numpy as np
import pytest

from magnav.estimation.information import pcrb, position_det
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.gaussian import (
    BeliefPlanner,
    apply_transfer,
    belief_moments,
    chain_transfer,
    heading_errors,
    map_gradient,
    pos_logdet,
    propagate,
    step_information,
    step_transfer,
)

FIELD = gaussian_peak_map(resolution=0.1)


def _numpy_loop(P0, th, g, v, dt, motion_std, sigma):
    """The numpy recursion of plan_common.propagate before it was compiled (the reference)."""
    b, k = th.shape
    P = np.broadcast_to(np.asarray(P0, dtype=float), (b, 3, 3))
    xx, xy, xt = P[:, 0, 0].copy(), P[:, 0, 1].copy(), P[:, 0, 2].copy()
    yy, yt, tt = P[:, 1, 1].copy(), P[:, 1, 2].copy(), P[:, 2, 2].copy()
    qx, qy, qt = np.square(np.asarray(motion_std, dtype=float))
    a13, a23 = -v * dt * np.sin(th), v * dt * np.cos(th)
    out = np.empty((b, k))
    s2 = float(sigma) ** 2
    for t in range(k):
        a, c = a13[:, t], a23[:, t]
        xx = xx + 2.0 * a * xt + a * a * tt + qx
        xy = xy + a * yt + c * xt + a * c * tt
        yy = yy + 2.0 * c * yt + c * c * tt + qy
        xt = xt + a * tt
        yt = yt + c * tt
        tt = tt + qt
        hx, hy = g[:, t, 0], g[:, t, 1]
        u, w, z = xx * hx + xy * hy, xy * hx + yy * hy, xt * hx + yt * hy
        inv_s = 1.0 / (u * hx + w * hy + s2)
        xx, xy, xt = xx - u * u * inv_s, xy - u * w * inv_s, xt - u * z * inv_s
        yy, yt, tt = yy - w * w * inv_s, yt - w * z * inv_s, tt - z * z * inv_s
        out[:, t] = np.log(xx * yy - xy * xy)
    return out, np.stack([np.stack([xx, xy, xt], -1), np.stack([xy, yy, yt], -1),
                          np.stack([xt, yt, tt], -1)], axis=1)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_recursion_is_the_numpy_loop_bit_for_bit(backend):
    """propagate on either backend is the numpy loop it replaced, bit for bit."""
    rng = np.random.default_rng(0)
    kw = {"v": 0.2, "dt": 0.1, "motion_std": (0.01, 0.01, 0.0026), "sigma": 150.0}
    for k in range(10):
        a = rng.standard_normal((3, 3)) * 0.03
        P0 = a @ a.T + 1e-6 * np.eye(3)
        if k % 2:  # one starting covariance per trajectory
            P0 = np.stack([P0 * (1 + 0.1 * i) for i in range(37)])
        th = rng.uniform(-3.0, 3.0, (37, 25))
        g = rng.normal(0.0, 3000.0, (37, 25, 2))
        g[:, ::4] = 0.0  # steps off the map carry no information
        ld, P = propagate(P0, th, g, backend=backend, **kw)
        ld_ref, P_ref = _numpy_loop(P0, th, g, **kw)
        assert np.array_equal(ld, ld_ref) and np.array_equal(P, P_ref)
        ld2, _ = propagate(P0, th, g, sin_cos=(np.sin(th), np.cos(th)), backend=backend, **kw)
        assert np.array_equal(ld2, ld_ref)


STD = (0.01, 0.01, math.radians(0.15))


def test_belief_moments_wraps_heading():
    p = np.array([[0.0, 0.0, math.pi - 0.1], [2.0, 0.0, -math.pi + 0.1]])
    mean, cov = belief_moments(p, np.array([0.5, 0.5]))
    assert mean[0] == pytest.approx(1.0)
    assert abs(abs(mean[2]) - math.pi) < 1e-9
    assert cov[2, 2] == pytest.approx(0.01, rel=1e-6)
    assert cov[0, 0] == pytest.approx(1.0, rel=1e-6)


def _trajectory(k=40, omega=0.2):
    s = [np.array([1.0, 1.5, 0.3])]
    for _ in range(k):
        x, y, th = s[-1]
        s.append(np.array([x + 0.02 * math.cos(th), y + 0.02 * math.sin(th), th + omega * 0.1]))
    return np.array(s), np.column_stack([np.full(k, 0.2), np.full(k, omega)])


def test_propagate_equals_the_bound_recursion():
    states, controls = _trajectory()
    P0 = np.diag([0.01, 0.02, 0.003])
    ref = pcrb(FIELD, states, controls, init_std=np.sqrt(np.diag(P0)), motion_std=STD,
               sigma=150.0, dt=0.1)
    gx, gy = FIELD.gradient(states[1:, 0], states[1:, 1])
    ld, P = propagate(P0, states[None, :-1, 2], np.stack([gx, gy], -1)[None], v=0.2, dt=0.1,
                      motion_std=STD, sigma=150.0)
    assert np.allclose(P[0], ref[-1], rtol=1e-9, atol=1e-15)
    assert np.allclose(ld[0], np.log(position_det(ref)), rtol=1e-9)
    # the covariance transfer of the same steps gives the same covariance from any start
    st = step_transfer(states[:-1, 2], np.stack([gx, gy], -1), v=0.2, dt=0.1, motion_std=STD,
                       sigma=150.0)
    assert np.allclose(apply_transfer(chain_transfer(st), P0), ref[-1], rtol=1e-6, atol=1e-14)


def test_step_information_is_the_gaussian_mutual_information():
    mean, cov = np.array([2.5, 1.2, 0.4]), np.diag([0.01, 0.02, 0.001])
    om = np.deg2rad(np.array([-25.0, 5.0, 25.0]))
    got = step_information(FIELD, mean, cov, v=0.2, omegas=om, dt=0.1, motion_std=STD,
                           sigma=150.0)
    F = np.eye(3)
    F[0, 2], F[1, 2] = -0.02 * math.sin(0.4), 0.02 * math.cos(0.4)
    Pm = F @ cov @ F.T + np.diag(np.square(STD))
    for j, w in enumerate(om):
        x, y = 2.5 + 0.02 * math.cos(0.4 + w * 0.1), 1.2 + 0.02 * math.sin(0.4 + w * 0.1)
        H = np.array([*np.ravel(FIELD.gradient(x, y)), 0.0])[None]
        Pp = Pm - Pm @ H.T @ H @ Pm / (H @ Pm @ H.T + 150.0**2)
        assert got[j] == pytest.approx(0.5 * math.log2(np.linalg.det(Pm) / np.linalg.det(Pp)))


def test_heading_errors_by_hand():
    om = np.array([-1.0, 0.0, 1.0])
    # at (0, 0) heading 0, target straight up: bearing pi/2
    got = heading_errors((0.0, 0.0, 0.0), om, 0.1, (0.0, 5.0))
    np.testing.assert_allclose(got, [math.pi / 2 + 0.1, math.pi / 2, math.pi / 2 - 0.1])
    # the error is wrapped: heading 3 rad, target just below the negative x axis
    got = heading_errors((0.0, 0.0, 3.0), np.zeros(1), 0.1, (-1.0, -0.2))
    assert got[0] == pytest.approx(abs(math.atan2(-0.2, -1.0) + 2 * math.pi - 3.0))


def test_pos_logdet_and_map_gradient_off_the_map():
    P = np.array([[[2.0, 0.5, 9.0], [0.5, 1.0, 9.0], [9.0, 9.0, 9.0]]])
    assert pos_logdet(P)[0] == pytest.approx(math.log(1.75))
    gx, gy = map_gradient(FIELD, np.array([2.0, -1.0, 3.0]), np.array([1.0, 1.0, 9.0]))
    rx, ry = FIELD.gradient(2.0, 1.0)
    assert gx[0] == pytest.approx(float(rx)) and gy[0] == pytest.approx(float(ry))
    assert gx[1] == gy[1] == gx[2] == gy[2] == 0.0  # off the map: no information


def test_step_transfer_of_no_information_is_the_prediction():
    """With a zero gradient one transfer is P -> F P F^T + Q, whatever P."""
    psi = step_transfer(np.array([0.7]), np.zeros((1, 2)), v=0.2, dt=0.1, motion_std=STD,
                        sigma=150.0)
    P = np.diag([0.02, 0.01, 0.004])
    F = np.eye(3)
    F[0, 2], F[1, 2] = -0.02 * math.sin(0.7), 0.02 * math.cos(0.7)
    want = F @ P @ F.T + np.diag(np.square(STD))
    np.testing.assert_allclose(apply_transfer(psi[0], P), want, rtol=1e-12)


def test_belief_planner_base_and_bad_arguments():
    pl = BeliefPlanner(FIELD, backend="numpy")
    assert pl.name == "belief" and pl.params() == {} and pl.backend == "numpy"
    assert BeliefPlanner(FIELD).backend == "numba"  # "auto" on a bilinear map
    cubic = GridMap(FIELD.x, FIELD.y, FIELD.values, method="cubic")
    assert BeliefPlanner(cubic).backend == "numpy"
    pl.reset()
    with pytest.raises(NotImplementedError):
        pl.plan(np.zeros((3, 3)) + 1.0, np.full(3, 1 / 3), (2.0, 2.0))
    for kw, msg in (({"omegas_deg": []}, "omegas_deg"), ({"v": 0.0}, "v must be"),
                    ({"dt": float("nan")}, "dt must be"), ({"sigma": -1.0}, "sigma must be")):
        with pytest.raises(ValueError, match=msg):
            BeliefPlanner(FIELD, **kw)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        belief_moments(np.zeros((3, 2)), np.full(3, 1 / 3))
