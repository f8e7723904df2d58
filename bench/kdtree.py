r"""A kd-tree over the pairs of the truncated predictive sum: a benchmark alternative.

magnav's ``"truncated"`` entropy method sums, for each propagated particle :math:`x_k^i`, the
transition kernel over the predicted means within r (``cutoff_sigma``) noise standard
deviations (:mod:`magnav.estimation.predictive`: a sorted window; the numba backend: a cell
list). This module finds the same pairs with :class:`scipy.spatial.cKDTree`: one tree over the
noise-scaled predicted means :math:`\mu_j = f(x_{k-1}^j, u)/\sigma`, one over the scaled
particles, every pair with :math:`d_{ij} \le r` from ``sparse_distance_matrix``. The heading
is periodic with period :math:`2\pi/\sigma_\theta` (about 2400 in scaled units, so wrap matters
only near +-pi): query points within r of the seam are duplicated shifted by one period (a pair
cannot be found twice since the period exceeds 2r).

Truncation bound (as magnav's): with :math:`S_i` the truncated sum, :math:`W_i` the weight of
the neighbours found and :math:`W` the total weight,

.. math::
    0 \le \ell_i^{exact} - \ell_i^{trunc} \le \delta_i
      = \log\!\Big(1 + \frac{e^{-r^2/2}\,(W - W_i)}{S_i}\Big);

a row with no neighbour, or whose bound exceeds ``row_tol``, is recomputed exactly with
:func:`magnav.estimation.predictive.log_predictive_exact` (its bound is then 0), so the
result is never -inf because of the truncation.

Cost: O(N log N) plus the number of pairs within r, about N (density of the cloud in
noise-scaled units) (4/3) pi r^3: small when the cloud is wide compared with the motion noise,
nothing gained over the dense sum for a converged cloud a few sigma across. Self-contained:
only public magnav functions.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from magnav.estimation.entropy import boers_from_log_predictive, logsumexp
from magnav.estimation.models import MotionModel
from magnav.estimation.predictive import log_predictive_exact

__all__ = ["log_predictive_kdtree", "boers_entropy_kdtree"]

#: a truncated row sum below this is recomputed exactly
TINY = 1e-280


def log_predictive_kdtree(x_new: ArrayLike, x_old: ArrayLike, log_w_prev: ArrayLike, *,
                          motion: MotionModel, v: float, omega: float,
                          cutoff_sigma: float = 7.0, row_tol: float = 1e-3
                          ) -> tuple[NDArray, NDArray, dict]:
    r""":math:`\ell_i` summed over neighbours within ``cutoff_sigma`` (noise-scaled distance).

    Returns
    -------
    log_pred : ndarray (N,)
        Truncated :math:`\ell_i` [nats] (never above the exact value).
    delta : ndarray (N,)
        Per-row bound :math:`\delta_i \ge \ell_i^{exact} - \ell_i^{trunc} \ge 0` (module
        docstring); 0 for rows recomputed exactly.
    info : dict
        ``pairs`` (number of pairs summed), ``exact_rows`` (rows recomputed), ``cutoff``.
    """
    r = float(cutoff_sigma)
    if not r > 0:
        raise ValueError(f"cutoff_sigma must be positive; got {cutoff_sigma}")
    x_new = np.asarray(x_new, dtype=float)
    x_old = np.asarray(x_old, dtype=float)
    lw = np.asarray(log_w_prev, dtype=float)
    n = x_new.shape[0]
    std = motion.std
    y, mu = x_new / std, motion.mean(x_old, v, omega) / std
    period = 2.0 * np.pi / std[2]
    half = 0.5 * period
    if 2.0 * r >= half:
        raise ValueError("cutoff_sigma must be below a quarter of the heading period "
                         f"2 pi / sigma_theta = {period:.4g}")
    # duplicate query points near the heading seam, shifted by one period
    hi = np.flatnonzero(y[:, 2] > half - r)
    lo = np.flatnonzero(y[:, 2] < -half + r)
    q_rows = np.concatenate([np.arange(n), hi, lo])
    q = y
    if hi.size or lo.size:
        q = np.concatenate([y, y[hi] - [0.0, 0.0, period], y[lo] + [0.0, 0.0, period]])
    pairs = cKDTree(q).sparse_distance_matrix(cKDTree(mu), r, output_type="ndarray")
    i = q_rows[pairs["i"]]
    j = pairs["j"]
    d = pairs["v"]
    lmax = lw.max()
    wt = np.exp(lw - lmax)
    wj = wt[j]
    s = np.bincount(i, weights=wj * np.exp(-0.5 * d * d), minlength=n)
    w_in = np.bincount(i, weights=wj, minlength=n)
    w_out = np.maximum(wt.sum() - w_in, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.log1p(math.exp(-0.5 * r * r) * w_out / s)
        out = np.log(s) + lmax + motion.log_norm
    bad = np.flatnonzero(~(s > TINY) | ~(delta <= row_tol))
    if bad.size:
        out[bad] = log_predictive_exact(x_new[bad], x_old, lw, motion=motion, v=v, omega=omega)
        delta[bad] = 0.0
    return out, delta, {"pairs": int(d.size), "exact_rows": int(bad.size), "cutoff": r}


def boers_entropy_kdtree(x_new, x_old, log_w_prev, log_likelihood=None, *, motion: MotionModel,
                         v: float, omega: float, cutoff_sigma: float = 7.0,
                         row_tol: float = 1e-3, return_bound: bool = False):
    r"""Boers entropy [nats] with the kd-tree sums of :func:`log_predictive_kdtree`.

    With ``return_bound`` also the rigorous bound
    :math:`0 \le H^{trunc} - H^{exact} \le \sum_i \omega_i\delta_i`, :math:`\omega = w_{k-1}`
    (no measurement) or the posterior weights (with ``log_likelihood``), and the info dict.
    """
    lw = np.asarray(log_w_prev, dtype=float)
    ll = None if log_likelihood is None else np.asarray(log_likelihood, dtype=float)
    lp, delta, info = log_predictive_kdtree(x_new, x_old, lw, motion=motion, v=v, omega=omega,
                                            cutoff_sigma=cutoff_sigma, row_tol=row_tol)
    h = boers_from_log_predictive(lp, lw, ll)
    if not return_bound:
        return h
    a = lw if ll is None else lw + ll
    om = np.exp(a - logsumexp(a))
    pos = om > 0  # 0 * (-inf) = 0: zero-weight particles
    return h, float(np.dot(om[pos], delta[pos])), info
