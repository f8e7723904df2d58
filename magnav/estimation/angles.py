"""Angle helpers: wrapping to (-pi, pi] and circular means."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["wrap_angle", "circular_mean"]


def wrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    r"""Wrap angles to the half-open interval (-pi, pi].

    .. math:: \operatorname{wrap}(a) = \pi - ((\pi - a) \bmod 2\pi)

    Parameters
    ----------
    a : array_like
        Angles in radians.

    Returns
    -------
    ndarray
        Angles in (-pi, pi], same shape as ``a``.
    """
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def circular_mean(theta: ArrayLike, weights: ArrayLike | None = None, axis: int = -1):
    r"""Weighted circular mean :math:`\operatorname{atan2}(\sum w \sin\theta, \sum w \cos\theta)`.

    Parameters
    ----------
    theta : array_like
        Angles in radians.
    weights : array_like, optional
        Non-negative weights (need not be normalised); uniform when omitted.
    axis : int
        Axis to average over.

    Returns
    -------
    ndarray or float
        Mean angle in (-pi, pi].
    """
    theta = np.asarray(theta, dtype=float)
    if weights is None:
        s, c = np.sin(theta).sum(axis=axis), np.cos(theta).sum(axis=axis)
    else:
        w = np.asarray(weights, dtype=float)
        s, c = (w * np.sin(theta)).sum(axis=axis), (w * np.cos(theta)).sum(axis=axis)
    return wrap_angle(np.arctan2(s, c))
