r"""Entropy of a particle belief.

Boers et al. (2010) estimate the differential entropy of the filtering density from the
particle set :math:`\{x_k^i, w_k^i\}` and the set :math:`\{x_{k-1}^j, w_{k-1}^j\}` it was
propagated from. In the corrected form (the weight multiplies the log; paper eqs. 19-20 corrected,
``docs/corrections.md#boers-entropy``):

with a measurement :math:`z_k`,

.. math::
    H \approx \log\Big(\sum_i p(z_k \mid x_k^i)\, w_{k-1}^i\Big)
      - \sum_i w_k^i \log\Big(p(z_k \mid x_k^i) \sum_j p(x_k^i \mid x_{k-1}^j)\, w_{k-1}^j\Big),
    \qquad w_k^i \propto p(z_k \mid x_k^i)\, w_{k-1}^i,

and without one,

.. math::
    H \approx -\sum_i w_{k-1}^i \log\Big(\sum_j p(x_k^i \mid x_{k-1}^j)\, w_{k-1}^j\Big).

Everything is evaluated in the log domain with log-sum-exp. Results are in nats; use
:func:`nats_to_bits` for bits (the paper's log base 2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.models import MotionModel

__all__ = ["logsumexp", "boers_entropy", "boers_entropy_log", "gaussian_entropy",
           "gaussian_entropies", "nats_to_bits",
           "bits_to_nats", "unicycle_log_transition", "printed_entropy_from_log_pred",
           "boers_from_log_predictive"]

LN2 = float(np.log(2.0))


def logsumexp(a: ArrayLike, axis: int = -1, keepdims: bool = False) -> NDArray:
    r"""Stable :math:`\log\sum_i e^{a_i}` along ``axis``; ``-inf`` where every term is ``-inf``.

    Same result as :func:`scipy.special.logsumexp` (checked in the tests) without its
    array-API dispatch overhead, which dominates at the filter's sizes.
    """
    a = np.asarray(a, dtype=float)
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True)) + m
    return out if keepdims else np.squeeze(out, axis=axis)


def nats_to_bits(h: ArrayLike) -> NDArray | float:
    """Convert an entropy from nats to bits (divide by ln 2)."""
    return np.asarray(h) / LN2 if np.ndim(h) else float(h) / LN2


def bits_to_nats(h: ArrayLike) -> NDArray | float:
    """Convert an entropy from bits to nats (multiply by ln 2)."""
    return np.asarray(h) * LN2 if np.ndim(h) else float(h) * LN2


def gaussian_entropy(cov: ArrayLike) -> float:
    r"""Differential entropy of a Gaussian [nats].

    .. math:: H(\mathcal N(\mu, \Sigma)) = \tfrac12 \log\left((2\pi e)^n \det\Sigma\right)

    Raises
    ------
    ValueError
        ``cov`` is not square or not positive definite.
    """
    c = np.asarray(cov, dtype=float)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise ValueError(f"cov must be a square matrix; got shape {c.shape}")
    sign, logdet = np.linalg.slogdet(c)
    if sign <= 0:
        raise ValueError("cov is not positive definite")
    return float(_gaussian_entropy_of(c.shape[0], logdet))


def gaussian_entropies(covs: ArrayLike) -> NDArray:
    """:func:`gaussian_entropy` [nats] of a stack of covariances (..., n, n); ``-inf`` for a
    matrix that is not positive definite (a collapsed cloud) instead of an error."""
    c = np.asarray(covs, dtype=float)
    if c.ndim < 2 or c.shape[-1] != c.shape[-2]:
        raise ValueError(f"covs must be square matrices (..., n, n); got shape {c.shape}")
    sign, logdet = np.linalg.slogdet(c)
    return np.where(sign > 0, _gaussian_entropy_of(c.shape[-1], logdet), -np.inf)


def _gaussian_entropy_of(n: int, logdet):
    """:math:`\tfrac12 (n \\log(2\\pi e) + \\log\\det\\Sigma)` [nats]."""
    return 0.5 * (n * np.log(2.0 * np.pi * np.e) + logdet)


def _xlogy_sum(w: NDArray, term: NDArray) -> NDArray | float:
    """Sum over the last axis of ``w * term`` with ``0 * (-inf) = 0`` (zero-weight particles).

    1-D input (the filter's hot path) is a dot product over the positive weights; batched
    input (the planner's actions x hypotheses) a masked sum.
    """
    if w.ndim == 1:
        pos = w > 0
        return float(np.dot(w[pos], term[pos]))
    return np.sum(w * np.where(w > 0, term, 0.0), axis=-1)  # NaN weights stay NaN


def boers_from_log_predictive(log_pred: ArrayLike, log_w_prev: ArrayLike,
                              log_likelihood: ArrayLike | None = None) -> NDArray | float:
    r"""Boers entropy [nats] from the predictive log-densities :math:`\ell_i`.

    The one implementation of the Boers sums (``docs/corrections.md#boers-entropy``; paper
    eqs. ``entropy_current_particle`` and ``entropy_current_particle_no_measurement``, corrected),
    with :math:`\ell_i = \log\sum_j p(x_k^i \mid x_{k-1}^j, u)\, w_{k-1}^j`:

    .. math::
        H = \log\Big(\sum_i p(z_k\mid x_k^i) w_{k-1}^i\Big)
            - \sum_i w_k^i \big(\log p(z_k \mid x_k^i) + \ell_i\big),
        \qquad H = -\sum_i w_{k-1}^i \ell_i \text{ without } z_k.

    Parameters
    ----------
    log_pred : array_like, shape (..., N)
        :math:`\ell_i` [nats], e.g. from :mod:`magnav.estimation.predictive`.
    log_w_prev : array_like, shape (..., N)
        Normalised log-weights :math:`\log w_{k-1}^i` of the propagated set (broadcast against
        ``log_likelihood``).
    log_likelihood : array_like, shape (..., N), optional
        :math:`\log p(z_k \mid x_k^i)`; ``None`` for the no-measurement form.

    Returns
    -------
    float or ndarray, shape (...)
        A float for 1-D input; leading axes broadcast (actions x hypotheses in the planner).
    """
    lp = np.asarray(log_pred, dtype=float)
    lw = np.asarray(log_w_prev, dtype=float)
    if log_likelihood is None:
        return -_xlogy_sum(np.exp(lw), lp)
    ll = np.asarray(log_likelihood, dtype=float)
    a = ll + lw
    log_ev = logsumexp(a, axis=-1)
    if a.ndim == 1:
        log_ev = float(log_ev)
        w_post = np.exp(a - log_ev)
    else:
        w_post = np.exp(a - log_ev[..., None])
    return log_ev - _xlogy_sum(w_post, ll + lp)


def boers_entropy_log(log_w_prev: ArrayLike, log_transition: ArrayLike,
                      log_likelihood: ArrayLike | None = None) -> NDArray:
    r"""Batched Boers entropy from log-weights [nats].

    Parameters
    ----------
    log_w_prev : array_like, shape (..., N)
        Normalised log-weights :math:`\log w_{k-1}^j` of the propagated set.
    log_transition : array_like, shape (..., N, N)
        ``[..., i, j] = log p(x_k^i | x_{k-1}^j)``.
    log_likelihood : array_like, shape (..., N), optional
        ``log p(z_k | x_k^i)``; ``None`` for the no-measurement form.

    Returns
    -------
    ndarray, shape (...)
        Entropy in nats. Leading axes broadcast (e.g. actions x hypotheses in the planner).
    """
    lw = np.asarray(log_w_prev, dtype=float)
    lt = np.asarray(log_transition, dtype=float)
    # log sum_j p(x^i | x^j) w^j  -> (..., N)
    log_pred = logsumexp(lt + lw[..., None, :], axis=-1)
    ll = None if log_likelihood is None else np.asarray(log_likelihood, dtype=float)
    return np.asarray(boers_from_log_predictive(log_pred, lw, ll))


def boers_entropy(w_prev: ArrayLike, log_transition: ArrayLike,
                  log_likelihood: ArrayLike | None = None) -> float:
    r"""Boers et al. (2010) particle estimate of the differential entropy [nats].

    See the module docstring for the equations (corrected form: weights multiply the log).

    Parameters
    ----------
    w_prev : array_like, shape (N,)
        Normalised weights :math:`w_{k-1}^j` of the set that was propagated from step k-1.
    log_transition : array_like, shape (N, N)
        Entry ``[i, j] = log p(x_k^i | x_{k-1}^j)``, e.g. from :func:`unicycle_log_transition`.
    log_likelihood : array_like, shape (N,), optional
        ``log p(z_k | x_k^i)``, or ``None`` for the no-measurement form.

    Returns
    -------
    float
        Entropy in nats.

    Raises
    ------
    ValueError
        Wrong shapes, weights that are negative, not finite or not normalised, NaN in the
        transition or likelihood, or a likelihood that is zero for every particle.
    """
    w = np.asarray(w_prev, dtype=float)
    lt = np.asarray(log_transition, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"w_prev must be a non-empty 1-D array; got shape {w.shape}")
    n = w.size
    if lt.shape != (n, n):
        raise ValueError(f"log_transition must have shape ({n}, {n}) to match w_prev; "
                         f"got {lt.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("w_prev must be finite and non-negative")
    if abs(w.sum() - 1.0) > 1e-8:
        raise ValueError(f"w_prev must be normalised (sum to 1); it sums to {w.sum():.12g}")
    if np.isnan(lt).any():
        raise ValueError("log_transition contains NaN")
    with np.errstate(divide="ignore"):
        lw = np.log(w)
    ll = None
    if log_likelihood is not None:
        ll = np.asarray(log_likelihood, dtype=float)
        if ll.shape != (n,):
            raise ValueError(f"log_likelihood must have shape ({n},); got {ll.shape}")
        if np.isnan(ll).any():
            raise ValueError("log_likelihood contains NaN")
        if not np.isfinite(ll[w > 0]).any():
            raise ValueError("log_likelihood is -inf for every particle with weight: the "
                             "measurement is impossible under the belief")
    return float(boers_entropy_log(lw, lt, ll))


def printed_entropy_from_log_pred(log_pred: ArrayLike, log_w_prev: ArrayLike,
                                  log_likelihood: ArrayLike | None = None) -> float:
    r"""The paper's entropy estimate *as printed* (eqs. 19-20) [nats], for the ablation only.

    With :math:`\ell_i = \log\sum_j p(x_k^i \mid x_{k-1}^j) w_{k-1}^j` (``log_pred``):

    .. math::
        H_{printed} = \log\Big(\sum_i p(z_k\mid x_k^i) w_{k-1}^i\Big)
            - \sum_i \log\big(p(z_k \mid x_k^i)\, e^{\ell_i}\, w_k^i\big),
        \qquad H_{printed} = -\sum_i \log\big(e^{\ell_i} w_{k-1}^i\big)
        \text{ without } z_k.

    The weight sits inside the log instead of multiplying it, so the value grows like
    :math:`N \log N` and jumps whenever resampling resets the weights to 1/N: the "spikes"
    the paper removes with its 1.5 IQR filter. It is ``+inf`` when a particle has zero weight.
    """
    lp = np.asarray(log_pred, dtype=float)
    lw = np.asarray(log_w_prev, dtype=float)
    if log_likelihood is None:
        return float(-np.sum(lp + lw))
    ll = np.asarray(log_likelihood, dtype=float)
    a = ll + lw
    log_ev = float(logsumexp(a))
    return float(log_ev - np.sum(ll + lp + (a - log_ev)))


def unicycle_log_transition(x_new: ArrayLike, x_old: ArrayLike, v: float, omega: float,
                            motion=None) -> NDArray:
    r"""``log_transition`` for the unicycle model: ``[i, j] = log N(x_new^i; f(x_old^j, u), Q)``.

    Parameters
    ----------
    x_new, x_old : array_like, shape (N, 3)
        Propagated particles and the particles they came from (x [m], y [m], theta [rad]).
    v, omega : float
        Control [m/s], [rad/s].
    motion : MotionModel, optional
        Model with ``dt`` and noise; the paper's defaults when omitted.
    """
    motion = MotionModel() if motion is None else motion
    return motion.log_transition(x_new, x_old, v, omega)
