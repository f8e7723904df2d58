r"""Point estimate and spread of a weighted particle set.

The weighted mean of x and y, the circular mean of theta, and the weighted covariance

.. math:: \Sigma = \sum_i w_i d_i d_i^\top,\qquad d_i = x_i - \bar x,

with the heading deviation wrapped to (-pi, pi]; the one numpy implementation (the compiled
twin is reached through :meth:`magnav.estimation.backend.Backend.estimate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from magnav.estimation.angles import circular_mean, wrap_angle

__all__ = ["Estimate", "weighted_estimate"]


@dataclass(frozen=True)
class Estimate:
    """Point estimate and spread of the belief.

    Attributes
    ----------
    mean : ndarray (3,)
        (x [m], y [m], theta [rad]); theta is the weighted circular mean.
    cov : ndarray (3, 3)
        Weighted covariance [m^2, m rad, rad^2] with wrapped heading deviations.
    """

    mean: NDArray
    cov: NDArray

    @property
    def det_pos_cov(self) -> float:
        """Determinant of the 2x2 position covariance [m^4]."""
        return float(np.linalg.det(self.cov[:2, :2]))

    @property
    def det_cov(self) -> float:
        """Determinant of the full 3x3 covariance [m^4 rad^2]."""
        return float(np.linalg.det(self.cov))


def weighted_estimate(particles: NDArray, weights: NDArray) -> Estimate:
    """:class:`Estimate` of a weighted particle set (weights normalised)."""
    mean = np.array([weights @ particles[:, 0], weights @ particles[:, 1],
                     circular_mean(particles[:, 2], weights)])
    d = particles - mean
    d[:, 2] = wrap_angle(d[:, 2])
    cov = (weights[:, None] * d).T @ d
    return Estimate(mean=mean, cov=0.5 * (cov + cov.T))
