r"""The backend seam: the numpy reference and the compiled (numba) kernels behind one interface.

Every computation of the closed loop that has a compiled twin is a method of
:class:`Backend`; :class:`NumpyBackend` calls the readable reference (the module named in each
method's docstring, with its equation), :class:`NumbaBackend` the kernels of the private
package ``magnav._numba`` (this module is the only one that imports it). A caller chooses once,
``get_backend("numpy" | "numba" | "auto", field)``, and then carries no backend branches:
:class:`~magnav.estimation.particle_filter.ParticleFilter`,
:class:`~magnav.planning.eer.EERPlanner` and the belief planners hold the object and call it.

Both backends take their random numbers from the caller's :class:`numpy.random.Generator`, in
the same calls, order and shapes (numba never draws), so the same seed gives the same draws
and the same decisions on both; the numbers agree to rounding (``tests/estimation/
test_backend.py``: 1e-12 for sums and estimates, 1e-9 nats for the entropies).

Entropy methods (``method`` of :meth:`Backend.log_predictive`) mean the same computation on
every backend:

``"exact"``
    every pair of the predictive sum :math:`\ell_i = \log\sum_j p(x_k^i\mid x_{k-1}^j)
    w_{k-1}^j` (numpy: the log-transition matrix with log-sum-exp; numba: the all-pairs kernel);
``"truncated"``
    pairs within ``cutoff_sigma`` noise standard deviations, with the rigorous per-row bound
    :math:`\delta_i` of :mod:`magnav.estimation.predictive`; rows whose bound exceeds 1e-3
    nats are summed in full (numpy: a sorted window along the widest axis; numba: a cell list
    over x-y columns);
``"auto"`` (the experiments' default)
    up to :data:`magnav.params.DENSE_MAX_N` particles every :math:`\ell_i` within 1e-10 nats
    of the exact sum (numpy: the exact product form; numba: a one-axis slab, rows with a bound
    above 1e-10 nats summed in full), ``"truncated"`` above.

The old names ``"dense"`` (= "exact") and ``"sweep"``, ``"kdtree"`` (= "truncated") are
accepted with a :class:`DeprecationWarning`; the kd-tree itself is a benchmark alternative
(``bench/kdtree.py``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from magnav.estimation import transfer
from magnav.estimation.backend_base import Backend
from magnav.estimation.eer import (
    EERSpec,
    checked_belief,
    filter_reference,
)
from magnav.estimation.entropy import (
    LN2,
)
from magnav.estimation.predictive import check_entropy_method
from magnav.maps.bilinear import SNAP
from magnav.params import DENSE_MAX_N

__all__ = ["NumpyBackend", "NumbaBackend", "BACKENDS", "get_backend",
           "compiled_episode", "entropy_kernel_args", "LOOP_FLOATS", "LOOP_INTS",
           "compute_backend", "supports_map", "map_args", "warmup", "jit_compile_seconds"]

#: The compute backends (``"auto"`` resolves to one of them, :func:`compute_backend`).
BACKENDS = ("numpy", "numba")
def supports_map(field) -> bool:
    """Whether the compiled kernels can evaluate ``field``: a bilinear GridMap without masked
    nodes (a :class:`magnav.maps.grid.MaskedGridMap`'s holes need the reference's checks)."""
    mask = getattr(field, "mask", None)
    return (getattr(field, "method", None) == "linear" and hasattr(field, "dx")
            and (mask is None or not np.any(mask)))


def compute_backend(backend: str, field) -> str:
    """``"numpy"``, ``"numba"``, or for ``"auto"`` (the default of
    :data:`magnav.params.PAPER_DEFAULTS`) ``"numba"`` when the kernels support ``field``, else
    ``"numpy"``."""
    if backend == "auto":
        return "numba" if supports_map(field) else "numpy"
    if backend not in BACKENDS:
        raise ValueError(f"backend must be 'auto' or one of {BACKENDS}; got {backend!r}")
    return backend


NumpyBackend = Backend


class NumbaBackend(Backend):
    """The compiled kernels of ``magnav._numba``: bilinear maps only (:func:`supports_map`);
    EER with a sequential update or noisy hypotheses falls back to the numpy reference."""

    name = "numba"

    def __init__(self) -> None:
        from magnav._numba import covariance, eer, lattice, legs, predictive, step, summary

        self._k = {"covariance": covariance, "eer": eer, "lattice": lattice, "legs": legs,
                   "predictive": predictive, "step": step, "summary": summary}

    def propagate(self, particles, v, omega, motion, rng):
        noise = rng.standard_normal(particles.shape)
        return self._k["step"].propagate(particles, noise, v, omega, motion)

    def weigh(self, particles, log_weights, z, field, measurement):
        return self._k["step"].update_terms(particles, log_weights, _finite(z), map_args(field),
                                            measurement.sigma, measurement.off_map == "reject")

    def weigh_offset(self, particles, log_weights, z, field, measurement, offset, sigma):
        return self._k["step"].update_terms_offset(particles, log_weights, _finite(z),
                                                   map_args(field), offset, sigma,
                                                   measurement.off_map == "reject")

    def log_predictive(self, x_new, x_old, log_w_prev, *, motion, v, omega, method="auto",
                       cutoff_sigma=7.0):
        return self._k["predictive"].log_predictive(
            x_new, x_old, log_w_prev, motion=motion, v=v, omega=omega,
            method=check_entropy_method(method), cutoff_sigma=cutoff_sigma,
            dense_max_n=DENSE_MAX_N)

    def entropies(self, log_pred, log_w_prev, log_likelihood):
        return self._k["summary"].entropies(log_pred, log_w_prev, log_likelihood)

    def estimate(self, particles, log_weights):
        return self._k["summary"].estimate(particles, log_weights)

    def ess(self, log_weights):
        return self._k["summary"].ess(log_weights)

    def eer(self, spec, particles, weights, rng, filter_entropy=None):
        if not self._eer_supported(spec):
            return super().eer(spec, particles, weights, rng, filter_entropy)
        return self._eer(spec, *checked_belief(particles, weights), rng, filter_entropy)

    def eer_and_distance(self, spec, particles, weights, goal, rng, filter_entropy=None):
        if not self._eer_supported(spec):
            return super().eer_and_distance(spec, particles, weights, goal, rng,
                                            filter_entropy)
        p, w = checked_belief(particles, weights)
        eer, feasible = self._eer(spec, p, w, rng, filter_entropy)
        g = np.asarray(goal, dtype=float)
        d = self._k["eer"].distance(p, w, float(g[0]), float(g[1]), spec.omegas, spec.v,
                                    spec.motion.dt)
        return eer, feasible, d

    def covariance_steps(self, p6, a13, a23, gx, gy, q, s2, active=None):
        args = (*(np.ascontiguousarray(a) for a in (p6, a13, a23, gx, gy)), *map(float, q),
                float(s2))
        k = self._k["covariance"]
        if active is None:
            return k.covariance_steps(*args)
        return k.covariance_steps_masked(*args, np.ascontiguousarray(active, dtype=np.bool_))

    def edge_transfers(self, field, p0, p1, *, v, dt, motion_std, sigma):
        d, length, k, heading = transfer.edge_steps(p0, p1, v=v, dt=dt)
        psi = np.empty((len(p0), 2, 6, 6))  # the reference's groups; their points in the kernel
        args = (*map_args(field), SNAP, np.square(np.asarray(motion_std, dtype=float)),
                float(sigma) ** 2)
        for kk in np.unique(k):
            sel = np.flatnonzero(k == kk)
            th = np.broadcast_to(heading[sel, None], (sel.size, kk))
            a13, a23 = -v * dt * np.sin(th), v * dt * np.cos(th)  # the reference's F entries
            psi[sel] = self._k["lattice"].edge_chains(
                np.ascontiguousarray(p0[sel]), np.ascontiguousarray(d[sel]), a13, a23, *args,
                int(kk // 2))
        return psi, k * dt, length

    def leg_covariances(self, field, P0, p0, p1, *, v, dt, motion_std, sigma):
        if not supports_map(field):  # the reference's gradient; its recursion has the same bits
            return super().leg_covariances(field, P0, p0, p1, v=v, dt=dt,
                                           motion_std=motion_std, sigma=sigma)
        a = np.ascontiguousarray(p0, dtype=float)
        d = np.ascontiguousarray(np.broadcast_to(np.asarray(p1, dtype=float), a.shape) - a)
        k = np.maximum(1, np.rint(np.hypot(d[:, 0], d[:, 1]) / (v * dt)).astype(int))
        p6, a13, a23, q, s2 = transfer._recursion_inputs(
            P0, np.arctan2(d[:, 1], d[:, 0]), int(k.max()), v=v, dt=dt, motion_std=motion_std,
            sigma=sigma)
        p = self._k["legs"].leg_steps(np.ascontiguousarray(p6), a13, a23, a, d, k,
                                      *map_args(field), SNAP, *map(float, q), s2)
        return transfer._full(p)

    def apply_transfer(self, psi, P):
        psi, P = np.asarray(psi, dtype=float), np.asarray(P, dtype=float)
        shape = np.broadcast_shapes(psi.shape[:-2], P.shape[:-2])
        flat = [np.array(np.broadcast_to(a, (*shape, *a.shape[-2:])), order="C").reshape(
            (-1, *a.shape[-2:])) for a in (psi, P)]  # a writeable copy: one kernel signature
        return self._k["lattice"].apply_transfers(*flat).reshape((*shape, 3, 3))

    def label_search(self, graph, hdist, init, *, lam, v, logdet_floor, band, goal_node=None):
        nodes, c0, p0, d0 = init
        c = np.ascontiguousarray
        *out, status = self._k["lattice"].label_search(
            graph["starts"], graph["dst"], c(graph["psi"]), graph["dur"], graph["len"],
            c(hdist, dtype=float), c(nodes, dtype=np.int64), c(c0, dtype=float),
            c(p0, dtype=float), c(d0, dtype=float), float(lam), float(v),
            float(logdet_floor), float(band), -1 if goal_node is None else int(goal_node))
        if status:  # an edge cost negative or not finite: the reference raises its error
            return super().label_search(graph, hdist, init, lam=lam, v=v,
                                        logdet_floor=logdet_floor, band=band,
                                        goal_node=goal_node)
        return tuple(out)

    @staticmethod
    def _eer_supported(spec: EERSpec) -> bool:
        return (spec.update == "horizon_end" and not spec.hypothesis_noise
                and supports_map(spec.field))

    def _eer(self, spec, p, w, rng, filter_entropy):
        """The draws (one uniform for the hypotheses, then the (H, M, 3) noise; as the
        reference), then the fused kernel; EER from nats to bits here (one LN2)."""
        h_filter = filter_reference(spec, filter_entropy)
        k, motion = self._k["eer"], spec.motion
        x0 = p[k.systematic(w, spec.n_hypotheses, rng.random())]
        noise = rng.standard_normal((spec.horizon, spec.n_hypotheses, 3)) * motion.std
        nats, feasible = k.eer_kernel(
            x0, noise, spec.omegas, spec.v, motion.dt, motion.std, motion.log_norm,
            *map_args(spec.field), spec.measurement.sigma,
            spec.measurement.off_map == "reject", 0.0 if h_filter is None else h_filter,
            h_filter is not None, spec.weighting == "paper")
        return nats / LN2, feasible


def _finite(z) -> float:
    """The reading ``z`` [nT] as a float; ValueError when it is NaN or infinite (the numpy
    reference's check, :meth:`magnav.estimation.models.MeasurementModel.innovations`)."""
    z = float(z)
    if not math.isfinite(z):
        raise ValueError(f"measurement z must be a finite number of nT; got {z}")
    return z


def map_args(field) -> tuple:
    """The bilinear map as plain numbers and the flat node values (the kernels' map)."""
    x0, x1, y0, y1 = field.extent
    return (x0, x1, y0, y1, field.dx, field.dy, field.shape[1], field.shape[0],
            np.ascontiguousarray(field.values).ravel())


_INSTANCES: dict[str, Any] = {}


def get_backend(backend: str = "numpy", field=None) -> Backend:
    """The backend object for ``backend`` ("numpy", "numba" or "auto", resolved against
    ``field`` by :func:`compute_backend`); ``"numba"`` needs a bilinear map.

    Raises
    ------
    ValueError
        An unknown name, or "numba" with a map the kernels cannot evaluate.
    """
    name = compute_backend(backend, field)
    if name == "numba" and field is not None and not supports_map(field):
        raise ValueError("backend='numba' needs a bilinear GridMap (method='linear')")
    if name not in _INSTANCES:
        _INSTANCES[name] = NumbaBackend() if name == "numba" else NumpyBackend()
    return _INSTANCES[name]


#: The per-step float and integer outputs of :func:`compiled_episode`, in column order
#: (:data:`magnav._numba.loop.FLOATS` and ``INTS``; spelled out here so that reading a result
#: does not import numba).
LOOP_FLOATS = ("x", "y", "theta", "x_est", "y_est", "theta_est", "cov_xx", "cov_xy", "cov_xt",
               "cov_yy", "cov_yt", "cov_tt", "entropy", "entropy_printed", "omega", "v", "z",
               "eer", "ess", "p_goal", "credible_level", "cycle_s")
LOOP_INTS = ("resampled", "update_skipped", "plan_fallback", "status")


def entropy_kernel_args(n: int, motion, method: str, cutoff_sigma: float
                        ) -> tuple[float, float, bool, float]:
    """The Boers kernel's ``(cutoff, row_tol, truncate, side)`` that the numba backend's
    :meth:`NumbaBackend.log_predictive` uses for ``n`` particles and ``method``."""
    from magnav._numba.predictive import kernel_args

    return kernel_args(int(n), motion, check_entropy_method(method), float(cutoff_sigma),
                       DENSE_MAX_N)


def _rob_types(rob: tuple) -> tuple:
    """The robust options with the kernel's types (one compiled signature)."""
    kinds = (float, float, float, bool, float, bool, bool, float, float, float)
    return tuple(t(v) for t, v in zip(kinds, rob, strict=True))


def compiled_episode(truth0: NDArray, particles: NDArray, log_weights: NDArray, gx: float,
                     gy: float, max_steps: int, motion, v: float, map_tuple: tuple,
                     measurement, threshold: float, ent: tuple, omegas: NDArray, m: int,
                     hzn: int, alpha: float, w_d: float, d_unit: float, w_h: float,
                     use_ref: bool, h_initial: float, paper: bool, stop_code: int, tol: float,
                     rob: tuple, rec_std: NDArray, kidnap: NDArray, z_offset: NDArray,
                     dropout: NDArray, rng_truth: np.random.Generator,
                     rng_sensor: np.random.Generator, rng_filter: np.random.Generator,
                     rng_plan: np.random.Generator
                     ) -> tuple[int, int, NDArray, NDArray]:
    """One closed-loop episode in one numba call (:func:`magnav._numba.loop.episode_loop`,
    used by :mod:`magnav.sim.compiled`): ``(steps, termination code, floats (max_steps,
    len(LOOP_FLOATS)), ints (max_steps, len(LOOP_INTS)))``; the draws from the generators."""
    from magnav._numba import loop

    std = np.array(motion.std, dtype=float)
    std.setflags(write=False)  # one signature (the cached one) whatever the caller passes
    flat = map_tuple[8].view()
    flat.setflags(write=False)
    map_tuple = (*map(float, map_tuple[:6]), int(map_tuple[6]), int(map_tuple[7]), flat)
    out_f = np.zeros((max_steps, len(LOOP_FLOATS)))
    out_i = np.zeros((max_steps, len(LOOP_INTS)), dtype=np.int64)
    steps, code = loop.episode_loop(
        np.array(truth0, dtype=float), np.array(particles, dtype=float),
        np.array(log_weights, dtype=float), float(gx), float(gy), int(max_steps),
        float(motion.dt), std, float(motion.log_norm), float(v), map_tuple,
        float(measurement.sigma), measurement.off_map == "reject", float(threshold),
        (float(ent[0]), float(ent[1]), bool(ent[2]), float(ent[3])),
        np.array(omegas, dtype=float), int(m), int(hzn), float(alpha), float(w_d),
        float(d_unit), float(w_h), bool(use_ref), float(h_initial), bool(paper),
        int(stop_code), float(tol), _rob_types(rob),
        np.ascontiguousarray(rec_std, dtype=float), np.ascontiguousarray(kidnap, dtype=float),
        np.ascontiguousarray(z_offset, dtype=float),
        np.ascontiguousarray(dropout, dtype=np.bool_), rng_truth,
        rng_sensor, rng_filter, rng_plan, out_f, out_i)
    return int(steps), int(code), out_f, out_i


def warmup() -> float:
    """Compile (or load from the cache) every kernel; the wall time [s] it took (the first
    call of a process with a fresh cache is the JIT compile time, ``jit_compile_s`` of
    ``make bench``; later calls take about 0)."""
    from magnav._numba import jit

    return jit.warmup()


def jit_compile_seconds() -> float:
    """Wall time [s] of the first :func:`warmup` of this process (runs it if needed)."""
    from magnav._numba import jit

    return jit.jit_compile_seconds()
