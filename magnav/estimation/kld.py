r"""KLD-sampling: a particle count that follows the spread of the belief (Fox 2003).

At a resampling, particles are drawn one at a time (i.i.d. from the weights) and the pose
histogram of the drawn set is kept (bins of ``bin_size`` in x [m], y [m] and heading [rad]);
drawing stops at the first count :math:`n` with

.. math::

    n \ge \max\Big(n_{min},\ \frac{k-1}{2\epsilon}\Big\{1 - \frac{2}{9(k-1)}
    + \sqrt{\frac{2}{9(k-1)}}\, z_{1-\delta}\Big\}^3\Big)

(:func:`kld_bound`, Fox 2003, eq. 13, the Wilson-Hilferty form of the :math:`\chi^2_{k-1}`
quantile), :math:`k` the number of occupied bins so far, or at :math:`n_{max}`. Then, with
probability :math:`1 - \delta`, the Kullback-Leibler divergence between the sample-based
(histogram) belief and the true one is at most :math:`\epsilon`. ``z`` is the *quantile*
:math:`z_{1-\delta}` of the standard normal (2.326 for :math:`\delta = 0.01`), not the
probability :math:`1 - \delta` (Nav2's AMCL passes its ``pf_z`` = 0.99 where the quantile
belongs, navigation2 issue 4190); a value in (0, 1) is refused as that mistake.

The initial set is drawn the same way from the prior (``n_max`` draws, the prefix the bound
asks for is kept). A belief concentrated in a few bins keeps :math:`n_{min}` particles; one
spread over the map (after a kidnap, while the robust filter's recovery draws particles around
the estimate) rises toward :math:`n_{max}`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.angles import wrap_angle
from magnav.validate import check_int, check_number, check_vector

__all__ = ["KLDOptions", "kld_bound", "kld_resample", "occupied_bins", "kld_options",
           "kld_count"]


@dataclass(frozen=True)
class KLDOptions:
    r"""The KLD-sampling parameters of the module docstring.

    Parameters
    ----------
    n_min, n_max : int
        Fewest and most particles (the filter starts with ``n_max``).
    epsilon : float
        Bound :math:`\epsilon` on the KL divergence [nats].
    z : float
        Standard-normal quantile :math:`z_{1-\delta}` (2.326: :math:`\delta = 0.01`).
    bin_size : (float, float, float)
        Histogram bins along x [m], y [m] and heading [rad].
    """

    n_min: int
    n_max: int
    epsilon: float = 0.05
    z: float = 2.326
    bin_size: tuple[float, float, float] = (0.25, 0.25, math.radians(20.0))

    def __post_init__(self) -> None:
        check_int("n_particles[0] (n_min)", self.n_min, minimum=2)
        check_int("n_particles[1] (n_max)", self.n_max, minimum=2)
        if self.n_max < self.n_min:
            raise ValueError(f"n_particles = (n_min, n_max) needs n_min <= n_max; got "
                             f"({self.n_min}, {self.n_max})")
        check_number("kld_epsilon", self.epsilon, minimum=0.0, exclusive=True)
        check_number("kld_z", self.z, minimum=0.0, exclusive=True)
        if self.z < 1.0:
            raise ValueError(f"kld_z is the standard-normal quantile z_(1-delta) (2.326 for "
                             f"delta = 0.01), not the probability 1 - delta; got {self.z!r}")
        check_vector("kld_bin", self.bin_size, 3, minimum=0.0)
        if min(self.bin_size) <= 0:
            raise ValueError(f"kld_bin must be three positive sizes (x [m], y [m], heading "
                             f"[rad]); got {self.bin_size!r}")


def kld_bound(k: ArrayLike, epsilon: float, z: float) -> NDArray:
    r"""The particle count of Fox's bound (module docstring) for ``k`` occupied bins (0 for
    :math:`k \le 1`)."""
    k = np.asarray(k, dtype=float)
    km1 = np.maximum(k - 1.0, 1.0)
    a = 2.0 / (9.0 * km1)
    n = km1 / (2.0 * epsilon) * (1.0 - a + np.sqrt(a) * z) ** 3
    return np.where(k > 1.0, np.ceil(n), 0.0)


def _bin_ids(particles: NDArray, bin_size) -> NDArray:
    """Integer bin coordinates (n, 3) of each pose (heading wrapped to [-pi, pi))."""
    b = np.asarray(bin_size, dtype=float)
    pose = np.column_stack([particles[:, 0], particles[:, 1], wrap_angle(particles[:, 2])])
    return np.floor(pose / b).astype(np.int64)


def occupied_bins(particles: ArrayLike, bin_size) -> int:
    """Number of histogram bins (``bin_size``: x [m], y [m], heading [rad]) the poses occupy."""
    ids = _bin_ids(np.asarray(particles, dtype=float), bin_size)
    return int(np.unique(ids, axis=0).shape[0])


def kld_resample(weights: ArrayLike, particles: ArrayLike, rng: np.random.Generator,
                 options: KLDOptions) -> NDArray:
    """Indexes of the KLD-sampled particles: ``n_max`` i.i.d. draws from ``weights`` (one
    ``rng.random(n_max)`` call, whatever the count), kept up to the first count that meets
    the bound (module docstring)."""
    w = np.asarray(weights, dtype=float)
    p = np.asarray(particles, dtype=float)
    cdf = np.cumsum(w)
    cdf /= cdf[-1]
    idx = np.minimum(np.searchsorted(cdf, rng.random(options.n_max), side="right"),
                     w.size - 1)
    return idx[:kld_count(p[idx], options)]


def kld_count(draws: ArrayLike, options: KLDOptions) -> int:
    """How many of the i.i.d. ``draws`` (n, 3), taken in order, KLD-sampling keeps: the first
    count that meets the bound of the module docstring with the bins occupied so far (at
    least ``n_min``; all of them when none does)."""
    ids = _bin_ids(np.asarray(draws, dtype=float), options.bin_size)
    new = np.zeros(len(ids), dtype=bool)
    new[np.unique(ids, axis=0, return_index=True)[1]] = True
    n = np.arange(1, len(ids) + 1)
    need = np.maximum(options.n_min, kld_bound(np.cumsum(new), options.epsilon, options.z))
    met = np.flatnonzero(n >= need)
    return int(n[met[0]]) if met.size else len(ids)


def kld_options(cfg) -> KLDOptions | None:
    """The KLD options of a run configuration: ``n_particles = (n_min, n_max)`` switches
    KLD-sampling on (with ``kld_epsilon``, ``kld_z``, ``kld_bin``); an integer is a fixed N."""
    n = cfg["n_particles"]
    if isinstance(n, (str, bytes)) or not isinstance(n, (tuple, list, np.ndarray)):
        return None
    if len(n) != 2:
        raise ValueError(f"n_particles must be an integer N or a pair (n_min, n_max) for "
                         f"KLD-sampling; got {n!r}")
    return KLDOptions(n_min=n[0], n_max=n[1], epsilon=cfg["kld_epsilon"], z=cfg["kld_z"],
                      bin_size=tuple(cfg["kld_bin"]))
