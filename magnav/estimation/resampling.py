r"""Reproducible resampling on top of :mod:`filterpy.monte_carlo`.

filterpy's ``stratified_resample`` and ``multinomial_resample`` are used as they are;
"systematic" is :func:`systematic_indexes`, the one systematic scheme of the package (the
planner draws its M hypotheses with it too), tested equal to filterpy's ``systematic_resample``.
Two pitfalls of filterpy's resamplers are handled here:

* they draw from the global :mod:`numpy.random` state (``from numpy.random import random`` in
  ``filterpy.monte_carlo.resampling``). :func:`resample` temporarily points that module-level
  name at the caller's :class:`numpy.random.Generator`, so the same seed gives the same indexes
  and nothing touches the global state;
* they index past the end (``IndexError``) when the cumulative sum of the weights ends slightly
  below 1. :func:`safe_normalize` normalises and nudges the last weight up by at most a few ulps
  so that the cumulative sum reaches 1.

filterpy's ``residual_resample`` is not offered: the released version computes the residual as
``weights - num_copies`` where ``N*weights - num_copies`` is meant. :func:`residual_resample`
here is a correct, vectorised implementation (Liu & Chen 1998): take
:math:`\lfloor N w_i \rfloor` copies of each particle, then draw the remaining
:math:`N - \sum_i \lfloor N w_i \rfloor` multinomially from the residuals
:math:`N w_i - \lfloor N w_i \rfloor`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
from filterpy.monte_carlo import resampling as _fp
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.angles import circular_mean, wrap_angle

__all__ = ["METHODS", "resample", "safe_normalize", "residual_resample",
           "effective_sample_size", "systematic_indexes", "roughen"]

_LOCK = threading.Lock()


def safe_normalize(weights: ArrayLike) -> NDArray[np.float64]:
    """Normalise non-negative weights so that ``np.cumsum(w)[-1] >= 1`` exactly.

    Raises
    ------
    ValueError
        Weights that are not 1-D, contain NaN/inf or negative values, or sum to zero.
    """
    w = np.array(weights, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"weights must be a non-empty 1-D array; got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("weights contain NaN or inf")
    if np.any(w < 0):
        raise ValueError("weights must be non-negative")
    total = w.sum()
    if not total > 0:
        raise ValueError("weights sum to zero: every particle has zero weight")
    w /= total
    for _ in range(8):
        deficit = 1.0 - np.cumsum(w)[-1]
        if deficit <= 0:
            break
        w[np.flatnonzero(w)[-1]] += 2.0 * deficit
    return w


def effective_sample_size(weights: ArrayLike) -> float:
    r"""Effective sample size :math:`1 / \sum_i w_i^2` of normalised weights."""
    w = np.asarray(weights, dtype=float)
    return float(1.0 / np.sum(w * w))


def residual_resample(weights: ArrayLike, rng: np.random.Generator) -> NDArray[np.intp]:
    """Residual resampling (correct form); see the module docstring."""
    w = safe_normalize(weights)
    n = w.size
    scaled = n * w
    # a weight of exactly k/N may come out as k/N - 1 ulp after normalising: round it up
    copies = np.floor(scaled + 1e-9).astype(np.intp)
    idx = np.repeat(np.arange(n), copies)
    rest = n - idx.size
    if rest > 0:
        resid = np.maximum(scaled - copies, 0.0)
        cum = np.cumsum(resid)
        cum /= cum[-1]
        extra = np.searchsorted(cum, rng.random(rest), side="right")
        idx = np.concatenate([idx, np.minimum(extra, n - 1)])
    return np.sort(idx)


def systematic_indexes(weights: ArrayLike, m: int, rng: np.random.Generator) -> NDArray[np.intp]:
    r"""``m`` systematic-resampling indexes from normalised ``weights`` (one uniform draw).

    Positions :math:`u_k = (U + k)/m \cdot c_N`, :math:`k = 0..m-1`, one :math:`U \sim
    \mathcal U[0, 1)` from ``rng``, and index :math:`k \mapsto \min\{j : u_k < c_j\}` with
    :math:`c = \operatorname{cumsum}(w)` (scaled by :math:`c_N` so that weights whose sum is a
    few ulps off 1 still give valid indexes). With ``m = N`` this is filterpy's
    ``systematic_resample`` (tested equal), vectorised with :func:`numpy.searchsorted`; the
    planner draws ``m = M`` hypotheses from the filter's ``N`` particles with it.
    """
    w = np.asarray(weights, dtype=float)
    cum = np.cumsum(w)
    positions = (rng.random() + np.arange(m)) / m * cum[-1]
    return np.minimum(np.searchsorted(cum, positions, side="right"), w.size - 1)


def _with_rng(fn: Callable[[NDArray], NDArray]
              ) -> Callable[[NDArray, np.random.Generator], NDArray]:
    def run(weights: NDArray, rng: np.random.Generator) -> NDArray:
        with _LOCK:
            saved = _fp.random
            _fp.random = rng.random
            try:
                return np.asarray(fn(weights), dtype=np.intp)
            finally:
                _fp.random = saved
    run.__name__ = fn.__name__
    run.__doc__ = fn.__doc__
    return run


METHODS: dict[str, Callable[[NDArray, np.random.Generator], NDArray]] = {
    "systematic": lambda w, rng: systematic_indexes(w, w.size, rng),
    "stratified": _with_rng(_fp.stratified_resample),
    "multinomial": _with_rng(_fp.multinomial_resample),
    "residual": lambda w, rng: residual_resample(w, rng),
}


def resample(weights: ArrayLike, rng: np.random.Generator,
             method: str = "systematic") -> NDArray[np.intp]:
    """Indexes of the resampled particles.

    Parameters
    ----------
    weights : array_like, shape (N,)
        Non-negative weights (normalised here with :func:`safe_normalize`).
    rng : numpy.random.Generator
        Source of every random draw.
    method : {"systematic", "stratified", "multinomial", "residual"}
        The first three are filterpy's; "residual" is :func:`residual_resample`.

    Returns
    -------
    ndarray of int, shape (N,)
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")
    if method not in METHODS:
        raise ValueError(f"unknown resampling method {method!r}; choose from {sorted(METHODS)}")
    return METHODS[method](safe_normalize(weights), rng)


def roughen(particles: NDArray, k: float, rng: np.random.Generator) -> NDArray:
    r"""Gordon et al.'s roughening: each particle plus :math:`\mathcal N(0, (k E_d N^{-1/3})^2)`
    per dimension d (x, y, heading), :math:`E_d` the range of the (equally weighted) particles
    along it, the heading's around its circular mean; heading wrapped."""
    n = particles.shape[0]
    th = wrap_angle(particles[:, 2] - circular_mean(particles[:, 2], np.full(n, 1.0 / n)))
    spread = np.array([np.ptp(particles[:, 0]), np.ptp(particles[:, 1]), np.ptp(th)])
    out = particles + rng.standard_normal(particles.shape) * (k * spread * n ** (-1.0 / 3.0))
    out[:, 2] = wrap_angle(out[:, 2])
    return out
