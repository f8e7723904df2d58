r"""When a run stops at its goal, and how a run that did not is told apart.

Three rules (``stop_on``), checked after every filter update, with the goal :math:`g`, the
tolerance r (``goal_tolerance``) and the belief's probability of being within r of the goal,
:math:`P_{goal} = \sum_i w_i [\lVert p_i - g\rVert < r]`
(:func:`magnav.estimation.arrival.goal_probability`, before resampling):

``"estimate"`` (the paper's, the default)
    the estimated position is within r of the goal;
``"truth"``
    the true position is (an oracle, for comparison);
``"confident"``
    the belief says the robot is there with probability ``arrival_confidence`` (0.95): the
    robot claims the goal only then, and the terminal approach (:mod:`magnav.planning.terminal`)
    brings it to the goal's centre and through it until then. :math:`P_{goal}` is a Monte Carlo
    estimate from the weighted particles, with standard error
    :math:`\sqrt{P_{goal}(1 - P_{goal})/\mathrm{ESS}}`; the claim waits until its one-sided 95 %
    lower bound reaches the confidence,

    .. math:: P_{goal} - z\sqrt{P_{goal}(1 - P_{goal})/\mathrm{ESS}} \ge
              \mathrm{arrival\_confidence},\qquad z = 1.645,

    so that the particle noise of a check made at every step does not turn a belief just short
    of the confidence into a claim (the run records :math:`P_{goal}` itself, ``p_goal``); and
    the claim is made at the top of the belief's pass through the goal, once :math:`P_{goal}`
    has stopped rising (:math:`P_{goal,k} \le P_{goal,k-1}`): a robot driving through the
    goal's centre is surest of it there, and a claim at the first step over the threshold would
    be made at the tolerance circle's edge, where a belief just over the confidence is wrong
    most often.

A run that stops by its rule ends with termination ``"goal"``. At the step cap a
``"confident"`` run whose estimate is within r of the goal ends ``"not_confident"`` (it is at
the goal but not sure of it), any other ``"max_steps"``; neither is ever ``"goal"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["STOP_RULES", "TERMINATIONS", "StopRule", "CLAIM_Z", "claim_bound"]

#: One-sided 95 % normal quantile of the confident claim's lower bound (module docstring).
CLAIM_Z = 1.6448536269514722

#: The stopping rules (module docstring).
STOP_RULES = ("estimate", "truth", "confident")
#: Every way a run can end (``"left_map"``: the true robot left the map).
TERMINATIONS = ("goal", "not_confident", "max_steps", "left_map")


@dataclass(frozen=True)
class StopRule:
    """The stopping rule ``stop_on`` with the goal's tolerance [m] and the confidence."""

    stop_on: str
    goal_tolerance: float
    arrival_confidence: float = 0.95

    def __post_init__(self) -> None:
        if self.stop_on not in STOP_RULES:
            raise ValueError(f"stop_on must be one of {STOP_RULES}; got {self.stop_on!r}")
        if not (self.goal_tolerance > 0 and math.isfinite(self.goal_tolerance)):
            raise ValueError(f"goal_tolerance must be a positive length [m]; got "
                             f"{self.goal_tolerance!r}")
        if not 0.0 < self.arrival_confidence < 1.0:
            raise ValueError(f"arrival_confidence must be in (0, 1); got "
                             f"{self.arrival_confidence!r}")

    @property
    def confident(self) -> bool:
        """Whether the rule asks for the belief's confidence (and the terminal approach)."""
        return self.stop_on == "confident"

    def within(self, xy, goal) -> bool:
        """Whether the point ``xy`` is within the tolerance of ``goal``."""
        return math.hypot(xy[0] - goal[0], xy[1] - goal[1]) < self.goal_tolerance

    def arrived(self, truth, estimate, goal, p_goal: float, ess: float = math.inf,
                p_before: float = math.inf) -> bool:
        """Whether the run stops at its goal now (``ess``: the effective sample size of the
        particles ``p_goal`` was computed from; ``p_before``: the previous step's
        :math:`P_{goal}`, by default infinite: no rise)."""
        if self.stop_on == "estimate":
            return self.within(estimate, goal)
        if self.stop_on == "truth":
            return self.within(truth, goal)
        return p_goal <= p_before and claim_bound(p_goal, ess) >= self.arrival_confidence

    def at_cap(self, estimate, goal) -> str:
        """The termination of a run that reached its step cap: ``"not_confident"`` (a
        confident run whose estimate is at the goal) or ``"max_steps"``."""
        if self.confident and estimate is not None and self.within(estimate, goal):
            return "not_confident"
        return "max_steps"


def claim_bound(p_goal: float, ess: float) -> float:
    """The one-sided 95 % lower bound of the particle estimate ``p_goal`` with effective
    sample size ``ess`` (module docstring)."""
    if not ess > 0:
        return 0.0
    return p_goal - CLAIM_Z * math.sqrt(max(p_goal * (1.0 - p_goal), 0.0) / ess)
