r"""Detour maps: a documented family where the straight start-goal line misses the information.

:func:`detour_anomaly_map` places, from ``numpy.random.default_rng(seed)``, 2 to 4 compact
Gaussian anomalies (amplitude 1000-2000 nT, width :math:`r` 0.12-0.2 m, random sign) beside the
paper's start-goal line (0.5, 2.25) -> (5.5, 2.25), each at a lateral distance of 0.45-0.7 m
from it and at least 3.5 r, so that the line itself crosses flat ground (a gradient of at most
about 20 nT/m there, against 150 nT of reading noise), on the synthetic map's uniform
25,000 nT over 6 m x 4.5 m (0.05 m grid). The first anomaly lies beside the last metre before
the goal: a robot that detours to it gets a fix half a metre from the goal, one that drives
straight dead-reckons the whole way. So on these maps the straight planner's final position
error exceeds the 0.15 m tolerance, while an arrival-aware planner can arrive confidently
(Fig. 13); ``load_field("detour:<seed>")``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from magnav.maps.grid import GridMap
from magnav.params import PAPER_GOAL, PAPER_START, SYNTHETIC_BASE_NT

__all__ = ["detour_anomaly_map", "detour_parameters", "DETOUR_EXTENT"]

#: Extent (x0, x1, y0, y1) [m] of the detour maps (the synthetic map's).
DETOUR_EXTENT = (0.0, 6.0, 0.0, 4.5)


def detour_parameters(seed: int, *, start: Sequence[float] = PAPER_START,
                      goal: Sequence[float] = PAPER_GOAL) -> NDArray:
    """The drawn anomalies (n, 4): centre x, centre y [m], signed amplitude [nT], width [m]."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    s, g = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    length = float(np.hypot(*(g - s)))
    u = (g - s) / length
    normal = np.array([-u[1], u[0]])
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 5))
    along = np.concatenate([[rng.uniform(length - 0.8, length - 0.2)],
                            rng.uniform(0.2 * length, length - 1.0, n - 1)])
    width = rng.uniform(0.25, 0.35, n)
    lateral = np.maximum(rng.uniform(0.75, 1.0, n), 3.0 * width)
    side = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    amp = rng.uniform(1000.0, 2000.0, n) * np.where(rng.random(n) < 0.5, -1.0, 1.0)
    centres = s + along[:, None] * u + (side * lateral)[:, None] * normal
    return np.column_stack([centres, amp, width])


def detour_anomaly_map(seed: int, *, resolution: float = 0.05, method: str = "linear",
                       outside: str = "raise") -> GridMap:
    """The detour map ``seed`` (module docstring) on a ``resolution`` [m] grid."""
    x0, x1, y0, y1 = DETOUR_EXTENT
    x = np.linspace(x0, x1, int(round((x1 - x0) / resolution)) + 1)
    y = np.linspace(y0, y1, int(round((y1 - y0) / resolution)) + 1)
    xx, yy = np.meshgrid(x, y)
    b = np.full(xx.shape, SYNTHETIC_BASE_NT)
    for cx, cy, a, r in detour_parameters(seed):
        b += a * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2.0 * r * r))
    return GridMap(x, y, b, method=method, outside=outside)
