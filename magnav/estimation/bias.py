r"""A first-order Gauss-Markov (FOGM) bias of the reading, marginalised inside each particle.

The reading model with an additive bias :math:`b` [nT] (a map offset, a sensor offset, the
diurnal field; MagNav.jl's "catch-all" FOGM state, ``mpf.jl``):

.. math::

    z_k = m(x_k, y_k) + b_k + v_k,\quad v_k \sim \mathcal N(0, \sigma^2),\qquad
    b_{k+1} = \phi\, b_k + w_k,\quad \phi = e^{-\Delta t/\tau},\quad
    \operatorname{Var}(w_k) = q = \sigma_b^2 (1 - \phi^2),

stationary :math:`b \sim \mathcal N(0, \sigma_b^2)`, the prior at :math:`k = 0`; ``tau = inf``
is a constant offset (:math:`\phi = 1`, :math:`q = 0`) of prior standard deviation
:math:`\sigma_b`. The reading is linear in :math:`b`, so given a particle's pose the bias is
Gaussian and a Kalman filter tracks it exactly (Rao-Blackwellisation, Doucet et al. 2000;
Schön et al. 2005): particle :math:`i` carries the mean :math:`\hat b_i`, and because the
measurement matrix of the bias is 1 for every particle, every particle's variance follows the
same recursion, so one scalar :math:`P` serves them all:

.. math::

    \hat b_i^- = \phi\,\hat b_i,\quad P^- = \phi^2 P + q,\qquad
    S = \sigma^2 + P^-,\quad K = P^-/S,

    \log w_i \mathrel{+}= \log\mathcal N\big(z;\ m(x_i, y_i) + \hat b_i^-,\ S\big),\qquad
    \hat b_i = \hat b_i^- + K\,\big(z - m(x_i, y_i) - \hat b_i^-\big),\quad P = (1 - K) P^-.

The particle weight is the *marginal* likelihood of the reading with the bias integrated out,
so the position belief (and the Boers entropy computed from these likelihoods) is that of the
pose with the bias marginalised. The bias belief is the mixture
:math:`\sum_i w_i\,\mathcal N(\hat b_i, P)`: mean :math:`\bar b = \sum_i w_i \hat b_i`,
variance :math:`P + \sum_i w_i (\hat b_i - \bar b)^2` (:func:`bias_moments`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from magnav.validate import check_number

__all__ = ["FOGMBias", "bias_moments", "BIAS_MODELS", "fogm_bias"]

#: Values of ``bias_model`` (:func:`magnav.sim.episode.run_episode`): None is the paper's
#: filter (no bias state: the reading is :math:`m(x, y) + v`).
BIAS_MODELS = (None, "fogm")


@dataclass(frozen=True)
class FOGMBias:
    r"""The FOGM bias model of the module docstring.

    Parameters
    ----------
    sigma : float
        Stationary standard deviation :math:`\sigma_b` [nT] (also the prior's at k = 0).
    tau : float
        Correlation time :math:`\tau` [s]; ``math.inf`` for a constant offset.
    dt : float
        Time step [s].
    """

    sigma: float
    tau: float
    dt: float

    def __post_init__(self) -> None:
        check_number("fogm_sigma", self.sigma, minimum=0.0, exclusive=True)
        if not (isinstance(self.tau, (int, float)) and not isinstance(self.tau, bool)
                and self.tau > 0 and not math.isnan(self.tau)):
            raise ValueError(f"fogm_tau must be a positive number of seconds (math.inf for a "
                             f"constant offset); got {self.tau!r}")
        check_number("dt", self.dt, minimum=0.0, exclusive=True)

    @property
    def phi(self) -> float:
        r""":math:`\phi = e^{-\Delta t/\tau}` (1 for a constant offset)."""
        return 1.0 if math.isinf(self.tau) else math.exp(-self.dt / self.tau)

    @property
    def q(self) -> float:
        r"""Process noise :math:`\sigma_b^2 (1 - \phi^2)` [nT^2] (0 for a constant offset)."""
        return 0.0 if math.isinf(self.tau) else self.sigma ** 2 * -math.expm1(
            -2.0 * self.dt / self.tau)

    def prior(self, n: int) -> tuple[NDArray, float]:
        """The prior of ``n`` particles: means 0 [nT] and the variance :math:`\\sigma_b^2`."""
        return np.zeros(n), self.sigma ** 2

    def predict_var(self, var: float) -> float:
        r""":math:`\phi^2 P + q` [nT^2]: the variance one step on."""
        phi = self.phi
        return phi * phi * var + self.q

    def predict(self, means: NDArray, var: float) -> tuple[NDArray, float]:
        r"""(:math:`\phi\hat b`, :math:`\phi^2 P + q`): one step of the bias dynamics."""
        phi = self.phi
        return (means if phi == 1.0 else phi * means), self.predict_var(var)

    @staticmethod
    def update(means: NDArray, var: float, innovation: NDArray, sigma: float,
               responsibility: NDArray | float = 1.0) -> tuple[NDArray, float]:
        r"""The Kalman update (:math:`\hat b_i + K r_i`, :math:`(1 - K) P^-`) with the
        innovations :math:`r_i = z - m(x_i, y_i) - \hat b_i^-` [nT]; ``responsibility`` (the
        posterior probability that the reading is not an outlier, per particle, with the robust
        filter's mixture) scales the mean's correction."""
        gain = var / (sigma * sigma + var)
        return means + (gain * responsibility) * innovation, (1.0 - gain) * var


def bias_moments(means: NDArray, var: float, weights: NDArray) -> tuple[float, float]:
    """(mean, standard deviation) [nT] of the mixture :math:`\\sum_i w_i N(\\hat b_i, P)`."""
    mean = float(np.dot(weights, means))
    spread = float(np.dot(weights, np.square(means - mean)))
    return mean, math.sqrt(var + max(spread, 0.0))


def fogm_bias(bias_model: str | None, fogm_sigma: float, fogm_tau: float,
              dt: float) -> FOGMBias | None:
    """The bias model of a run from its parameters (None for the paper's filter)."""
    if bias_model not in BIAS_MODELS:
        raise ValueError(f"bias_model must be one of {BIAS_MODELS}; got {bias_model!r}")
    if bias_model is None:
        return None
    return FOGMBias(float(fogm_sigma), float(fogm_tau), float(dt))
