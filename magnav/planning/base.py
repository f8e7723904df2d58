r"""One planner interface, four planners.

A planner is any object with

.. code-block:: python

    plan(particles, weights, goal, *, rng, **kw) -> magnav.planning.eer.PlanResult

(``particles`` (N, 3) [m, m, rad], normalised ``weights`` (N,), ``goal`` (x, y) [m]); the
closed loop (:func:`magnav.sim.loop.closed_loop`) calls it as ``plan(particles, weights, goal,
w_h=..., rng=..., filter_entropy=...)`` every 10 Hz step, so a planner takes ``**kw`` and
ignores what it does not use. Optional: ``reset()`` (called before every episode, for a
planner that keeps state such as a path) and ``params() -> dict`` (recorded in
``df.attrs["planner_params"]``); ``name`` (``df.attrs["planner"]``). The result's
``table`` has one row per action, as for EER.

Registered names (:data:`PLANNERS`, :func:`make_planner`):

``"eer"``
    The paper's greedy expected-entropy-reduction planner (:class:`magnav.planning.eer.EERPlanner`),
    trade-off ``w_h``.
``"straight"``
    :class:`StraightPlanner`, goal seeking only: the action whose heading after one step is
    closest to the bearing of the goal.
``"roadmap"``
    :class:`magnav.planning.roadmap.RoadmapPlanner`, global and information-aware (belief roadmap);
    trade-off ``lam`` (``planner_weight``).
``"receding"``
    :class:`magnav.planning.receding.RecedingPlanner`, goal-conditioned MPC over three 1 s segments;
    trade-off ``lam`` (``planner_weight``).

Every planner uses the same action set (speed ``v``, the six turn rates ``omegas_deg``), so
runs differ only in how the action is chosen.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.planning.eer import EERPlanner, PlanResult
from magnav.planning.gaussian import BeliefPlanner, heading_errors
from magnav.planning.receding import RecedingPlanner
from magnav.planning.roadmap import RoadmapPlanner

__all__ = ["Planner", "StraightPlanner", "PLANNERS", "make_planner", "planner_name",
           "planner_params", "PlanResult", "RoadmapPlanner", "RecedingPlanner", "EERPlanner"]


@runtime_checkable
class Planner(Protocol):
    """What :func:`magnav.sim.episode.run_episode` needs of a planner (module docstring)."""

    def plan(self, particles: ArrayLike, weights: ArrayLike, goal: ArrayLike, *,
             rng: np.random.Generator, **kw: Any) -> PlanResult:
        ...


class StraightPlanner(BeliefPlanner):
    """Goal seeking only: :math:`\\arg\\min_j |\\mathrm{wrap}(\\beta - \\bar\\theta -
    \\omega_j\\Delta t)|`, :math:`\\beta` the bearing of the goal from the posterior mean.

    ``cost`` is that heading error [rad], ``d`` the expected distance to the goal after the
    step [m]. Parameters: those of :class:`magnav.planning.gaussian.BeliefPlanner`.
    """

    name = "straight"

    def _costs(self, mean: NDArray, cov: NDArray, goal: NDArray) -> tuple[NDArray, NDArray]:
        nxt = self.expected_step(mean)
        return (heading_errors(mean, self.omegas, self.dt, goal),
                np.hypot(nxt[:, 0] - goal[0], nxt[:, 1] - goal[1]))


def _base_kw(cfg: Mapping) -> dict:
    return {"v": cfg["v"], "omegas_deg": cfg["omegas_deg"], "dt": cfg["dt"],
            "motion_std": cfg["motion_std"], "sigma": cfg["sigma"]}


def _eer(field, cfg: Mapping, **kw) -> EERPlanner:
    motion = MotionModel(dt=cfg["dt"], noise_std=tuple(cfg["motion_std"]))
    sensor = MeasurementModel(sigma=cfg["sigma"])
    return EERPlanner(field, v=cfg["v"], omegas_deg=cfg["omegas_deg"],
                      n_hypotheses=cfg["n_hypotheses"], horizon=cfg["horizon"],
                      alpha=cfg["alpha"], w_d=cfg["w_d"], distance_unit=cfg["distance_unit"],
                      update=cfg["eer_update"], weighting=cfg["eer_weighting"],
                      reference=cfg["eer_reference"],
                      hypothesis_noise=cfg["hypothesis_noise"], motion=motion,
                      measurement=sensor, backend=cfg["backend"], **kw)


def _weighted(cls) -> Callable:
    def build(field, cfg: Mapping, **kw):
        w = cfg.get("planner_weight")
        if w is not None:
            kw.setdefault("lam", float(w))
        kw.setdefault("goal_tolerance", cfg["goal_tolerance"])
        return cls(field, **_base_kw(cfg), **kw)
    return build


def _straight(field, cfg: Mapping, **kw) -> StraightPlanner:
    return StraightPlanner(field, **_base_kw(cfg), **kw)


#: Name -> factory ``(field, cfg, **kw) -> planner``; ``cfg`` holds every key of
#: :data:`magnav.params.PAPER_DEFAULTS` (``planner_weight``, when not None, is the trade-off
#: weight ``lam`` of 'roadmap' and 'receding'; 'eer' uses ``w_h`` and 'straight' has none).
PLANNERS: dict[str, Callable] = {"eer": _eer, "straight": _straight,
                                 "roadmap": _weighted(RoadmapPlanner),
                                 "receding": _weighted(RecedingPlanner)}


def make_planner(name, field, cfg: Mapping, **kw):
    """The planner ``name`` (a key of :data:`PLANNERS`) for ``field`` with the models of ``cfg``,
    or ``name`` itself when it is already a planner object (its ``reset()`` is called).

    Raises
    ------
    ValueError
        An unknown name, or an object without a ``plan`` method.
    """
    if isinstance(name, str):
        if name not in PLANNERS:
            raise ValueError(f"planner must be one of {sorted(PLANNERS)} or a planner object; "
                             f"got {name!r}")
        return PLANNERS[name](field, cfg, **kw)
    if not callable(getattr(name, "plan", None)):
        raise ValueError(f"planner must be one of {sorted(PLANNERS)} or an object with a "
                         f"plan(particles, weights, goal, *, rng, **kw) method; got {name!r}")
    reset = getattr(name, "reset", None)
    if callable(reset):
        reset()
    return name


def planner_name(planner) -> str:
    """``planner.name``, else its class name (what ``df.attrs["planner"]`` records)."""
    if isinstance(planner, EERPlanner):
        return "eer"
    return str(getattr(planner, "name", type(planner).__name__))


def planner_params(planner) -> dict:
    """``planner.params()`` when it has one, else ``{}``; for EER its ``alpha``, ``w_d``,
    ``n_hypotheses``, ``horizon``."""
    if isinstance(planner, EERPlanner):
        return {"alpha": planner.alpha, "w_d": planner.w_d, "n_hypotheses": planner.m,
                "horizon": planner.horizon}
    fn = getattr(planner, "params", None)
    return dict(fn()) if callable(fn) else {}
