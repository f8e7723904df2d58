r"""The planner interface: the :class:`Planner` protocol, :class:`PlanResult` and the registry.

A planner is any object with

.. code-block:: python

    plan(particles, weights, goal, *, rng, **kw) -> PlanResult

(``particles`` (N, 3) [m, m, rad], normalised ``weights`` (N,), ``goal`` (x, y) [m]); the
closed loop (:func:`magnav.sim.loop.closed_loop`) calls it as ``plan(particles, weights, goal,
w_h=..., rng=..., filter_entropy=...)`` every step, so a planner takes ``**kw`` and ignores
what it does not use. A planner also has ``name`` (``df.attrs["planner"]``), ``params() ->
dict`` (``df.attrs["planner_params"]``) and ``reset()`` (called before every episode, for a
planner that keeps state such as a path); :func:`planner_name`, :func:`planner_params` and
:func:`make_planner` read them and fall back gracefully for a user's object that lacks them.

Registered planners (:data:`PLANNERS`, filled by the :func:`register` decorator of each
planner module, which :mod:`magnav.planning` imports):

``"eer"``
    :class:`magnav.planning.eer.EERPlanner`, the paper's greedy expected-entropy-reduction
    planner, trade-off ``w_h``;
``"straight"``
    :class:`magnav.planning.straight.StraightPlanner`, goal seeking only;
``"roadmap"``
    :class:`magnav.planning.roadmap.RoadmapPlanner`, global and information-aware (belief
    roadmap), trade-off ``lam`` (``planner_weight``);
``"receding"``
    :class:`magnav.planning.receding.RecedingPlanner`, goal-conditioned MPC over three 1 s
    segments, trade-off ``lam`` (``planner_weight``).

Every planner uses the same action set (speed ``v``, the turn rates ``omegas_deg``), so runs
differ only in how the action is chosen.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

__all__ = ["Planner", "PlanResult", "PLANNERS", "register", "make_planner", "planner_name",
           "planner_params"]


@dataclass(frozen=True)
class PlanResult:
    """The chosen action and the per-action numbers that explain it.

    Attributes
    ----------
    index : int
        Index of the chosen action.
    v, omega : float
        Chosen linear [m/s] and angular [rad/s] velocity.
    eer : float
        EER of the chosen action [bits]; NaN for a planner that does not compute EER.
    omegas, eers, d, cost : ndarray (n_actions,)
        Every action's angular velocity [rad/s], EER [bits] (NaN where not computed), the
        planner's distance term d and its cost (``+inf`` for an infeasible action).
    feasible : ndarray (n_actions,) of bool, optional
        Whether the action keeps some of the belief on the map (an infeasible action is never
        chosen while a feasible one exists); None: every action is feasible.
    fallback : bool
        No action was feasible: the chosen one is that whose expected position is nearest the
        map centre.
    information : ndarray (n_actions,), optional
        The Gaussian (linearised) information of the next reading after each action [bits],
        for the planners that predict a covariance (:func:`magnav.planning.gaussian.
        step_information`).
    """

    index: int
    v: float
    omega: float
    eer: float
    omegas: NDArray = dc_field(repr=False)
    eers: NDArray = dc_field(repr=False)
    d: NDArray = dc_field(repr=False)
    cost: NDArray = dc_field(repr=False)
    feasible: NDArray | None = dc_field(default=None, repr=False)
    fallback: bool = False
    information: NDArray | None = dc_field(default=None, repr=False)

    @property
    def table(self) -> pd.DataFrame:
        """One row per action: ``omega`` [rad/s], ``omega_deg``, ``eer`` [bits], ``d``, ``J``,
        ``feasible``, ``chosen`` (built on access, so the loop pays nothing for it)."""
        return pd.DataFrame({"omega": self.omegas, "omega_deg": np.rad2deg(self.omegas),
                             "eer": self.eers, "d": self.d, "J": self.cost,
                             "feasible": (np.ones(self.cost.size, dtype=bool)
                                          if self.feasible is None else self.feasible),
                             "chosen": np.arange(self.cost.size) == self.index})


@runtime_checkable
class Planner(Protocol):
    """What :func:`magnav.sim.episode.run_episode` needs of a planner (module docstring)."""

    name: str

    def plan(self, particles: ArrayLike, weights: ArrayLike, goal: ArrayLike, *,
             rng: np.random.Generator, **kw: Any) -> PlanResult:
        ...

    def params(self) -> dict:
        ...

    def reset(self) -> None:
        ...


#: Name -> factory ``(field, cfg, **kw) -> planner`` (each registered class's ``from_config``);
#: ``cfg`` holds every key of :data:`magnav.params.PAPER_DEFAULTS`.
PLANNERS: dict[str, Callable] = {}


def register(cls: type) -> type:
    """Class decorator: register ``cls.from_config`` under ``cls.name`` in :data:`PLANNERS`."""
    if not isinstance(getattr(cls, "name", None), str) or not callable(
            getattr(cls, "from_config", None)):
        raise TypeError(f"{cls!r} needs a name and a from_config(field, cfg, **kw) classmethod")
    if cls.name in PLANNERS:
        raise ValueError(f"a planner named {cls.name!r} is registered already")
    PLANNERS[cls.name] = cls.from_config
    return cls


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
    return str(getattr(planner, "name", type(planner).__name__))


def planner_params(planner) -> dict:
    """``planner.params()`` when it has one, else ``{}``."""
    fn = getattr(planner, "params", None)
    return dict(fn()) if callable(fn) else {}
