r"""Fisher information of the map and the posterior Cramér-Rao bound (PCRB) of the closed loop.

Model (that of :mod:`magnav.estimation.models` and :mod:`magnav.sim.episode`): the unicycle

.. math::
    s_{k+1} = f(s_k, u_k) + \epsilon_k,\quad
    f(s, u) = (x + v\cos\theta\,\Delta t,\; y + v\sin\theta\,\Delta t,\; \theta + \omega\Delta t),
    \quad \epsilon_k \sim \mathcal N(0, Q),\ Q = \operatorname{diag}(s_x^2, s_y^2, s_\theta^2),

with state :math:`s = (x\,[\mathrm m], y\,[\mathrm m], \theta\,[\mathrm{rad}])`, control
:math:`u = (v\,[\mathrm{m/s}], \omega\,[\mathrm{rad/s}])`, and the scalar reading
:math:`z_k = m(x_k, y_k) + \eta_k`, :math:`\eta_k \sim \mathcal N(0, \sigma^2)` [nT] on the map
:math:`m` (a :class:`~magnav.maps.grid.GridMap`).

* :func:`fisher_information_map`, :func:`information_summary`: the information of ONE reading at
  each map node, :math:`J = \nabla m \nabla m^\top / \sigma^2` [1/m^2];
* :func:`pcrb`, :func:`episode_pcrb`: the PCRB of Tichavský, Muravchik & Nehorai (1998) along a
  true trajectory; :func:`position_det` (beside the frame's ``det_cov``) and
  :func:`mse_bound_ratio` (the efficiency ratio of a filter).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import convolve

__all__ = ["fisher_information_map", "information_summary", "pcrb", "episode_pcrb",
           "position_det", "mse_bound_ratio", "SUMMARY_KEYS"]

#: Keys of :func:`information_summary`.
SUMMARY_KEYS = ("trace", "det", "max_eig", "min_eig", "crlb_std_min")


# ---------------------------------------------------------------------------- input checks
def _positive(name: str, value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name} must be a positive finite number of {unit}; got {value!r} "
                        f"of type {type(value).__name__}")
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number of {unit}; got {value!r}")
    return v


def _std3(name: str, value: Any, *, allow_zero: bool) -> NDArray[np.float64]:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be three numbers (x [m], y [m], theta [rad]); "
                        f"got {value!r}") from exc
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) = (x [m], y [m], theta [rad]); got "
                         f"shape {a.shape} from {value!r}")
    bad = ~np.isfinite(a) | ((a < 0) if allow_zero else (a <= 0))
    if np.any(bad):
        need = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be three {need} finite standard deviations; got "
                         f"{value!r}")
    return a


def _array(name: str, value: Any, shape_tail: tuple[int, ...], what: str) -> NDArray[np.float64]:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array of {what}; got {value!r}") from exc
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        raise ValueError(f"{name} must have shape (n, {', '.join(map(str, shape_tail))}) "
                         f"({what}); got shape {a.shape}")
    bad = ~np.isfinite(a)
    if np.any(bad):
        row = int(np.argwhere(bad)[0][0])
        raise ValueError(f"{name} contains {int(bad.sum())} NaN/inf value(s), first in row "
                         f"{row}: {a[row].tolist()!r}")
    return a


# ---------------------------------------------------------------------------- map information
def fisher_information_map(field, sigma: float) -> NDArray[np.float64]:
    r"""Fisher information of one reading at every map node.

    .. math::
        J(x_i, y_j) = \frac{\nabla m\, \nabla m^\top}{\sigma^2}
        = \frac{1}{\sigma^2}\begin{pmatrix} m_x^2 & m_x m_y \\ m_x m_y & m_y^2\end{pmatrix}
        \quad [1/\mathrm{m}^2],

    with :math:`(m_x, m_y)` = ``field.gradient`` [nT/m] at the node (for a bilinear map the
    gradient of the cell above/right of the node).

    Parameters
    ----------
    field : GridMap
        The map [nT].
    sigma : float
        Reading noise standard deviation [nT], positive.

    Returns
    -------
    ndarray, shape (ny, nx, 2, 2)
        ``J[j, i]`` at node ``(x[i], y[j])``; rank one (one scalar reading constrains one
        direction only).
    """
    s = _positive("sigma", sigma, "nT")
    xx, yy = np.meshgrid(field.x, field.y)  # (ny, nx)
    gx, gy = field.gradient(xx, yy)
    g = np.stack([gx, gy], axis=-1) / s
    return g[..., :, None] * g[..., None, :]


def information_summary(field, sigma: float, *, window: int = 1) -> dict[str, NDArray]:
    r"""Scalar summaries of the map's information, arrays of shape (ny, nx).

    With ``window = w`` (odd) the information at a node is that of one reading at every node of
    the ``w x w`` patch centred on it (truncated at the map edge),
    :math:`J_w = \sum_{\text{patch}} \nabla m \nabla m^\top / \sigma^2`; ``w = 1`` is one
    reading (:func:`fisher_information_map`), whose matrix has rank one, so ``det`` and
    ``min_eig`` are exactly 0 there: a single reading says nothing across the gradient. With
    :math:`\lambda_{\max} \ge \lambda_{\min}` the eigenvalues of :math:`J_w`:

    * ``"trace"`` :math:`= \lambda_{\max} + \lambda_{\min}` [1/m^2]
      (:math:`|\nabla m|^2/\sigma^2` for one reading);
    * ``"det"`` [1/m^4]; ``"max_eig"``, ``"min_eig"`` (the weakest direction) [1/m^2];
    * ``"crlb_std_min"`` :math:`= 1/\sqrt{\lambda_{\max}}` [m], the smallest standard deviation
      any unbiased estimator can reach along the best direction (+inf where the gradient
      vanishes, e.g. on a flat map: no information).

    Parameters
    ----------
    field : GridMap
        The map [nT].
    sigma : float
        Reading noise standard deviation [nT].
    window : int
        Odd patch width in nodes, >= 1.

    Returns
    -------
    dict
        Keys :data:`SUMMARY_KEYS`.
    """
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1 \
            or window % 2 == 0:
        raise ValueError(f"window must be an odd integer >= 1; got {window!r}")
    J = fisher_information_map(field, sigma)
    a, b, c = J[..., 0, 0], J[..., 0, 1], J[..., 1, 1]
    if window > 1:
        k = np.ones((window, window))
        a, b, c = (convolve(t, k, mode="constant", cval=0.0) for t in (a, b, c))
    tr = a + c
    if window == 1:  # rank one: exact zeros rather than rounding residue
        det = np.zeros_like(tr)
        lmax, lmin = tr.copy(), np.zeros_like(tr)
    else:
        det = np.maximum(a * c - b * b, 0.0)
        r = np.hypot(0.5 * (a - c), b)
        lmax = 0.5 * tr + r
        lmin = np.where(lmax > 0, det / np.where(lmax > 0, lmax, 1.0), 0.0)  # stable small root

    std_min = np.full(lmax.shape, np.inf)
    np.divide(1.0, np.sqrt(lmax), out=std_min, where=lmax > 0)
    return {"trace": tr, "det": det, "max_eig": lmax, "min_eig": lmin, "crlb_std_min": std_min}


# ---------------------------------------------------------------------------- PCRB
def pcrb(field, states: ArrayLike, controls: ArrayLike, *, init_std: Sequence[float],
         motion_std: Sequence[float], sigma: float, dt: float) -> NDArray[np.float64]:
    r"""Posterior Cramér-Rao bound of the unicycle / magnetometer model along a true trajectory.

    The recursion of Tichavský et al. (1998) for the information :math:`J_k` with additive
    Gaussian noise and Jacobians evaluated at the true states,

    .. math::
        J_{k+1} = Q^{-1} + \frac{H_{k+1}^\top H_{k+1}}{\sigma^2}
        - Q^{-1} F_k (J_k + F_k^\top Q^{-1} F_k)^{-1} F_k^\top Q^{-1}
        = (Q + F_k J_k^{-1} F_k^\top)^{-1} + \frac{H_{k+1}^\top H_{k+1}}{\sigma^2},

    is evaluated in its equivalent covariance form (valid when :math:`P_0` is singular, e.g. a
    known heading, ``init_std[2] = 0``):

    .. math::
        P_0 &= \operatorname{diag}(\mathrm{init\_std}^2), \\
        P^-_{k+1} &= F_k P_k F_k^\top + Q,\quad Q = \operatorname{diag}(\mathrm{motion\_std}^2),\\
        P_{k+1} &= P^-_{k+1} - \frac{P^-_{k+1} H_{k+1}^\top H_{k+1} P^-_{k+1}}
                   {H_{k+1} P^-_{k+1} H_{k+1}^\top + \sigma^2},

    with :math:`F_k = \partial f/\partial s` at the true pose :math:`s_k` and control
    :math:`(v_k, \omega_k)`,

    .. math::
        F_k = \begin{pmatrix} 1 & 0 & -v_k \sin\theta_k \Delta t \\
                              0 & 1 & v_k \cos\theta_k \Delta t \\ 0 & 0 & 1 \end{pmatrix},
        \qquad H_{k+1} = (m_x, m_y, 0)\big|_{(x_{k+1}, y_{k+1})}\ [\mathrm{nT/m}],

    and each :math:`P_k` symmetrised. Along a fixed true trajectory this is the bound of the
    linearised (EKF-at-truth) model; the Bayesian PCRB averages the Jacobians over the prior of
    trajectories, and assumes the true start is drawn from :math:`\mathcal N(\cdot, P_0)`.

    Parameters
    ----------
    field : GridMap
        The map [nT]; its gradient gives :math:`H`.
    states : array_like, shape (K+1, 3)
        True poses (x [m], y [m], theta [rad]) from the start; every position on the map.
    controls : array_like, shape (K, 2)
        ``(v [m/s], omega [rad/s])`` applied from ``states[k]`` to ``states[k+1]``.
    init_std : (float, float, float)
        Prior standard deviations [m, m, rad], non-negative.
    motion_std : (float, float, float)
        Motion noise standard deviations [m, m, rad], positive.
    sigma : float
        Reading noise standard deviation [nT], positive.
    dt : float
        Time step [s], positive.

    Returns
    -------
    ndarray, shape (K, 3, 3)
        Entry ``k`` is :math:`P_{k+1}` [m^2, m rad, rad^2], the bound after the prediction and
        the update of step ``k + 1``.
    """
    s = _positive("sigma", sigma, "nT")
    dts = _positive("dt", dt, "s")
    p0 = _std3("init_std", init_std, allow_zero=True)
    q = _std3("motion_std", motion_std, allow_zero=False)
    st = _array("states", states, (3,), "poses (x, y, theta) from the start")
    u = _array("controls", controls, (2,), "controls (v, omega)")
    if st.shape[0] < 1:
        raise ValueError("states must hold at least the start pose; got 0 rows")
    if u.shape[0] != st.shape[0] - 1:
        raise ValueError(f"controls must have one row fewer than states (K = len(states) - 1 "
                         f"= {st.shape[0] - 1}); got {u.shape[0]} rows")
    inside = field.contains(st[:, 0], st[:, 1])
    if not np.all(inside):
        k = int(np.argmin(inside))
        x0, x1, y0, y1 = field.extent
        raise ValueError(f"states[{k}] = {st[k].tolist()!r} is off the map x in [{x0:g}, "
                         f"{x1:g}], y in [{y0:g}, {y1:g}] m ({int((~inside).sum())} state(s) "
                         "off the map)")
    n = u.shape[0]
    gx, gy = field.gradient(st[1:, 0], st[1:, 1])
    a13 = -u[:, 0] * np.sin(st[:-1, 2]) * dts
    a23 = u[:, 0] * np.cos(st[:-1, 2]) * dts
    Q = np.diag(q * q)
    P = np.diag(p0 * p0)
    F = np.eye(3)
    H = np.zeros(3)
    out = np.empty((n, 3, 3))
    for k in range(n):
        F[0, 2], F[1, 2] = a13[k], a23[k]
        P = F @ P @ F.T + Q
        H[0], H[1] = gx[k], gy[k]
        ph = P @ H
        P = P - np.outer(ph, ph) / (H @ ph + s * s)
        P = 0.5 * (P + P.T)
        out[k] = P
    return out


_ATTRS = ("start", "init_std", "motion_std", "sigma", "dt")


def episode_pcrb(field, df) -> NDArray[np.float64]:
    """:func:`pcrb` along a ``magnav.sim.episode.run_episode`` frame.

    ``states`` = ``df.attrs["start"]`` followed by the rows' true ``x, y, theta``; ``controls``
    = the rows' ``v, omega``; ``init_std``, ``motion_std``, ``sigma``, ``dt`` from ``df.attrs``.

    Returns
    -------
    ndarray, shape (len(df), 3, 3)
        Row ``k`` is the bound after the step of row ``k``.
    """
    attrs = getattr(df, "attrs", None)
    if not isinstance(attrs, dict):
        raise TypeError(f"df must be a run_episode frame with .attrs; got {type(df).__name__}")
    missing = [k for k in _ATTRS if k not in attrs]
    if missing:
        raise ValueError(f"df.attrs lacks {missing!r} (needs {list(_ATTRS)!r}, as set by "
                         "run_episode)")
    for c in ("x", "y", "theta", "v", "omega"):
        if c not in df:
            raise ValueError(f"df lacks column {c!r}")
    start = np.asarray(attrs["start"], dtype=float).reshape(1, -1)
    rows = np.column_stack([np.asarray(df[c], dtype=float) for c in ("x", "y", "theta")])
    states = np.vstack([start, rows.reshape(-1, 3)])
    controls = np.column_stack([np.asarray(df[c], dtype=float) for c in ("v", "omega")])
    return pcrb(field, states, controls.reshape(-1, 2), init_std=attrs["init_std"],
                motion_std=attrs["motion_std"], sigma=attrs["sigma"], dt=attrs["dt"])


def position_det(bounds: ArrayLike) -> NDArray[np.float64]:
    r"""Determinant of the position block of each bound, :math:`P_{xx}P_{yy} - P_{xy}^2` [m^4].

    The quantity to put beside a frame's ``det_cov``. ``bounds`` has shape (K, 3, 3) or
    (K, 2, 2); returns (K,).
    """
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 3 or b.shape[1:] not in ((3, 3), (2, 2)):
        raise ValueError(f"bounds must have shape (K, 3, 3) or (K, 2, 2); got {b.shape}")
    return b[:, 0, 0] * b[:, 1, 1] - b[:, 0, 1] * b[:, 1, 0]


def mse_bound_ratio(df, bounds) -> float:
    r"""Efficiency ratio: mean squared position error over the mean trace of the bound.

    .. math::
        \rho = \frac{\frac1K\sum_k (x_k - \hat x_k)^2 + (y_k - \hat y_k)^2}
                    {\frac1K\sum_k P_{k,xx} + P_{k,yy}}.

    For any unbiased estimator the expected numerator is at least the denominator, so
    :math:`\rho \ge 1` within Monte Carlo error (:math:`\rho \approx 1` for an efficient
    filter) -- provided the truth is distributed as the bound assumes, in particular the true
    start drawn from the prior :math:`\mathcal N(\text{init\_mean}, P_0)`. A run whose true
    start IS the prior mean (``run_episode``'s default) is not such a draw: its error can be far
    below the bound.

    Parameters
    ----------
    df : frame, or sequence of frames
        ``run_episode`` output(s) with columns ``x, y, x_est, y_est``; a sequence pools every
        step of every frame.
    bounds : array (K, 3, 3), or sequence of them
        The bounds of ``df`` (:func:`episode_pcrb`), one per row.

    Returns
    -------
    float
    """
    frames = list(df) if isinstance(df, (list, tuple)) else [df]
    bl = list(bounds) if isinstance(df, (list, tuple)) else [bounds]
    if len(frames) != len(bl):
        raise ValueError(f"df and bounds must pair up; got {len(frames)} frame(s) and "
                         f"{len(bl)} bound array(s)")
    se, tr = [], []
    for i, (f, b) in enumerate(zip(frames, bl, strict=True)):
        b = np.asarray(b, dtype=float)
        e2 = ((np.asarray(f["x"], dtype=float) - np.asarray(f["x_est"], dtype=float)) ** 2
              + (np.asarray(f["y"], dtype=float) - np.asarray(f["y_est"], dtype=float)) ** 2)
        if b.ndim != 3 or b.shape[0] != e2.size or b.shape[1] < 2 or b.shape[2] < 2:
            raise ValueError(f"bounds[{i}] must have shape ({e2.size}, 3, 3) for a frame of "
                             f"{e2.size} rows; got {b.shape}")
        se.append(e2)
        tr.append(b[:, 0, 0] + b[:, 1, 1])
    se_all, tr_all = np.concatenate(se), np.concatenate(tr)
    if se_all.size == 0:
        raise ValueError("no steps: the frame(s) are empty")
    if not (np.all(np.isfinite(se_all)) and np.all(np.isfinite(tr_all))):
        raise ValueError("non-finite squared errors or bounds")
    return float(se_all.mean() / tr_all.mean())
