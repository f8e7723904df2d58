r"""Navigability maps: where the bound allows a confident arrival at all, and what planning buys.

After Reynaud & Louis (2010), navigability maps from a recursive Cramér-Rao bound: for every
goal g of a grid over a map, the posterior bound's covariance at g (the recursion of
:func:`magnav.estimation.information.pcrb`, the Jacobians along the nominal path, the prior
:math:`\operatorname{diag}(\mathrm{init\_std}^2)` at the start) gives the probability that a
robot whose estimate ends at g's centre has its true position within the tolerance r,

.. math:: p(g) = P(\lVert e\rVert < r),\quad e \sim \mathcal N(0, P_{xy}(g))

(:func:`magnav.estimation.arrival.disk_probability`), for two paths from the start:

* ``p_straight``: the straight line start -> g;
* ``p_planned``: the chance-constrained plan of the roadmap planner's ``objective="arrival"``
  (:class:`magnav.planning.roadmap.RoadmapPlanner`): the lattice labelled once from the start,
  each node w a candidate fix before a straight last leg w -> g; the shortest candidate whose
  probability reaches the confidence, else the most probable (``planned_length`` [m]).

The bound is a lower bound on the estimation error of any filter: where ``p_planned`` stays
below ``arrival_confidence`` no planner can claim the goal honestly with this sensor and
motion noise; the figure shows both, and their difference is what planning for arrival buys.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from magnav.estimation.arrival import disk_probability
from magnav.params import PAPER_DEFAULTS
from magnav.planning.gaussian import straight_legs
from magnav.planning.roadmap import RoadmapPlanner

__all__ = ["navigability_map", "goal_grid"]


def goal_grid(field, n: Sequence[int] = (12, 9), margin: float = 0.3) -> np.ndarray:
    """Goals (n_x * n_y, 2) [m] on a regular grid over the map, ``margin`` [m] inside it."""
    x0, x1, y0, y1 = field.extent
    xs = np.linspace(x0 + margin, x1 - margin, int(n[0]))
    ys = np.linspace(y0 + margin, y1 - margin, int(n[1]))
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def navigability_map(field, start: Sequence[float], goals: np.ndarray, *,
                     params: Mapping | None = None, chunk: int = 64) -> pd.DataFrame:
    """One row per goal: ``goal_x``, ``goal_y`` [m], ``straight_length`` and
    ``planned_length`` [m], ``p_straight`` and ``p_planned`` (module docstring).

    Parameters
    ----------
    field : GridMap
        The map [nT].
    start : (x, y, theta)
        The start pose [m, m, rad].
    goals : array (G, 2)
        Goals [m] (:func:`goal_grid`).
    params : mapping, optional
        Run parameters over :data:`magnav.params.PAPER_DEFAULTS` (``v``, ``dt``,
        ``motion_std``, ``sigma``, ``init_std``, ``goal_tolerance``, ``arrival_confidence``,
        ``omegas_deg``, ``backend``).
    chunk : int
        Goals evaluated per batch of last legs.
    """
    cfg = {**PAPER_DEFAULTS, **(params or {}), "stop_on": "confident"}
    s = np.asarray(start, dtype=float)
    g = np.asarray(goals, dtype=float)
    if g.ndim != 2 or g.shape[1] != 2 or not len(g):
        raise ValueError(f"goals must be an array (G, 2) [m]; got shape {g.shape}")
    if not field.contains(s[0], s[1]) or not np.all(field.contains(g[:, 0], g[:, 1])):
        raise ValueError("the start and every goal must be on the map")
    tol, conf = float(cfg["goal_tolerance"]), float(cfg["arrival_confidence"])
    P0 = np.diag(np.square(np.asarray(cfg["init_std"], dtype=float)))
    planner = RoadmapPlanner.from_config(field, {**cfg, "backend": cfg["backend"]})
    kw = {"v": planner.v, "dt": planner.dt, "motion_std": planner.motion_std,
          "sigma": planner.sigma, "backend": planner.backend}
    straight = straight_legs(field, P0, np.repeat(s[None, :2], len(g), 0), g, **kw)
    lat = planner.lattice
    _, cov, _, dist = lat.labels(s[:2], P0, planner.lam)
    nodes = np.flatnonzero(np.isfinite(dist))
    xy = lat.xy[nodes]
    p_planned = np.empty(len(g))
    planned_length = np.empty(len(g))
    for c0 in range(0, len(g), chunk):
        gc = g[c0:c0 + chunk]
        legs_from = np.tile(xy, (len(gc), 1))
        legs_to = np.repeat(gc, len(nodes), axis=0)
        pg = straight_legs(field, np.tile(cov[nodes], (len(gc), 1, 1)), legs_from, legs_to,
                           **kw)
        prob = disk_probability(pg[:, :2, :2], tol).reshape(len(gc), len(nodes))
        length = dist[nodes][None, :] + np.hypot(xy[None, :, 0] - gc[:, 0, None],
                                                 xy[None, :, 1] - gc[:, 1, None])
        for i in range(len(gc)):
            ok = prob[i] >= conf
            j = (int(np.flatnonzero(ok)[np.argmin(length[i, ok])]) if ok.any()
                 else int(np.lexsort((length[i], -prob[i]))[0]))
            p_planned[c0 + i], planned_length[c0 + i] = prob[i, j], length[i, j]
    return pd.DataFrame({"goal_x": g[:, 0], "goal_y": g[:, 1],
                         "straight_length": np.hypot(g[:, 0] - s[0], g[:, 1] - s[1]),
                         "planned_length": planned_length,
                         "p_straight": disk_probability(straight[:, :2, :2], tol),
                         "p_planned": np.maximum(p_planned, 0.0)})
