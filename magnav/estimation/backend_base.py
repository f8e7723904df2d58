r"""The interface of the backend seam, :class:`Backend`, which is also the numpy reference.

One method per computation of the closed loop that has a compiled twin; each calls the readable
reference named in its docstring (with its equation). :mod:`magnav.estimation.backend` is the
seam itself: ``NumpyBackend`` is this class, ``NumbaBackend`` overrides every method with the
kernels of ``magnav._numba``, and ``get_backend`` chooses (module docstring there).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation import ekf, predictive, transfer
from magnav.estimation.eer import (
    EERSpec,
    expected_distance,
    expected_entropy_reduction,
)
from magnav.estimation.entropy import (
    boers_from_log_predictive,
    logsumexp,
    printed_entropy_from_log_pred,
)
from magnav.estimation.estimate import weighted_estimate
from magnav.estimation.resampling import effective_sample_size
from magnav.params import DENSE_MAX_N

__all__ = ["Backend"]


class Backend:
    """The interface: one method per computation (the numpy reference implements it)."""

    name = "numpy"

    def propagate(self, particles: NDArray, v: float, omega: float, motion,
                  rng: np.random.Generator) -> NDArray:
        r""":math:`x' = f(x, u) + \sigma\odot\epsilon`, :math:`\epsilon` (N, 3) standard normal
        from ``rng`` (:meth:`magnav.estimation.models.MotionModel.sample`, paper eqs. 2-4)."""
        return motion.sample(particles, v, omega, rng)

    def weigh(self, particles: NDArray, log_weights: NDArray, z: float, field, measurement
              ) -> tuple[NDArray, NDArray, float]:
        r"""``(ll, a, total)``: :math:`\ell_i = \log\mathcal N(z; m(x_i, y_i), \sigma^2)` (-inf
        off the map with ``off_map="reject"``), :math:`a = \log w + \ell`,
        :math:`\log\sum_i e^{a_i}` (paper eq. 5, :mod:`magnav.estimation.models`)."""
        ll = measurement.log_likelihood(z, field, particles[:, 0], particles[:, 1])
        a = log_weights + ll
        return ll, a, float(logsumexp(a))

    def weigh_offset(self, particles: NDArray, log_weights: NDArray, z: float, field,
                     measurement, offset: NDArray, sigma: float
                     ) -> tuple[NDArray, NDArray, float, NDArray]:
        r"""``(ll, a, total, innov)`` with the bias: :math:`\ell_i = \log\mathcal N(z;
        m(x_i, y_i) + o_i, s^2)` (``offset`` :math:`o_i` [nT] per particle, ``sigma`` = s
        [nT]; -inf off the map with ``off_map="reject"``), :math:`a = \log w + \ell`, its
        log-sum-exp and the innovations :math:`z - m(x_i, y_i) - o_i` [nT]
        (:mod:`magnav.estimation.bias`)."""
        innov, inside = measurement.innovations(z, field, particles[:, 0], particles[:, 1],
                                                offset)
        ll = measurement.log_likelihood_of_innovations(innov, inside, sigma)
        a = log_weights + ll
        return ll, a, float(logsumexp(a)), innov

    def log_predictive(self, x_new: NDArray, x_old: NDArray, log_w_prev: NDArray, *, motion,
                       v: float, omega: float, method: str = "auto",
                       cutoff_sigma: float = 7.0) -> NDArray:
        r""":math:`\ell_i` [nats] (N,) by ``method`` (module docstring;
        :mod:`magnav.estimation.predictive`)."""
        return predictive.log_predictive(x_new, x_old, log_w_prev, motion=motion, v=v,
                                         omega=omega, method=method, cutoff_sigma=cutoff_sigma,
                                         dense_max_n=DENSE_MAX_N)

    def entropies(self, log_pred: NDArray, log_w_prev: NDArray,
                  log_likelihood: NDArray | None) -> tuple[float, float]:
        """(Boers entropy, the paper's printed estimate) [nats] from :math:`\\ell_i`
        (:func:`magnav.estimation.entropy.boers_from_log_predictive`, eqs. 19-20 corrected;
        :func:`~magnav.estimation.entropy.printed_entropy_from_log_pred`)."""
        with np.errstate(over="ignore", invalid="ignore"):  # the printed form may be +inf
            printed = printed_entropy_from_log_pred(log_pred, log_w_prev, log_likelihood)
        return float(boers_from_log_predictive(log_pred, log_w_prev, log_likelihood)), printed

    def estimate(self, particles: NDArray, log_weights: NDArray) -> tuple[NDArray, NDArray]:
        """(mean (3,), cov (3, 3)) [m, m, rad] of the weighted set
        (:func:`magnav.estimation.estimate.weighted_estimate`)."""
        est = weighted_estimate(particles, np.exp(log_weights))
        return est.mean, est.cov

    def ess(self, log_weights: NDArray) -> float:
        """Effective sample size :math:`1/\\sum_i w_i^2`
        (:func:`magnav.estimation.resampling.effective_sample_size`)."""
        return effective_sample_size(np.exp(log_weights))

    def eer(self, spec: EERSpec, particles: ArrayLike, weights: ArrayLike,
            rng: np.random.Generator, filter_entropy: float | None = None
            ) -> tuple[NDArray, NDArray]:
        """``(eer [bits], feasible)`` of every action
        (:func:`magnav.estimation.eer.expected_entropy_reduction`, eqs. 21-22 corrected)."""
        return expected_entropy_reduction(spec, particles, weights, rng, filter_entropy)

    def eer_and_distance(self, spec: EERSpec, particles: ArrayLike, weights: ArrayLike,
                         goal: ArrayLike, rng: np.random.Generator,
                         filter_entropy: float | None = None
                         ) -> tuple[NDArray, NDArray, NDArray]:
        """``(eer [bits], feasible, d [m])``: :meth:`eer` and the distance from the expected
        position after each action to ``goal`` (:func:`magnav.estimation.eer.
        expected_distance`, eqs. 15-16)."""
        eer, feasible = self.eer(spec, particles, weights, rng, filter_entropy)
        d = expected_distance(particles, weights, goal, v=spec.v, omegas=spec.omegas,
                              dt=spec.motion.dt)
        return eer, feasible, d

    def covariance_steps(self, p6: NDArray, a13: NDArray, a23: NDArray, gx: NDArray,
                         gy: NDArray, q: tuple[float, float, float], s2: float,
                         active: NDArray | None = None) -> tuple[NDArray, NDArray]:
        """The EKF covariance recursion along nominal paths: position determinants (B, K) and
        the six final entries (6, B) (:func:`magnav.estimation.ekf.covariance_steps`; the
        steps with ``active`` False skipped)."""
        return ekf.covariance_steps(p6, a13, a23, gx, gy, *q, s2, active)

    def edge_transfers(self, field, p0: NDArray, p1: NDArray, *, v: float, dt: float,
                       motion_std: ArrayLike, sigma: float) -> tuple[NDArray, NDArray, NDArray]:
        """Half-edge transfers (E, 2, 6, 6), durations [s] and lengths [m] of straight edges
        ``p0`` -> ``p1`` on ``field`` (:func:`magnav.estimation.transfer.edge_transfers`)."""
        return transfer.edge_transfers(field, p0, p1, v=v, dt=dt, motion_std=motion_std,
                                       sigma=sigma)

    def leg_covariances(self, field, P0: ArrayLike, p0: ArrayLike, p1: ArrayLike, *,
                        v: float, dt: float, motion_std: ArrayLike, sigma: float) -> NDArray:
        """Covariances (B, 3, 3) at the ends of straight legs ``p0`` -> ``p1`` on ``field``
        (:func:`magnav.estimation.transfer.leg_covariances`)."""
        return transfer.leg_covariances(field, P0, p0, p1, v=v, dt=dt, motion_std=motion_std,
                                        sigma=sigma)

    def apply_transfer(self, psi: NDArray, P: NDArray) -> NDArray:
        """Covariances (..., 3, 3) after transfers ``psi`` (..., 6, 6) from ``P``
        (:func:`magnav.estimation.transfer.apply_transfer`)."""
        return transfer.apply_transfer(psi, P)

    def label_search(self, graph: dict, hdist: NDArray, init: tuple, *, lam: float, v: float,
                     logdet_floor: float, band: float, goal_node: int | None = None
                     ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(cost, cov, parent, length)`` of the belief roadmap's label-correcting search
        (:func:`magnav.estimation.transfer.label_search`)."""
        return transfer.label_search(graph, hdist, init, lam=lam, v=v,
                                     logdet_floor=logdet_floor, band=band, goal_node=goal_node)
