r"""Arrival probabilities and credible disks of a belief: particle sets and Gaussians.

* :func:`goal_probability`: the belief's probability of being within ``radius`` of the goal,
  the weight of the particles inside the disk,

  .. math:: P_{goal} = \sum_i w_i\,[\lVert p_i - g\rVert < r];

* :func:`credible_level`: the smallest credible level :math:`c` whose disk around the estimate
  :math:`\bar p` holds a point q, :math:`c(q) = \sum_i w_i [\lVert p_i - \bar p\rVert <
  \lVert q - \bar p\rVert]`. For the true position of a calibrated belief it is uniform on
  [0, 1], so the fraction of steps with :math:`c \le 0.95` is the coverage of the 95 % disk;
* :func:`disk_probability`: the probability that a Gaussian position error
  :math:`e \sim \mathcal N(0, P)` (2 x 2) lies within ``radius`` r, what the predicted
  covariance (or the posterior Cramér-Rao bound) at the goal allows a robot whose estimate
  ends at the goal's centre. With the eigenvalues :math:`\lambda_1 \ge \lambda_2` of P,
  :math:`P(\lambda_1 z_1^2 + \lambda_2 z_2^2 < r^2)` for standard normal z; conditioning on
  :math:`z_1 = a\sin\theta`, :math:`a = r/\sqrt{\lambda_1}`, removes the square-root end
  points and leaves a smooth integral,

  .. math:: P(\lVert e\rVert < r) = \int_{-\pi/2}^{\pi/2} \varphi(a\sin\theta)\,
            \operatorname{erf}\!\Big(\frac{r\cos\theta}{\sqrt{2\lambda_2}}\Big)\,
            a\cos\theta\,d\theta,

  evaluated by Gauss-Legendre quadrature on :math:`64 + 16\lceil a\rceil` nodes (error below
  1e-12 for axis ratios up to 1000, tested against the isotropic closed form
  :math:`1 - e^{-r^2/(2\sigma^2)}` and Monte Carlo). :func:`disk_radius` inverts it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq
from scipy.special import erf

__all__ = ["goal_probability", "credible_level", "disk_probability", "disk_radius"]


def goal_probability(particles: ArrayLike, weights: ArrayLike, goal: ArrayLike,
                     radius: float) -> float:
    """Weight of the particles (N, 3) within ``radius`` [m] of ``goal`` (x, y) [m] (at most 1:
    normalised weights can sum to one ulp above it)."""
    p = np.asarray(particles, dtype=float)
    w = np.asarray(weights, dtype=float)
    g = np.asarray(goal, dtype=float)
    inside = np.hypot(p[:, 0] - g[0], p[:, 1] - g[1]) < radius
    return min(float(np.sum(w[inside])), 1.0)


def credible_level(particles: ArrayLike, weights: ArrayLike, centre: ArrayLike,
                   point: ArrayLike) -> float:
    """The weight of the particles closer to ``centre`` (x, y) than ``point`` (x, y): the
    smallest credible level whose disk around ``centre`` holds ``point`` (module docstring)."""
    p = np.asarray(particles, dtype=float)
    w = np.asarray(weights, dtype=float)
    c = np.asarray(centre, dtype=float)
    q = np.asarray(point, dtype=float)
    d = np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])
    return float(np.sum(w[d < np.hypot(q[0] - c[0], q[1] - c[1])]))


def disk_probability(cov: ArrayLike, radius: float) -> NDArray | float:
    """P(|e| < ``radius``) for e ~ N(0, ``cov``), ``cov`` (..., 2, 2) [m^2] (or the position
    block of (..., 3, 3)); a float for one covariance (module docstring).

    Raises
    ------
    ValueError
        ``radius`` not positive, or a covariance that is not positive definite.
    """
    if not radius > 0:
        raise ValueError(f"radius must be > 0 m; got {radius!r}")
    c = np.asarray(cov, dtype=float)[..., :2, :2]
    a, b, d = c[..., 0, 0], 0.5 * (c[..., 0, 1] + c[..., 1, 0]), c[..., 1, 1]
    if not (np.all(a > 0) and np.all(a * d - b * b > 0)):
        raise ValueError("cov must be positive definite (a collapsed or invalid covariance)")
    half = np.hypot(0.5 * (a - d), b)
    lam1 = 0.5 * (a + d) + half
    lam2 = (a * d - b * b) / lam1  # the product of the eigenvalues is det P (no cancellation)
    s1 = radius / np.sqrt(lam1)
    x, w = _gauss_legendre(64 + 16 * int(np.ceil(np.max(s1))))
    th, wt = 0.5 * np.pi * x, 0.5 * np.pi * w
    s1, s2 = s1[..., None], (radius / np.sqrt(2.0 * lam2))[..., None]
    f = np.exp(-0.5 * (s1 * np.sin(th)) ** 2) * erf(s2 * np.cos(th)) * s1 * np.cos(th)
    out = np.minimum(np.sum(wt * f, axis=-1) / np.sqrt(2.0 * np.pi), 1.0)
    return float(out) if out.ndim == 0 else out


@lru_cache(maxsize=64)
def _gauss_legendre(n: int) -> tuple[NDArray, NDArray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (computed once per n)."""
    return np.polynomial.legendre.leggauss(n)


def disk_radius(cov: ArrayLike, level: float) -> float:
    """The radius [m] of the disk around the mean that holds ``level`` of N(0, ``cov``)."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    c = np.asarray(cov, dtype=float)[:2, :2]
    hi = 10.0 * float(np.sqrt(np.trace(c))) + 1e-300
    return float(brentq(lambda r: disk_probability(c, r) - level, 0.0 + 1e-300, hi,
                        xtol=1e-14 * hi, rtol=1e-13))
