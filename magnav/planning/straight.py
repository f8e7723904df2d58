r"""Goal seeking only: the baseline planner that ignores the map's information.

:math:`\arg\min_j |\mathrm{wrap}(\beta - \bar\theta - \omega_j\Delta t)|`, :math:`\beta` the
bearing of the goal from the posterior mean: the action whose heading after one step is
closest to the goal's bearing.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from magnav.planning.base import register
from magnav.planning.gaussian import BeliefPlanner, heading_errors

__all__ = ["StraightPlanner"]


@register
class StraightPlanner(BeliefPlanner):
    """Goal seeking only (module docstring).

    ``cost`` is the heading error [rad], ``d`` the expected distance to the goal after the
    step [m]. Parameters: those of :class:`magnav.planning.gaussian.BeliefPlanner`.
    """

    name = "straight"

    def _costs(self, mean: NDArray, cov: NDArray, goal: NDArray) -> tuple[NDArray, NDArray]:
        nxt = self.expected_step(mean)
        return (heading_errors(mean, self.omegas, self.dt, goal),
                np.hypot(nxt[:, 0] - goal[0], nxt[:, 1] - goal[1]))
