r"""The paper's synthetic map: a uniform field plus an isotropic Gaussian bump (Fig. 4a).

Every default is a constant of :mod:`magnav.params` with its provenance
(``docs/corrections.md#defaults-the-paper-leaves-out``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from magnav.maps.grid import GridMap
from magnav.params import (
    PAPER_PEAK,
    SYNTHETIC_AMPLITUDE_NT,
    SYNTHETIC_BASE_NT,
    SYNTHETIC_RESOLUTION_M,
    SYNTHETIC_SIGMA_M,
    SYNTHETIC_X_RANGE,
    SYNTHETIC_Y_RANGE,
)

__all__ = ["gaussian_peak_map"]


def _axis(lo: float, hi: float, resolution: float, name: str) -> NDArray[np.float64]:
    if not hi > lo:
        raise ValueError(f"{name}_range must be (min, max) with max > min, got ({lo}, {hi})")
    n_steps = (hi - lo) / resolution
    n = int(round(n_steps))
    if n < 1 or abs(n_steps - n) > 1e-6:
        raise ValueError(f"{name}_range ({lo}, {hi}) is not a whole number of "
                         f"resolution={resolution} steps")
    return np.linspace(lo, hi, n + 1)


def gaussian_peak_map(*, x_range: Sequence[float] = SYNTHETIC_X_RANGE,
                      y_range: Sequence[float] = SYNTHETIC_Y_RANGE,
                      resolution: float = SYNTHETIC_RESOLUTION_M,
                      base: float = SYNTHETIC_BASE_NT, amplitude: float = SYNTHETIC_AMPLITUDE_NT,
                      peak: Sequence[float] = PAPER_PEAK, sigma: float = SYNTHETIC_SIGMA_M,
                      method: str = "linear", outside: str = "raise") -> GridMap:
    r"""The paper's synthetic map: a uniform field plus an isotropic Gaussian bump.

    .. math::

        B(x, y) = \mathrm{base} + \mathrm{amplitude}\,
        \exp\!\left(-\frac{(x-p_x)^2 + (y-p_y)^2}{2\sigma^2}\right)\quad [\mathrm{nT}].

    The paper describes the map as "a multivariate Gaussian with a mean of 25,000 nT and
    standard deviation of 1000 nT added to a uniform 25,000 nT", which is ambiguous. The default
    reading (:mod:`magnav.params`, ``docs/corrections.md#defaults-the-paper-leaves-out``) is a
    1000 nT bump of 1 m spatial standard deviation on a uniform
    25,000 nT; the variant reading is ``amplitude=25000``. The default workspace (6 m x 4.5 m,
    about the lab's size) contains the paper's start :data:`PAPER_START` = (0.5, 2.25) and goal
    :data:`PAPER_GOAL` = (5.5, 2.25); the peak :data:`PAPER_PEAK` = (3.0, 0.75) lies beside the
    straight start-goal line so trajectories bend toward it as the entropy weight grows.

    Parameters
    ----------
    x_range, y_range : (float, float)
        Map extent [m]; each must be a whole number of ``resolution`` steps.
    resolution : float
        Grid spacing [m] along both axes.
    base : float
        Uniform field [nT].
    amplitude : float
        Peak height above ``base`` [nT].
    peak : (float, float)
        Bump centre [m].
    sigma : float
        Bump spatial standard deviation [m].
    method, outside
        As for :class:`GridMap`.

    Returns
    -------
    GridMap
    """
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0 m, got {resolution}")
    if not sigma > 0:
        raise ValueError(f"sigma must be > 0 m, got {sigma}")
    x = _axis(float(x_range[0]), float(x_range[1]), resolution, "x")
    y = _axis(float(y_range[0]), float(y_range[1]), resolution, "y")
    xx, yy = np.meshgrid(x, y)  # (ny, nx)
    r2 = (xx - peak[0]) ** 2 + (yy - peak[1]) ** 2
    values = base + amplitude * np.exp(-r2 / (2.0 * sigma**2))
    return GridMap(x, y, values, method=method, outside=outside)
