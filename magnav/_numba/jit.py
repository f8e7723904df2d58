"""Compile every numba kernel once (or load it from the cache) and report how long that took.

The cache folder is :func:`magnav._numba.predictive.cache_dir`; the first :func:`warmup` of a process
with a fresh cache is the JIT compile time (``jit_compile_s`` of ``make bench``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from magnav._numba import eer as compiled_eer
from magnav._numba import summary as compiled_filter
from magnav._numba.eer import warm as warm_eer
from magnav._numba.predictive import (
    fast_exp,
    log_predictive_all,
    log_predictive_cells,
    log_predictive_slab,
    propagate,
    update_terms,
)
from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.maps.grid import gaussian_peak_map
from magnav.planning.gaussian import propagate as propagate_cov

__all__ = ["warmup", "jit_compile_seconds"]

_jit_seconds: float | None = None


def _warm_calls() -> None:
    rng = np.random.default_rng(0)
    field, motion, sensor = gaussian_peak_map(), MotionModel(), MeasurementModel()
    p = np.array([0.5, 2.25, 0.0]) + rng.standard_normal((40, 3)) * (0.1, 0.1, 0.1)
    lw = np.full(40, -math.log(40))
    x = propagate(p, rng.standard_normal((40, 3)), 0.2, 0.1, motion)
    update_terms(x, lw, 25000.0, field, sensor)
    lp = log_predictive_all(x, p, lw, motion=motion, v=0.2, omega=0.1)
    log_predictive_cells(x, p, lw, motion=motion, v=0.2, omega=0.1)
    log_predictive_slab(x, p, lw, motion=motion, v=0.2, omega=0.1)
    fast_exp(np.array([-1.0]))
    compiled_filter.entropies(lp, lw, lw)
    compiled_filter.entropies(lp, lw, None)
    compiled_filter.estimate(x, lw)
    compiled_filter.ess(lw)
    warm_eer(field, motion, sensor)
    compiled_eer._distance(p, np.exp(lw), 5.0, 2.0, np.array([0.1, -0.1]), 0.2, 0.1)
    compiled_eer._systematic(np.exp(lw), 7, 0.5)
    th = np.zeros((2, 3))
    propagate_cov(np.eye(3) * 1e-4, th, np.zeros((2, 3, 2)), v=0.2, dt=0.1,
                  motion_std=(0.01, 0.01, 0.01), sigma=150.0)


def warmup() -> float:
    """Compile (or load from the cache) every kernel; return the wall time [s] it took.

    The first call in a process with a fresh cache is the JIT compile time
    (``jit_compile_s`` of ``bench/compiled_bench.py``); later calls return about 0.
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
