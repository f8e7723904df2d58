"""Gaussian belief tools of the planners (magnav.planning.gaussian)."""

import numpy as np

from magnav.planning.gaussian import propagate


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


def test_compiled_recursion_is_the_numpy_loop_bit_for_bit():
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
        ld, P = propagate(P0, th, g, **kw)
        ld_ref, P_ref = _numpy_loop(P0, th, g, **kw)
        assert np.array_equal(ld, ld_ref) and np.array_equal(P, P_ref)
        ld2, _ = propagate(P0, th, g, sin_cos=(np.sin(th), np.cos(th)), **kw)
        assert np.array_equal(ld2, ld_ref)
