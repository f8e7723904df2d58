r"""The terminal approach: steer to the goal's centre at decreasing speed and hold it.

At the paper's fixed speed V = 0.2 m/s and largest turn rate 25 deg/s the turn radius is
:math:`\rho = V/\omega_{max}` = 0.46 m, three times the 0.15 m goal tolerance: a robot that
stops the moment its estimate crosses the tolerance circle ends near its edge, and it cannot
hold a point. Near the goal (estimate within ``radius``, by default :math:`2\rho`) the
terminal approach takes over from the planner:

* speed: the largest fraction :math:`f` of ``speeds`` (default 1, 1/2, 1/4 of V) at which the
  goal's centre is reachable without circling: outside both turning circles of radius
  :math:`f\rho` tangent to the estimated heading (a turn, then a straight leg, as in a Dubins
  path); the slowest otherwise;
* turn rate: the one whose heading after one step points closest to the goal's bearing, among
  those after which the pose is still *recoverable* at that speed (a turning circle of radius
  :math:`f\rho` fits in the map shrunk by ``margin``, :mod:`magnav.planning.safety`): the goal
  may be near an edge, and a robot turning back through it should not swing off the map. When
  no turn rate keeps the pose recoverable at that speed, the next slower speed is tried (its
  circle is smaller); when none does at any speed, the slowest speed and the turn rate whose
  circle lies deepest inside.

So the robot drives through the goal's centre at cruise speed; if its belief is not yet
confident there, it turns back on a tight circle (radius :math:`\rho/4` = 0.115 m in the lab)
and passes again, gathering readings, until the run's stopping rule fires
(``stop_on="confident"``: :mod:`magnav.sim.stopping`). Slower speeds only where the geometry
needs them, and no zero speed: the paper's motion noise is per 10 Hz step whatever the speed,
so in the model a slow or stopped robot accumulates noise without new information (and an
aircraft holds a point the same way, by loitering).

A planner may decline the approach while it still wants to gather information (an
arrival-aware planner whose belief would not reach the confidence): it then has an
``approach_ready(mean, cov, goal) -> bool`` method, which the loop asks first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.angles import wrap_angle
from magnav.params import PAPER_DEFAULTS
from magnav.planning.base import PlanResult
from magnav.planning.safety import turn_slack

__all__ = ["TerminalApproach"]


class TerminalApproach:
    """Pursuit of the goal's centre at the speeds that let the robot turn onto it.

    Parameters
    ----------
    v : float
        Cruise speed [m/s].
    omegas_deg : sequence of float
        Turn rates of the actions [deg/s].
    dt : float
        Time step [s].
    speeds : sequence of float
        Fractions of ``v`` the approach may use, each in (0, 1].
    radius : float, optional
        Distance [m] of the estimate from the goal within which the approach takes over;
        default twice the turn radius at ``v``.
    extent : (x0, x1, y0, y1), optional
        The map's extent [m]; with it, actions after which the pose is not recoverable in the
        map shrunk by ``margin`` are avoided (module docstring).
    margin : float
        [m], 0.1: the estimate's error once localised near the goal (the approach replans at
        every step from the belief, so the truth's open-loop wander,
        :func:`magnav.planning.safety.edge_margin`, would be too cautious: on the lab map,
        whose goal is 0.5 m from an edge, a 0.25 m margin leaves the approach only its
        slowest speed there).
    """

    name = "terminal"

    def __init__(self, *, v: float = PAPER_DEFAULTS["v"],
                 omegas_deg: ArrayLike = PAPER_DEFAULTS["omegas_deg"],
                 dt: float = PAPER_DEFAULTS["dt"],
                 speeds: Sequence[float] = PAPER_DEFAULTS["terminal_speeds"],
                 radius: float | None = PAPER_DEFAULTS["terminal_radius"],
                 extent: Sequence[float] | None = None, margin: float = 0.1) -> None:
        om = np.deg2rad(np.asarray(omegas_deg, dtype=float))
        if om.ndim != 1 or om.size == 0 or not np.all(np.isfinite(om)) or not np.any(om):
            raise ValueError(f"omegas_deg must hold finite turn rates, one non-zero; got "
                             f"{omegas_deg!r}")
        fr = np.asarray(speeds, dtype=float)
        if fr.ndim != 1 or fr.size == 0 or not np.all((fr > 0) & (fr <= 1)):
            raise ValueError(f"terminal_speeds must be fractions of v in (0, 1]; got "
                             f"{speeds!r}")
        self.v, self.dt, self.omegas = float(v), float(dt), om
        self.speeds = np.sort(fr)[::-1]
        #: Turn radius [m] at the cruise speed.
        self.turn_radius = self.v / float(np.max(np.abs(om)))
        self.radius = 2.0 * self.turn_radius if radius is None else float(radius)
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"terminal_radius must be a positive length [m]; got {radius!r}")
        self.extent = None if extent is None else tuple(float(e) for e in extent)
        self.margin = float(margin)

    def params(self) -> dict:
        """``speeds`` and ``radius`` [m]."""
        return {"speeds": self.speeds.tolist(), "radius": self.radius}

    def engaged(self, mean: ArrayLike, goal: ArrayLike) -> bool:
        """Whether the estimate ``mean`` (x, y, ...) is within :attr:`radius` of ``goal``."""
        return math.hypot(mean[0] - goal[0], mean[1] - goal[1]) < self.radius

    def speed(self, mean: ArrayLike, goal: ArrayLike) -> float:
        """The approach speed [m/s] from the pose ``mean`` (x, y, theta) to ``goal`` (module
        docstring: the fastest at which the goal lies outside both turning circles)."""
        nx, ny = -math.sin(mean[2]), math.cos(mean[2])  # left normal of the heading
        for f in self.speeds:
            r = f * self.turn_radius
            left = math.hypot(goal[0] - (mean[0] + r * nx), goal[1] - (mean[1] + r * ny))
            right = math.hypot(goal[0] - (mean[0] - r * nx), goal[1] - (mean[1] - r * ny))
            if min(left, right) >= r:
                return float(f * self.v)
        return float(self.speeds[-1] * self.v)

    def _safe_action(self, mean: NDArray, cost: NDArray, v: float, margin: float
                     ) -> tuple[float, NDArray]:
        """The speed [m/s] and the turn rates' costs once the actions whose next pose is not
        recoverable are ruled out (module docstring)."""
        th1 = mean[2] + self.omegas * self.dt
        slack = None
        for f in self.speeds[self.speeds * self.v <= v + 1e-12]:
            step = f * self.v * self.dt
            x1, y1 = mean[0] + step * math.cos(mean[2]), mean[1] + step * math.sin(mean[2])
            slack = turn_slack(x1, y1, th1, f * self.turn_radius, self.extent, margin)
            if (slack >= 0.0).any():
                return float(f * self.v), np.where(slack >= 0.0, cost, np.inf)
        # no speed keeps the pose recoverable: the slowest, turning where its circle is deepest
        return float(self.speeds[-1] * self.v), np.where(slack == slack.max(), cost, np.inf)

    def plan(self, mean: NDArray, goal: ArrayLike) -> PlanResult:
        """The approach action from the estimate ``mean`` (x, y, theta): ``cost`` is each
        turn rate's heading error to the goal's bearing after one step [rad], ``d`` the
        distance to the goal [m]; no EER (NaN)."""
        g = np.asarray(goal, dtype=float)
        dist = math.hypot(g[0] - mean[0], g[1] - mean[1])
        bearing = math.atan2(g[1] - mean[1], g[0] - mean[0])
        cost = np.abs(wrap_angle(bearing - (mean[2] + self.omegas * self.dt)))
        v = self.speed(mean, g)
        if self.extent is not None:
            v, cost = self._safe_action(np.asarray(mean, dtype=float), cost, v, self.margin)
        j = int(np.argmin(cost))
        nan = np.full(self.omegas.size, np.nan)
        return PlanResult(index=j, v=v, omega=float(self.omegas[j]),
                          eer=float("nan"), omegas=self.omegas, eers=nan,
                          d=np.full(self.omegas.size, dist), cost=cost)
