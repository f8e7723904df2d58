r"""A global, information-aware planner: a belief roadmap on a lattice over the map.

After Prentice & Roy (2009, the belief roadmap) and Bry & Roy (2011): a graph over the map
whose edges carry the predicted covariance, searched from the current belief.

* **Graph.** Lattice nodes every ``spacing`` [m], at least ``margin`` [m] inside the map
  (lengths default to multiples of the step :math:`v\Delta t`, so the planner scales from the
  6 m lab to a 100 km survey);
  edges to the 16 neighbours (8 adjacent, 8 "knight" moves, so that paths bend by 26.6 deg
  steps). An edge is driven straight at the paper's speed ``v``: :math:`K = \mathrm{round}
  (\ell / (v\Delta t))` steps at the edge's heading.
* **Edge covariance.** The recursion of the bound (:mod:`magnav.planning.gaussian`, with the map's
  gradient at every step's position) as two covariance transfers per edge (first and second
  half), so relaxing an edge from any covariance costs two 6 x 6 products.
* **Objective** (``objective="integral"``, default): path length plus ``lam`` times the
  time-integral of the log det of the predicted position covariance above a floor,

  .. math:: C = \ell + \lambda v \int_0^T \big(\log\det P_{xy}(t) - \log\det P_{floor}\big)\,dt,

  (``lam`` is dimensionless: metres of path per unit of log det held over a metre driven);

  the integral by Simpson's rule over each edge's start, middle and end; :math:`P_{floor}` is
  the one-step motion noise diag(motion_std_x^2, motion_std_y^2) by default, so that every
  edge's cost is positive (a robot that holds a constant speed would otherwise gain by driving
  longer through informative ground); the floor is the unit of the log det, and changing it
  changes the weight of length (a floor lower by c adds :math:`\lambda c` per metre).
  ``objective="goal"``: the searches at lam x {0, 1/4, 1, 4} give candidate paths, and the one
  with the least :math:`\ell + \lambda_{goal}\log\det P_{xy}(T)` (``lam_goal``) is kept.
* **Search.** A* (label correcting), expanding the labels within a band of the best at once
  (one covariance per node, that of its best arrival,
  as in the belief roadmap; exact for the length part, a heuristic for the covariance part),
  heuristic = straight-line distance to the goal node.
* **Following.** Pure pursuit: the lookahead point ``lookahead`` [m] along the path beyond the
  closest point to the estimate; the action (the paper's six turn rates) whose heading after
  one step is closest to its bearing. A new plan from the current belief (mean, covariance of
  the particles) every ``replan_every`` steps or when the estimate is more than ``corridor``
  [m] from the path.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np
from numpy.typing import NDArray

from magnav.params import PAPER_DEFAULTS, ROADMAP_DEFAULTS
from magnav.planning.base import register
from magnav.planning.gaussian import (
    BeliefPlanner,
    apply_transfer,
    chain_transfer,
    heading_errors,
    map_gradient,
    pos_logdet,
    step_transfer,
)

__all__ = ["RoadmapPlanner", "NEIGHBOURS"]

#: Lattice offsets (di, dj) of the 16-neighbourhood.
NEIGHBOURS = ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1),
              (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1))


@register
class RoadmapPlanner(BeliefPlanner):
    """Belief-roadmap planner (module docstring); defaults :data:`magnav.params.
    ROADMAP_DEFAULTS` (provenance :data:`magnav.params.PLANNER_PROVENANCE`).

    Parameters
    ----------
    field : GridMap
        The magnetic map [nT].
    lam : float
        Weight of the log-det integral (dimensionless, 0.25).
    spacing : float, optional
        Lattice spacing [m] (12.5 steps, 0.25 m at the paper's 0.02 m per step).
    margin : float, optional
        Distance of the lattice from the map border [m] (12.5 steps).
    objective : {"integral", "goal"}
        What is traded against length.
    lam_goal : float
        Weight of the goal's log det for ``objective="goal"`` [m per log m^4] (0.5).
    replan_every : int
        Steps between plans (20, 2 s).
    corridor : float, optional
        Distance of the estimate from the path that forces a new plan [m] (15 steps, 0.3 m).
    lookahead : float, optional
        Pursuit distance along the path [m] (20 steps, 0.4 m).
    logdet_floor : float, optional
        :math:`\\log\\det P_{floor}` [log m^4]; default the one-step motion noise.
    goal_tolerance : float
        Within this distance of the goal [m] the target is the goal itself (0.15).
    band : float
        Labels within ``band`` x ``spacing`` of the best are expanded together, in one batch
        (2.0; 0 is plain A*, one node at a time).
    **base
        ``v``, ``omegas_deg``, ``dt``, ``motion_std``, ``sigma``
        (:class:`magnav.planning.gaussian.BeliefPlanner`).

    Attributes
    ----------
    path : ndarray (n, 2) or None
        The current path [m], from the estimate at the last plan to the goal.
    plan_ms : list of float
        Wall time of every plan [ms] (the first includes the lattice's edge transfers).
    """

    name = "roadmap"

    def __init__(self, field, *, lam: float = ROADMAP_DEFAULTS["lam"],
                 spacing: float | None = None, margin: float | None = None,
                 objective: str = ROADMAP_DEFAULTS["objective"],
                 lam_goal: float = ROADMAP_DEFAULTS["lam_goal"],
                 replan_every: int = ROADMAP_DEFAULTS["replan_every"],
                 corridor: float | None = None, lookahead: float | None = None,
                 logdet_floor: float | None = None,
                 goal_tolerance: float = PAPER_DEFAULTS["goal_tolerance"],
                 band: float = ROADMAP_DEFAULTS["band"], **base) -> None:
        super().__init__(field, **base)
        step = self.v * self.dt
        d = ROADMAP_DEFAULTS
        spacing = d["spacing_steps"] * step if spacing is None else spacing
        margin = d["margin_steps"] * step if margin is None else margin
        corridor = d["corridor_steps"] * step if corridor is None else corridor
        lookahead = d["lookahead_steps"] * step if lookahead is None else lookahead
        self.band = float(band)
        if not (math.isfinite(lam) and lam >= 0):
            raise ValueError(f"lam must be a non-negative number; got {lam!r}")
        if objective not in ("integral", "goal"):
            raise ValueError(f"objective must be 'integral' or 'goal'; got {objective!r}")
        for nm, val in (("spacing", spacing), ("corridor", corridor), ("lookahead", lookahead)):
            if not (math.isfinite(val) and val > 0):
                raise ValueError(f"{nm} must be a positive number [m]; got {val!r}")
        if int(replan_every) != replan_every or replan_every < 1:
            raise ValueError(f"replan_every must be an integer >= 1; got {replan_every!r}")
        x0, x1, y0, y1 = field.extent
        xs = np.arange(x0 + margin, x1 - margin + 1e-9, spacing)
        ys = np.arange(y0 + margin, y1 - margin + 1e-9, spacing)
        if xs.size < 2 or ys.size < 2:
            raise ValueError(f"spacing {spacing!r} m and margin {margin!r} m leave fewer than "
                             f"2 x 2 lattice nodes on the map {field.extent!r}")
        self.lam, self.lam_goal, self.objective = float(lam), float(lam_goal), objective
        self.spacing, self.margin = float(spacing), float(margin)
        self.replan_every, self.corridor = int(replan_every), float(corridor)
        self.lookahead, self.goal_tolerance = float(lookahead), float(goal_tolerance)
        q = self.motion_std
        self.logdet_floor = (float(np.log(q[0] ** 2 * q[1] ** 2)) if logdet_floor is None
                             else float(logdet_floor))
        self.xs, self.ys = xs, ys
        self._edges: dict | None = None
        self.plan_ms: list[float] = []
        self.reset()

    @classmethod
    def from_config(cls, field, cfg, **kw):
        """The planner of a run configuration: ``planner_weight`` (when not None) is ``lam``,
        ``goal_tolerance`` the run's."""
        if cfg.get("planner_weight") is not None:
            kw.setdefault("lam", float(cfg["planner_weight"]))
        kw.setdefault("goal_tolerance", cfg["goal_tolerance"])
        return cls(field, **cls.base_config(cfg), **kw)

    def params(self) -> dict:
        return {"lam": self.lam, "spacing": self.spacing, "margin": self.margin,
                "objective": self.objective, "lam_goal": self.lam_goal,
                "replan_every": self.replan_every, "corridor": self.corridor,
                "lookahead": self.lookahead, "logdet_floor": self.logdet_floor}

    def reset(self) -> None:
        """Drop the path (a new episode)."""
        self.path: NDArray | None = None
        self._since = 0

    # ------------------------------------------------------------------ edges
    def _edge_transfers(self, p0: NDArray, p1: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Half-edge transfers (E, 2, 6, 6) and durations (E,) [s] of straight edges p0 -> p1.

        Edges are grouped by their step count K so that every group is one batched chain.
        """
        d = p1 - p0
        length = np.hypot(d[:, 0], d[:, 1])
        k = np.maximum(2, np.rint(length / (self.v * self.dt)).astype(int))
        heading = np.arctan2(d[:, 1], d[:, 0])
        psi = np.empty((len(p0), 2, 6, 6))
        for kk in np.unique(k):
            sel = np.flatnonzero(k == kk)
            frac = np.arange(1, kk + 1) / kk
            px = p0[sel, 0, None] + frac * d[sel, 0, None]
            py = p0[sel, 1, None] + frac * d[sel, 1, None]
            gx, gy = map_gradient(self.field, px, py)
            th = np.broadcast_to(heading[sel, None], px.shape)
            st = step_transfer(th, np.stack([gx, gy], axis=-1), v=self.v, dt=self.dt,
                               motion_std=self.motion_std, sigma=self.sigma)
            h = kk // 2
            psi[sel, 0] = chain_transfer(st[:, :h])
            psi[sel, 1] = chain_transfer(st[:, h:])
        return psi, k * self.dt, length

    def _build(self) -> None:
        nx, ny = self.xs.size, self.ys.size
        ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        src, dst = [], []
        for di, dj in NEIGHBOURS:
            ok = (ii + di >= 0) & (ii + di < nx) & (jj + dj >= 0) & (jj + dj < ny)
            src.append(ii[ok] * ny + jj[ok])
            dst.append((ii[ok] + di) * ny + jj[ok] + dj)
        src, dst = np.concatenate(src), np.concatenate(dst)
        xy = np.column_stack([self.xs[ii.ravel()], self.ys[jj.ravel()]])
        psi, dur, length = self._edge_transfers(xy[src], xy[dst])
        order = np.argsort(src, kind="stable")
        src, dst, psi, dur, length = src[order], dst[order], psi[order], dur[order], length[order]
        starts = np.searchsorted(src, np.arange(nx * ny + 1))
        self._edges = {"xy": xy, "dst": dst, "psi": psi, "dur": dur, "len": length,
                       "starts": starts}

    # ------------------------------------------------------------------ search
    def _cost(self, l0: NDArray, lm: NDArray, l1: NDArray, dur: NDArray,
              length: NDArray) -> NDArray:
        f = self.logdet_floor
        ex = [np.maximum(a - f, 0.0) for a in (l0, lm, l1)]
        cost = length + self.lam * self.v * dur / 6.0 * (ex[0] + 4.0 * ex[1] + ex[2])
        if not np.all((cost >= 0.0) & np.isfinite(cost)):  # A* needs non-negative edges
            bad = cost[~((cost >= 0.0) & np.isfinite(cost))]
            raise ValueError(f"roadmap edge costs must be non-negative and finite; got {bad[:3]!r} "
                             f"(lam={self.lam!r}, logdet_floor={f!r})")
        return cost

    def _search(self, start: NDArray, P0: NDArray, goal: NDArray, lam: float
                ) -> tuple[NDArray, float, float]:
        """A* from ``start`` (x, y) with covariance ``P0``: (path (n, 2), length, log det at
        the goal node)."""
        e = self._edges
        xy = e["xy"]
        n = len(xy)
        gnode = int(np.argmin(np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1])))
        hdist = np.hypot(xy[:, 0] - xy[gnode, 0], xy[:, 1] - xy[gnode, 1])
        # start edges: to every node within 1.5 spacings of the start (the nearest if none)
        dist0 = np.hypot(xy[:, 0] - start[0], xy[:, 1] - start[1])
        near = np.flatnonzero(dist0 <= 1.5 * self.spacing)
        if near.size == 0:
            near = np.array([int(np.argmin(dist0))])
        psi, dur, length = self._edge_transfers(np.repeat(start[None], near.size, 0), xy[near])
        cost = np.full(n, np.inf)
        cov = np.empty((n, 3, 3))
        parent = np.full(n, -1)
        l_start = float(pos_logdet(P0))
        saved_lam, self.lam = self.lam, lam
        try:
            pm = apply_transfer(psi[:, 0], np.broadcast_to(P0, (near.size, 3, 3)))
            p1 = apply_transfer(psi[:, 1], pm)
            c = self._cost(np.full(near.size, l_start), pos_logdet(pm), pos_logdet(p1), dur,
                           length)
            heap = []
            for i, node in enumerate(near):
                if c[i] < cost[node]:
                    cost[node], cov[node], parent[node] = c[i], p1[i], -2
                    heapq.heappush(heap, (c[i] + hdist[node], c[i], int(node)))
            band = self.band * self.spacing
            # label correcting: pop a band of the best labels at once, relax all their edges in
            # one batch, re-open a node whenever it gets a better label; stop once no open
            # label can improve the goal's (the heuristic is a lower bound of the rest)
            while heap and heap[0][0] < cost[gnode]:
                f0 = heap[0][0]
                batch = []
                while heap and heap[0][0] <= f0 + band:
                    _, cu, u = heapq.heappop(heap)
                    if cu <= cost[u] and u != gnode:
                        batch.append(u)
                if not batch:
                    continue
                us = np.unique(batch)
                a, b = e["starts"][us], e["starts"][us + 1]
                sl = np.concatenate([np.arange(i, j) for i, j in zip(a, b, strict=True)])
                src = np.repeat(us, b - a)
                nb = e["dst"][sl]
                pm = apply_transfer(e["psi"][sl, 0], cov[src])
                p1 = apply_transfer(e["psi"][sl, 1], pm)
                cn = cost[src] + self._cost(pos_logdet(cov[src]), pos_logdet(pm),
                                            pos_logdet(p1), e["dur"][sl], e["len"][sl])
                order = np.lexsort((cn, nb))  # best label per target first
                first = np.ones(order.size, dtype=bool)
                first[1:] = nb[order][1:] != nb[order][:-1]
                pick = order[first]
                better = pick[cn[pick] < cost[nb[pick]]]
                for i in better:
                    node = int(nb[i])
                    cost[node], cov[node], parent[node] = cn[i], p1[i], int(src[i])
                    heapq.heappush(heap, (cn[i] + hdist[node], cn[i], node))
        finally:
            self.lam = saved_lam
        nodes = [gnode]
        while parent[nodes[-1]] >= 0:
            nodes.append(int(parent[nodes[-1]]))
        path = np.vstack([start[None], xy[nodes[::-1]], goal[None]])
        seg = np.diff(path, axis=0)
        return path, float(np.hypot(seg[:, 0], seg[:, 1]).sum()), float(pos_logdet(cov[gnode]))

    def make_path(self, start: NDArray, P0: NDArray, goal: NDArray) -> NDArray:
        """The path (n, 2) [m] from ``start`` (x, y) with covariance ``P0`` (3, 3) to ``goal``.

        Builds the lattice's edge transfers on first use; records the wall time in
        :attr:`plan_ms`.
        """
        t0 = time.perf_counter()
        if self._edges is None:
            self._build()
        start, goal = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
        if self.objective == "integral":
            path = self._search(start, P0, goal, self.lam)[0]
        else:
            best = None
            for mult in (0.0, 0.25, 1.0, 4.0):
                path, length, ld = self._search(start, P0, goal, self.lam * mult)
                score = length + self.lam_goal * ld
                if best is None or score < best[0]:
                    best = (score, path)
            path = best[1]
        self.plan_ms.append((time.perf_counter() - t0) * 1e3)
        return path

    # ------------------------------------------------------------------ following
    def _costs(self, mean: NDArray, cov: NDArray, goal: NDArray) -> tuple[NDArray, NDArray]:
        if self.path is None or self._since >= self.replan_every:
            self.path, self._since = self.make_path(mean[:2], cov, goal), 0
        s, off = _project(self.path, mean[:2])
        if off > self.corridor:
            self.path, self._since = self.make_path(mean[:2], cov, goal), 0
            s, off = _project(self.path, mean[:2])
        self._since += 1
        target = _along(self.path, s + self.lookahead)
        if math.hypot(mean[0] - goal[0], mean[1] - goal[1]) < self.lookahead:
            target = goal
        nxt = self.expected_step(mean)
        return (heading_errors(mean, self.omegas, self.dt, target),
                np.hypot(nxt[:, 0] - target[0], nxt[:, 1] - target[1]))


def _project(path: NDArray, p: NDArray) -> tuple[float, float]:
    """Arc length [m] of the point of ``path`` closest to ``p``, and that distance [m]."""
    a, b = path[:-1], path[1:]
    d = b - a
    ll = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    q = a + t[:, None] * d
    dist = np.hypot(q[:, 0] - p[0], q[:, 1] - p[1])
    i = int(np.argmin(dist))
    cum = np.concatenate([[0.0], np.cumsum(np.sqrt(ll))])
    return float(cum[i] + t[i] * np.sqrt(ll[i])), float(dist[i])


def _along(path: NDArray, s: float) -> NDArray:
    """The point of ``path`` at arc length ``s`` [m] (its end beyond)."""
    seg = np.diff(path, axis=0)
    ll = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(ll)])
    if s >= cum[-1]:
        return path[-1]
    i = int(np.searchsorted(cum, s, side="right") - 1)
    t = (s - cum[i]) / ll[i] if ll[i] > 0 else 0.0
    return path[i] + t * seg[i]
