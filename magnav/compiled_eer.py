r"""Compiled (numba) expected entropy reduction: the fused horizon-end EER of
:class:`magnav.planner.EERPlanner` with ``backend="numba"``.

Same draws as :meth:`~magnav.planner.EERPlanner.expected_entropy_reduction` (hypothesis indexes
by systematic resampling, then standard-normal motion noise (H, M, 3), from the caller's
generator), then per action a, one pass:

1. propagate the M hypotheses H steps under :math:`(V, \omega_a)` (heading wrapped after every
   step, as the reference), keeping :math:`x_H^i` and the last-step means
   :math:`\mu_j = f(x_{H-1}^j, u_a)`;
2. :math:`\ell_i = \log\frac1M\sum_j \mathcal N(x_H^i; \mu_j, Q)` (noise-scaled distance,
   heading difference wrapped) [nats];
3. hypothesis h reads :math:`z_h = m(x_H^h)`; with :math:`q_{hi} = ((z_h - m(x_H^i))/\sigma)^2`
   and :math:`e_{hi} = e^{-(q_{hi} - \min_i q_{hi})/2}` over the particles i that may carry
   weight (``inside[a, i]``; every particle with ``off_map="clamp"``), with M read as |I|,

   .. math:: H^{(h)}_{post} = \log\frac{e^{c - \min_i q_{hi}/2}\, S_h}{M}
             - \frac{\sum_i e_{hi}(c - q_{hi}/2 + \ell_i)}{S_h},\quad S_h = \sum_i e_{hi},

   :math:`c = -\log\sigma - \tfrac12\log 2\pi` (the reference :meth:`_eer_tail` with uniform
   prior weights, written without the N x N matrices);
4. :math:`\mathrm{EER}_a = (H_{ref} - \tfrac1M\sum_h H^{(h)}_{post}) / \ln 2` [bits], with
   :math:`H_{ref} = -\tfrac1M\sum_i \ell_i` ("predicted") or the filter's entropy.

Off-map particles are dropped as in the reference (prior, H_ref and posteriors over the inside
set I, mean over the hypotheses in I); an action with no particle on the map is infeasible
(EER 0, ``feasible`` False). Supported: horizon-end
update, corrected weighting, both references, noise-free hypotheses, both ``off_map`` modes,
bilinear maps; :func:`supported` says whether a planner qualifies (else the planner uses numpy).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from magnav.compiled import FASTMATH, TWO_PI, _bilinear, _exp, _wrap, map_args, supports_map
from magnav.resampling import systematic_indexes

__all__ = ["expected_entropy_reduction", "supported", "eer_kernel"]

LN2 = math.log(2.0)


@njit(cache=True)
def eer_kernel(x0, noise, omegas, v, dt, std, log_norm, x_lo, x_hi, y_lo, y_hi, dx, dy, nx,
               ny, vflat, sigma, reject, h_filter, use_filter):
    """EER [bits] (A,) of every action; ``noise`` is (H, M, 3) already multiplied by std."""
    n_a, m, hzn = omegas.size, x0.shape[0], noise.shape[0]
    period = TWO_PI / std[2]
    c = -math.log(sigma) - 0.5 * math.log(TWO_PI)
    y0, y1, y2 = np.empty(m), np.empty(m), np.empty(m)
    m0, m1, m2 = np.empty(m), np.empty(m), np.empty(m)
    val = np.empty(m)
    inside = np.empty(m, np.bool_)
    lp = np.empty(m)
    eer = np.empty(n_a)
    feasible = np.ones(n_a, np.bool_)
    for a in range(n_a):
        om = omegas[a]
        for h in range(m):
            px, py, pt = x0[h, 0], x0[h, 1], x0[h, 2]
            qx, qy, qt = px, py, pt
            for t in range(hzn):
                qx, qy, qt = px, py, pt
                px = (qx + v * math.cos(qt) * dt) + noise[t, h, 0]
                py = (qy + v * math.sin(qt) * dt) + noise[t, h, 1]
                pt = _wrap(_wrap(qt + om * dt) + noise[t, h, 2])
            y0[h], y1[h], y2[h] = px / std[0], py / std[1], pt / std[2]
            m0[h] = (qx + v * math.cos(qt) * dt) / std[0]
            m1[h] = (qy + v * math.sin(qt) * dt) / std[1]
            m2[h] = _wrap(qt + om * dt) / std[2]
            val[h], inside[h] = _bilinear(px, py, x_lo, x_hi, y_lo, y_hi, dx, dy, nx, ny,
                                          vflat)
        if reject and not inside.any():
            eer[a] = 0.0
            feasible[a] = False
            continue
        if not reject:
            inside[:] = True
        h_ref, h_post = _action_sums(y0, y1, y2, m0, m1, m2, val, inside, lp, period, c,
                                     log_norm, sigma, reject)
        eer[a] = ((h_filter if use_filter else h_ref) - h_post) / LN2
    return eer, feasible


@njit(cache=True, fastmath=FASTMATH)
def _action_sums(y0, y1, y2, m0, m1, m2, val, inside, lp, period, c, log_norm, sigma, reject):
    """(H_ref "predicted", mean_h H_post) [nats] of one action over the particles with
    ``inside`` (prior 1/|I|); fills lp (M,) with l_i."""
    m = y0.size
    inv_p = 1.0 / period
    n_in = 0
    for i in range(m):
        n_in += 1 if inside[i] else 0
    log_m = math.log(n_in)
    for i in range(m):
        acc = 0.0
        for j in range(m):
            d0 = y0[i] - m0[j]
            d1 = y1[i] - m1[j]
            d2 = y2[i] - m2[j]
            d2 -= period * np.rint(d2 * inv_p)
            e = _exp(max(-0.5 * (d0 * d0 + d1 * d1 + d2 * d2), -700.0))
            acc += e if inside[j] else 0.0
        if acc > 1e-280:
            lp[i] = math.log(acc) + log_norm - log_m
        else:  # far from every mean: max-shifted sum
            best = -np.inf
            for j in range(m):
                d0, d1 = y0[i] - m0[j], y1[i] - m1[j]
                d2 = y2[i] - m2[j]
                d2 -= period * np.rint(d2 * inv_p)
                if inside[j]:
                    best = max(best, -0.5 * (d0 * d0 + d1 * d1 + d2 * d2))
            acc = 0.0
            for j in range(m):
                d0, d1 = y0[i] - m0[j], y1[i] - m1[j]
                d2 = y2[i] - m2[j]
                d2 -= period * np.rint(d2 * inv_p)
                e = math.exp(-0.5 * (d0 * d0 + d1 * d1 + d2 * d2) - best)
                acc += e if inside[j] else 0.0
            lp[i] = math.log(acc) + best + log_norm - log_m
    h_ref = 0.0
    for i in range(m):
        h_ref -= lp[i] if inside[i] else 0.0
    h_ref /= n_in
    acc_h = 0.0
    for h in range(m):
        if not inside[h]:  # off-map hypotheses carry no information: dropped from the mean
            continue
        zh = val[h]
        qmin = np.inf
        for i in range(m):
            r = (zh - val[i]) / sigma
            if inside[i]:
                qmin = min(qmin, r * r)
        s = 0.0
        t_sum = 0.0
        for i in range(m):
            r = (zh - val[i]) / sigma
            q = r * r
            e = _exp(max(-0.5 * (q - qmin), -700.0))
            ok = inside[i]
            s += e if ok else 0.0
            t_sum += e * (c - 0.5 * q + lp[i]) if ok else 0.0
        acc_h += (c - 0.5 * qmin + math.log(s) - log_m) - t_sum / s
    return h_ref, acc_h / n_in


def supported(planner) -> bool:
    """Whether the kernel reproduces ``planner``'s options (else the numpy path is used)."""
    return (planner.update == "horizon_end" and planner.weighting == "corrected"
            and not planner.hypothesis_noise and supports_map(planner.field))


def expected_entropy_reduction(planner, particles: ArrayLike, weights: ArrayLike,
                               rng: np.random.Generator,
                               filter_entropy: float | None = None,
                               return_feasible: bool = False
                               ) -> NDArray | tuple[NDArray, NDArray]:
    """EER [bits] (n_actions,) as :meth:`magnav.planner.EERPlanner.expected_entropy_reduction`
    (same draws from ``rng``; with ``return_feasible`` also the feasibility mask); when
    :func:`supported` is False, the numpy
    :meth:`~magnav.planner.EERPlanner.expected_entropy_reduction_fast`."""
    if not supported(planner):  # the numpy path that plan(fast=True) takes
        return planner.expected_entropy_reduction_fast(particles, weights, rng, filter_entropy,
                                                       return_feasible)
    p = np.asarray(particles, dtype=float)
    w = np.asarray(weights, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or w.shape != (p.shape[0],):
        raise ValueError(f"particles must be (N, 3) and weights (N,); got {p.shape}, {w.shape}")
    use_filter = planner.reference == "filter"
    if use_filter and (filter_entropy is None or not np.isfinite(filter_entropy)):
        raise ValueError("reference='filter' needs the filter's finite entropy; "
                         f"got {filter_entropy!r}")
    motion = planner.motion
    x0 = p[systematic_indexes(w, planner.m, rng)]
    noise = rng.standard_normal((planner.horizon, planner.m, 3)) * motion.std
    eer, feasible = eer_kernel(x0, noise, planner.omegas, planner.v, motion.dt, motion.std,
                               motion.log_norm, *map_args(planner.field),
                               planner.measurement.sigma,
                               planner.measurement.off_map == "reject",
                               float(filter_entropy) if use_filter else 0.0, use_filter)
    return (eer, feasible) if return_feasible else eer


def warm(field, motion, measurement) -> None:
    """Compile the kernel (one small call)."""
    rng = np.random.default_rng(0)
    x0 = np.array([0.5, 2.25, 0.0]) + 0.05 * rng.standard_normal((4, 3))
    eer_kernel(x0, rng.standard_normal((2, 4, 3)) * motion.std, np.array([0.1, -0.1]), 0.2,
               motion.dt, motion.std, motion.log_norm, *map_args(field), measurement.sigma,
               True, 0.0, False)
