r"""Detour maps: a documented family where the straight start-goal line misses the information.

Each map is the synthetic map's uniform 25,000 nT over 6 m x 4.5 m (0.05 m grid; x east,
y north) plus the total-field anomalies of 2 to 4 buried point dipoles (small magnetised
objects, as the steel under a lab floor), drawn by :func:`detour_parameters` from
``numpy.random.default_rng(seed)``:

* depth below the sensor 0.15-0.2 m, which sets the anomaly's width (about the depth);
* a magnetic moment of random direction (remanent magnetisation, uniform on the sphere) and
  a magnitude that makes the anomaly's largest absolute value 1500-2000 nT;
* beside the paper's start-goal line (0.5, 2.25) -> (5.5, 2.25): at a lateral distance of
  0.45-0.6 m (at least three depths) from it, the first within 0.2 m (along the line) of the
  goal, the others between 20 % of the line and 1 m before the goal, so that the line itself
  crosses nearly flat ground.

The total-field anomaly :math:`\Delta T = \hat F\cdot \mathbf b` is the projection of the
dipoles' field :math:`\mathbf b` on the direction :math:`\hat F` of the Earth's main field
(the UF lab's: inclination 57 deg, declination -6 deg, :data:`DETOUR_FIELD_DIRECTION`), both
from harmonica (``dipole_magnetic``, ``total_field_anomaly``). A dipole's anomaly is not
radially symmetric (a positive and a negative lobe, oriented by the moment): a robot circling
it sees the readings change around the circle, so its odometry and the readings together fix
its position (a radially symmetric bump would leave a ring of equally likely positions).

So on these maps a straight-driving robot sees only the anomalies' weak far field (a gradient
of a few hundred nT/m at most on the line, against 150 nT of reading noise): the bound's
probability of its arriving within the 0.15 m tolerance is 0.17-0.68 for seeds 0-3, short of
0.95, while an arrival-aware planner that detours past the anomaly beside the goal gets a fix
half a metre from it and can arrive confidently (0.98-0.99; Fig. 13,
:mod:`magnav.analysis.navigability`); ``load_field("detour:<seed>")``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from magnav.maps.grid import GridMap
from magnav.params import PAPER_GOAL, PAPER_START, SYNTHETIC_BASE_NT

__all__ = ["detour_anomaly_map", "detour_parameters", "DETOUR_EXTENT",
           "DETOUR_FIELD_DIRECTION"]

#: Extent (x0, x1, y0, y1) [m] of the detour maps (the synthetic map's).
DETOUR_EXTENT = (0.0, 6.0, 0.0, 4.5)
#: Inclination and declination [deg] of the main field onto which the anomalies project (the
#: UF lab's, Gainesville, FL).
DETOUR_FIELD_DIRECTION = (57.0, -6.0)
#: Columns of :func:`detour_parameters`.
_COLUMNS = ("x", "y", "depth", "inclination", "declination", "peak_nT")


def detour_parameters(seed: int, *, start: Sequence[float] = PAPER_START,
                      goal: Sequence[float] = PAPER_GOAL) -> NDArray:
    """The drawn dipoles (n, 6): x, y [m], depth [m], the moment's inclination and declination
    [deg], and the largest absolute value of the dipole's anomaly [nT] (module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    s, g = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    length = float(np.hypot(*(g - s)))
    u = (g - s) / length
    normal = np.array([-u[1], u[0]])
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 5))
    along = np.concatenate([[rng.uniform(length - 0.2, length + 0.2)],
                            rng.uniform(0.2 * length, length - 1.0, n - 1)])
    depth = rng.uniform(0.15, 0.2, n)
    lateral = np.maximum(rng.uniform(0.45, 0.6, n), 3.0 * depth)
    side = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    inclination = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, n)))  # uniform on the sphere
    declination = rng.uniform(-180.0, 180.0, n)
    peak = rng.uniform(1500.0, 2000.0, n)
    centres = s + along[:, None] * u + (side * lateral)[:, None] * normal
    return np.column_stack([centres, depth, inclination, declination, peak])


def dipole_anomaly(x: NDArray, y: NDArray, dipole: Sequence[float]) -> NDArray:
    """The total-field anomaly [nT] at sensor height of one dipole (a row of
    :func:`detour_parameters`) on the points ``x``, ``y`` [m], scaled to its ``peak_nT``."""
    import harmonica as hm  # only when a detour map is built

    cx, cy, depth, inc, dec, peak = (float(v) for v in dipole)
    moment = hm.magnetic_angles_to_vec(1.0, inc, dec)  # 1 A m^2
    coords = (np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.zeros(np.shape(x)))
    b = hm.dipole_magnetic(coords, ([cx], [cy], [-depth]),
                           tuple(np.array([c]) for c in moment), field="b")
    dt = hm.total_field_anomaly(b, *DETOUR_FIELD_DIRECTION)
    return dt * (peak / np.abs(dt).max())


def detour_anomaly_map(seed: int, *, resolution: float = 0.05, method: str = "linear",
                       outside: str = "raise") -> GridMap:
    """The detour map ``seed`` (module docstring) on a ``resolution`` [m] grid [nT]."""
    x0, x1, y0, y1 = DETOUR_EXTENT
    x = np.linspace(x0, x1, int(round((x1 - x0) / resolution)) + 1)
    y = np.linspace(y0, y1, int(round((y1 - y0) / resolution)) + 1)
    xx, yy = np.meshgrid(x, y)
    b = np.full(xx.shape, SYNTHETIC_BASE_NT)
    for dipole in detour_parameters(seed):
        b += dipole_anomaly(xx, yy, dipole)
    return GridMap(x, y, b, method=method, outside=outside)
