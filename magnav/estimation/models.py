r"""Motion and measurement models.

Motion: the unicycle (differential-drive) model of the paper, eqs. (2)-(4),

.. math::
    x_{k+1} &= x_k + V \cos\theta_k \,\Delta t + \epsilon_x \\
    y_{k+1} &= y_k + V \sin\theta_k \,\Delta t + \epsilon_y \\
    \theta_{k+1} &= \operatorname{wrap}(\theta_k + \omega \Delta t + \epsilon_\theta)

with :math:`\epsilon \sim \mathcal N(0, Q)`, :math:`Q = \operatorname{diag}(\sigma_x^2,
\sigma_y^2, \sigma_\theta^2)`. Measurement: a scalar magnetometer reading the map,
:math:`z_k \sim \mathcal N(m(x_k, y_k), \sigma^2)` in nT.

States are arrays of shape ``(..., 3)`` holding ``(x [m], y [m], theta [rad])``; every function
broadcasts over the leading axes (particles, actions, hypotheses).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.angles import wrap_angle
from magnav.params import PAPER_DT, PAPER_MOTION_STD, PAPER_SIGMA_NT
from magnav.validate import check_number, check_vector

__all__ = ["MotionModel", "MeasurementModel", "unicycle_mean", "expected_positions",
           "evaluate_clamped", "LOG_2PI"]

LOG_2PI = float(np.log(2.0 * np.pi))
TWO_PI = 2.0 * np.pi


def unicycle_mean(states: ArrayLike, v: ArrayLike, omega: ArrayLike, dt: float) -> NDArray:
    r"""Noise-free unicycle step :math:`f(x, u)`, heading wrapped to (-pi, pi].

    Parameters
    ----------
    states : array_like, shape (..., 3)
        Poses (x [m], y [m], theta [rad]).
    v, omega : array_like
        Linear [m/s] and angular [rad/s] velocity, broadcastable to ``states.shape[:-1]``.
    dt : float
        Time step [s].

    Returns
    -------
    ndarray, shape broadcast(states.shape[:-1], v, omega) + (3,)
    """
    s = np.asarray(states, dtype=float)
    if s.shape[-1:] != (3,):
        raise ValueError(f"states must have shape (..., 3) = (x, y, theta); got {s.shape}")
    if np.ndim(v) == 0 and np.ndim(omega) == 0:  # the filter's case: one control, no broadcast
        th = s[..., 2]
        out = np.empty(s.shape)
        out[..., 0] = s[..., 0] + v * np.cos(th) * dt
        out[..., 1] = s[..., 1] + v * np.sin(th) * dt
        out[..., 2] = wrap_angle(th + omega * dt)
        return out
    v = np.asarray(v, dtype=float)
    omega = np.asarray(omega, dtype=float)
    th = s[..., 2]
    x = s[..., 0] + v * np.cos(th) * dt
    y = s[..., 1] + v * np.sin(th) * dt
    t = wrap_angle(th + omega * dt)
    x, y, t = np.broadcast_arrays(x, y, t)
    return np.stack([x, y, t], axis=-1)


def expected_positions(mean: ArrayLike, v: float, omegas: ArrayLike, dt: float) -> NDArray:
    r"""Expected positions (A, 2) [m] after one step of each action from the pose ``mean``.

    .. math:: \hat x_{k+1} = \bar x + V\Delta t \cos(\bar\theta + \omega_a\Delta t),\quad
              \hat y_{k+1} = \bar y + V\Delta t \sin(\bar\theta + \omega_a\Delta t)

    (paper eqs. 15-16 with the :math:`\Delta t` on V that is missing in print,
    ``docs/corrections.md#expected-position``): ``mean`` = (x [m], y [m], theta [rad]),
    ``omegas`` the actions' turn rates [rad/s], ``v`` [m/s], ``dt`` [s].
    """
    m = np.asarray(mean, dtype=float)
    h = m[2] + np.asarray(omegas, dtype=float) * dt
    step = v * dt
    return np.column_stack([m[0] + step * np.cos(h), m[1] + step * np.sin(h)])


@dataclass(frozen=True)
class MotionModel:
    """Unicycle motion model with additive Gaussian noise.

    Parameters
    ----------
    dt : float
        Time step [s]; the paper runs at 10 Hz, ``dt = 0.1``.
    noise_std : tuple of float
        Standard deviations (sigma_x [m], sigma_y [m], sigma_theta [rad]) of the additive noise;
        the paper's (0.01 m, 0.01 m, 0.15 deg).
    """

    dt: float = PAPER_DT
    noise_std: tuple[float, float, float] = PAPER_MOTION_STD

    def __post_init__(self) -> None:
        std = check_vector("noise_std", self.noise_std, 3)
        if np.any(std <= 0):
            raise ValueError("noise_std must be three positive finite numbers; "
                             f"got {self.noise_std!r}")
        check_number("dt", self.dt, minimum=0.0, exclusive=True)

    @cached_property
    def std(self) -> NDArray:
        """Noise standard deviations as a read-only array (3,) (computed once: the compiled
        cycle reads it several times per step)."""
        std = np.array(self.noise_std, dtype=float)
        std.setflags(write=False)
        return std

    @cached_property
    def log_norm(self) -> float:
        r"""Log normalising constant :math:`-\tfrac12 \log((2\pi)^3 \det Q)` [log 1/(m^2 rad)]."""
        return float(-1.5 * LOG_2PI - np.log(self.std).sum())

    def mean(self, states: ArrayLike, v: ArrayLike, omega: ArrayLike) -> NDArray:
        """Noise-free prediction :math:`f(x, u)`; see :func:`unicycle_mean`."""
        return unicycle_mean(states, v, omega, self.dt)

    def sample(self, states: ArrayLike, v: ArrayLike, omega: ArrayLike, rng: np.random.Generator,
               noise: ArrayLike | None = None) -> NDArray:
        """Draw :math:`x_{k+1} \\sim \\mathcal N(f(x_k, u), Q)`.

        ``noise`` (standard-normal draws of the output's shape) can be passed instead of ``rng``
        draws, so that several actions can share the same random numbers.
        """
        mu = self.mean(states, v, omega)
        if noise is None:
            if not isinstance(rng, np.random.Generator):
                raise TypeError("rng must be a numpy.random.Generator")
            noise = rng.standard_normal(mu.shape)
        mu += np.asarray(noise) * self.std
        mu[..., 2] = wrap_angle(mu[..., 2])
        return mu

    def log_transition(self, x_new: ArrayLike, x_old: ArrayLike, v: ArrayLike,
                       omega: ArrayLike) -> NDArray:
        r"""Log transition density matrix :math:`\log p(x_k^i \mid x_{k-1}^j, u)`.

        .. math::
            \log p(x^i \mid x^j) = -\tfrac12 \sum_d \left(\frac{\Delta_d}{\sigma_d}\right)^2
            - \tfrac12 \log\left((2\pi)^3 \det Q\right),\quad
            \Delta = x^i - f(x^j, u),\ \Delta_\theta \text{ wrapped to } (-\pi, \pi].

        Parameters
        ----------
        x_new : array_like, shape (..., N, 3)
            Propagated particles :math:`x_k^i`.
        x_old : array_like, shape (..., M, 3)
            Particles :math:`x_{k-1}^j` they were propagated from.
        v, omega : array_like
            Control (scalars, or broadcastable to the leading axes ``...``).

        Returns
        -------
        ndarray, shape (..., N, M)
            Entry ``[..., i, j]`` in nats (log of a density in 1/(m^2 rad)).
        """
        x_new = np.asarray(x_new, dtype=float)
        v = np.asarray(v, dtype=float)[..., None]
        omega = np.asarray(omega, dtype=float)[..., None]
        mu = self.mean(x_old, v, omega) / self.std  # (..., M, 3), noise-scaled
        xs = x_new / self.std
        out = np.square(xs[..., :, None, 0] - mu[..., None, :, 0])
        out += np.square(xs[..., :, None, 1] - mu[..., None, :, 1])
        dth = x_new[..., :, None, 2] - mu[..., None, :, 2] * self.std[2]
        dth -= TWO_PI * np.rint(dth / TWO_PI)  # wrapped to [-pi, pi]
        out += np.square(dth / self.std[2])
        out *= -0.5
        out += self.log_norm
        return out


def evaluate_clamped(field, px: ArrayLike, py: ArrayLike) -> tuple[NDArray, NDArray]:
    """Map values at points clamped into the map, and a mask of the points inside it.

    Returns ``(values [nT], inside)``; ``values`` at outside points are those of the nearest
    boundary point. Used where a particle (not the true robot) may wander off the map.
    """
    if hasattr(field, "evaluate_clamped"):
        return field.evaluate_clamped(px, py)
    px = np.asarray(px, dtype=float)
    py = np.asarray(py, dtype=float)
    if np.isnan(px).any() or np.isnan(py).any():
        raise ValueError("NaN particle coordinate: the particle set is corrupt")
    x0, x1, y0, y1 = field.extent
    cx = np.clip(px, x0, x1)
    cy = np.clip(py, y0, y1)
    inside = (cx == px) & (cy == py)
    return np.asarray(field(cx, cy), dtype=float), inside


@dataclass(frozen=True)
class MeasurementModel:
    r"""Gaussian scalar-magnetometer model :math:`z \sim \mathcal N(m(x, y), \sigma^2)`.

    Parameters
    ----------
    sigma : float
        Measurement noise standard deviation [nT]; the paper's 150 nT.
    off_map : {"reject", "clamp"}
        Likelihood of a particle that lies outside the map: "reject" gives it probability 0
        (log-likelihood ``-inf``; the map is the workspace), "clamp" uses the nearest boundary
        value of the map.
    """

    sigma: float = PAPER_SIGMA_NT
    off_map: str = "reject"

    def __post_init__(self) -> None:
        check_number("sigma", self.sigma, minimum=0.0, exclusive=True)
        if self.off_map not in ("reject", "clamp"):
            raise ValueError(f"off_map must be 'reject' or 'clamp'; got {self.off_map!r}")

    def log_likelihood_of_values(self, z: ArrayLike, predicted: ArrayLike) -> NDArray:
        r"""Log-density :math:`\log \mathcal N(z; \hat z, \sigma^2)` [log 1/nT] (broadcasting)."""
        r = (np.asarray(z, dtype=float) - np.asarray(predicted, dtype=float)) / self.sigma
        return -0.5 * r * r - np.log(self.sigma) - 0.5 * LOG_2PI

    def innovations(self, z: float, field, px: ArrayLike, py: ArrayLike,
                    offset: ArrayLike = 0.0) -> tuple[NDArray, NDArray]:
        """``(z - m(x, y) - offset [nT], inside)`` of one reading ``z`` [nT] for particles at
        ``(px, py)`` [m] (``offset``: a predicted bias per particle, :mod:`magnav.estimation.
        bias`; 0 leaves z - m exact), the map clamped (:func:`evaluate_clamped`).

        Raises
        ------
        ValueError
            ``z`` is NaN or infinite.
        """
        z = float(z)
        if not np.isfinite(z):
            raise ValueError(f"measurement z must be a finite number of nT; got {z}")
        values, inside = evaluate_clamped(field, px, py)
        return z - values - offset, inside

    def log_likelihood_of_innovations(self, innov: NDArray, inside: NDArray,
                                      sigma: float | None = None) -> NDArray:
        r""":math:`\log\mathcal N(r; 0, s^2)` [log 1/nT] of the innovations ``innov``, ``s`` =
        ``sigma`` (the model's :math:`\sigma` when None); ``-inf`` where not ``inside`` with
        ``off_map="reject"``."""
        s = self.sigma if sigma is None else sigma
        r = innov / s
        ll = -0.5 * r * r - np.log(s) - 0.5 * LOG_2PI
        if self.off_map == "reject" and not inside.all():
            ll[~inside] = -np.inf
        return ll

    def log_likelihood(self, z: float, field, px: ArrayLike, py: ArrayLike) -> NDArray:
        """Log-likelihood [log 1/nT] of one reading ``z`` [nT] for particles at ``(px, py)`` [m]
        (:meth:`innovations`, :meth:`log_likelihood_of_innovations`).

        Raises
        ------
        ValueError
            ``z`` is NaN or infinite.
        """
        return self.log_likelihood_of_innovations(*self.innovations(z, field, px, py))

    def sample(self, field, px: ArrayLike, py: ArrayLike, rng: np.random.Generator) -> NDArray:
        """Draw readings :math:`z = m(x, y) + \\sigma \\eta` [nT]; the points must be on the map."""
        values = np.asarray(field(px, py), dtype=float)
        return values + self.sigma * rng.standard_normal(values.shape)
