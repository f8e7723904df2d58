"""Compile every numba kernel once (or load it from the cache) and report how long that took.

The calls use small inputs of the types the closed loop passes (float64 arrays, a bilinear
map as plain numbers, a motion model's ``dt``, ``std`` and ``log_norm``), so that every
signature the experiments use is compiled into the cache (:func:`magnav._numba.base.cache_dir`).
The first :func:`warmup` of a process with a fresh cache is the JIT compile time
(``jit_compile_s`` of ``make bench``). Reached through :func:`magnav.estimation.backend.warmup`.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np

from magnav._numba import covariance, eer, lattice, legs, loop, predictive, step, summary
from magnav._numba.base import fast_exp

__all__ = ["warmup", "jit_compile_seconds"]

_jit_seconds: float | None = None


def _warm_calls() -> None:
    rng = np.random.default_rng(0)
    std = np.array([0.01, 0.01, math.radians(0.15)])
    std.setflags(write=False)  # as MotionModel.std: a read-only array is its own signature
    motion = SimpleNamespace(dt=0.1, std=std, log_norm=float(-1.5 * math.log(2 * math.pi)
                                                             - np.log(std).sum()))
    xs, ys = np.linspace(0.0, 6.0, 13), np.linspace(0.0, 4.5, 10)
    values = 25000.0 + 1000.0 * np.exp(-0.5 * ((xs[None, :] - 3.0) ** 2 + ys[:, None] ** 2))
    flat = np.ascontiguousarray(values).ravel()
    flat.setflags(write=False)  # as a GridMap's values
    field = (0.0, 6.0, 0.0, 4.5, 0.5, 0.5, 13, 10, flat)
    p = np.array([0.5, 2.25, 0.0]) + rng.standard_normal((40, 3)) * (0.1, 0.1, 0.1)
    lw = np.full(40, -math.log(40))
    x = step.propagate(p, rng.standard_normal((40, 3)), 0.2, 0.1, motion)
    step.update_terms(x, lw, 25000.0, field, 150.0, True)
    lp = predictive.log_predictive_all(x, p, lw, motion=motion, v=0.2, omega=0.1)
    predictive.log_predictive_cells(x, p, lw, motion=motion, v=0.2, omega=0.1)
    predictive.log_predictive_slab(x, p, lw, motion=motion, v=0.2, omega=0.1)
    fast_exp(np.array([-1.0]))
    summary.entropies(lp, lw, lw)
    summary.entropies(lp, lw, None)
    summary.estimate(x, lw)
    summary.ess(lw)
    x0 = np.array([0.5, 2.25, 0.0]) + 0.05 * rng.standard_normal((4, 3))
    for paper in (False, True):
        eer.eer_kernel(x0, rng.standard_normal((2, 4, 3)) * std, np.array([0.1, -0.1]), 0.2,
                       0.1, std, motion.log_norm, *field, 150.0, True, 0.0, False, paper)
    eer.distance(p, np.exp(lw), 5.0, 2.0, np.array([0.1, -0.1]), 0.2, 0.1)
    eer.systematic(np.exp(lw), 7, 0.5)
    b, k = 2, 3
    p6 = np.ascontiguousarray(np.tile([1e-4, 0, 0, 1e-4, 0, 1e-4], (b, 1)).T)
    zeros = [np.zeros((b, k)) for _ in range(4)]
    covariance.covariance_steps(p6, *zeros, 1e-4, 1e-4, 1e-4, 150.0 ** 2)
    covariance.covariance_steps_masked(p6, *zeros, 1e-4, 1e-4, 1e-4, 150.0 ** 2,
                                       np.ones((b, k), dtype=np.bool_))
    # the belief roadmap's lattice and the planners' straight legs (magnav.estimation.transfer)
    q3, pts = np.array([1e-4, 1e-4, 1e-4]), np.array([[1.0, 1.0], [2.0, 2.0]])
    psi = lattice.edge_chains(pts, pts, *zeros[:2], *field, 1e-12, q3, 150.0 ** 2, 1)
    cov = lattice.apply_transfers(np.ascontiguousarray(psi[:, 0]),
                                  np.tile(1e-2 * np.eye(3), (2, 1, 1)))
    ints = np.array([0, 1, 2])  # two nodes, an edge each way
    lattice.label_search(ints, np.array([1, 0]), psi, np.ones(2), np.ones(2), np.zeros(2),
                         ints[:1], np.zeros(1), cov[:1], np.zeros(1), 0.25, 0.2, -18.0, 0.5, -1)
    legs.leg_steps(p6, *zeros[:2], pts, pts, ints[1:], *field, 1e-12, 1e-4, 1e-4, 1e-4, 150.0**2)
    _warm_loop(p, lw, std, motion, field)


def _warm_loop(p, lw, std, motion, field) -> None:
    """The compiled episode (:func:`magnav._numba.loop.episode_loop`) for two steps, with the
    argument types of :func:`magnav.estimation.backend.compiled_episode`."""
    rngs = [np.random.default_rng(i) for i in range(4)]
    out_f = np.zeros((2, len(loop.FLOATS)))
    out_i = np.zeros((2, len(loop.INTS)), dtype=np.int64)
    loop.episode_loop(np.array([0.5, 2.25, 0.0]), p.copy(), lw.copy(), 5.0, 2.25, 2, 0.1, std,
                      motion.log_norm, 0.2, field, 150.0, True, 0.5, (9.0, 1e-10, True, 0.0),
                      np.array([0.1, -0.1]), 4, 2, 0.9, 0.002, 1000.0, 5.0, False, 0.0, False,
                      0, 0.15, (0.0, 0.0, 0.0, False, 0.0, False, False, 0.0, 0.0, 0.0),
                      np.zeros(3), np.zeros((2, 2)), np.zeros(2), np.zeros(2, dtype=np.bool_),
                      *rngs, out_f, out_i)


def warmup() -> float:
    """Compile (or load from the cache) every kernel; return the wall time [s] it took.

    The first call in a process with a fresh cache is the JIT compile time; later calls
    return about 0.
    """
    global _jit_seconds
    t0 = time.perf_counter()
    _warm_calls()
    dt = time.perf_counter() - t0
    if _jit_seconds is None:
        _jit_seconds = dt
    return dt


def jit_compile_seconds() -> float:
    """Wall time [s] of the first :func:`warmup` of this process (runs it if needed)."""
    return warmup() if _jit_seconds is None else _jit_seconds
