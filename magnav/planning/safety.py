r"""Keeping off the map's edge: whether a robot can still turn away from it.

A unicycle at speed v whose largest turn rate is :math:`\omega_{max}` cannot stop; the
tightest it can do is circle with radius :math:`\rho = v/\omega_{max}` (0.46 m at the paper's
0.2 m/s and 25 deg/s). From a pose (x, y, theta) its left and right turning circles are
centred at :math:`(x, y) \pm \rho\,(-\sin\theta, \cos\theta)`. If one of them lies inside the
map shrunk by a margin m,

.. math::
    x_0 + m + \rho \le c_x \le x_1 - m - \rho, \qquad y_0 + m + \rho \le c_y \le y_1 - m - \rho,

the robot can stay on the map forever by turning on it: the pose is *recoverable*
(:func:`recoverable`). A planner that checks only whether its next second of nominal path
stays on the map can still drive, at 0.2 m/s, into a pose 0.3 m from an edge heading at it,
from which every turn rate leaves the map; requiring the pose at the end of each candidate
action to be recoverable rules those actions out, one step or one horizon ahead
(:class:`magnav.planning.terminal.TerminalApproach`, the receding planner's arrival
objective). The check runs on the belief's mean, and the true robot diffuses about its
nominal path: with the paper's motion noise, a random walk of :math:`\sigma` [m] per step,
whatever the speed, a half turn takes :math:`\pi/(\omega_{max}\Delta t)` steps (72 at
25 deg/s and 10 Hz), over which the truth wanders :math:`\sigma\sqrt{\pi/(\omega_{max}
\Delta t)}` (0.085 m at 0.01 m). :func:`edge_margin` is three times that (0.25 m).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["recoverable", "turn_slack", "edge_margin"]


def edge_margin(motion_std: Sequence[float], omega_max: float, dt: float,
                n_sigma: float = 3.0) -> float:
    """The margin [m] to keep from the map's edge: ``n_sigma`` times the motion noise's
    random walk over a half turn (module docstring); ``motion_std`` (x, y [m], theta) per step,
    ``omega_max`` [rad/s], ``dt`` [s]."""
    sxy = float(np.hypot(motion_std[0], motion_std[1]) / np.sqrt(2.0))
    steps = np.pi / (float(omega_max) * float(dt))
    return float(n_sigma * sxy * np.sqrt(steps))


def turn_slack(x: ArrayLike, y: ArrayLike, theta: ArrayLike, radius: float,
               extent: Sequence[float], margin: float = 0.0) -> NDArray:
    """How far [m] the better of the two turning circles of ``radius`` [m] from the pose(s)
    (x, y [m], theta [rad]) lies inside ``extent`` (x0, x1, y0, y1) [m] shrunk by ``margin``
    [m]: the smallest distance of its centre from the bounds of the module docstring's
    inequalities, negative when it crosses them; broadcast."""
    x, y, theta = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                                      np.asarray(theta, dtype=float))
    x0, x1, y0, y1 = (float(e) for e in extent)
    r = float(radius)
    if not (np.isfinite(r) and r >= 0.0):
        raise ValueError(f"radius must be a non-negative length [m]; got {radius!r}")
    lo_x, hi_x, lo_y, hi_y = x0 + margin + r, x1 - margin - r, y0 + margin + r, y1 - margin - r
    nx, ny = -np.sin(theta), np.cos(theta)
    best = np.full(x.shape, -np.inf)
    for side in (1.0, -1.0):
        cx, cy = x + side * r * nx, y + side * r * ny
        inside = np.minimum(np.minimum(cx - lo_x, hi_x - cx), np.minimum(cy - lo_y, hi_y - cy))
        best = np.maximum(best, inside)
    return best


def recoverable(x: ArrayLike, y: ArrayLike, theta: ArrayLike, radius: float,
                extent: Sequence[float], margin: float = 0.0) -> NDArray:
    """Whether the pose(s) have a turning circle of ``radius`` [m] inside ``extent`` shrunk by
    ``margin`` (module docstring): :func:`turn_slack` >= 0."""
    return turn_slack(x, y, theta, radius, extent, margin) >= 0.0
