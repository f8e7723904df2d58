r"""Uncertainty-aware action selection: expected entropy reduction (EER) against distance.

For each action :math:`a_j = [V, \omega_j]` the planner minimises (paper eqs. 17-18)

.. math:: J(a_j) = w_h\, \alpha^{\mathrm{EER}(a_j)} + w_d\, d(a_j),

with :math:`d(a_j) = \lVert \hat x_{k+1} - x_f \rVert` the distance from the expected position
:math:`\hat x_{k+1} = \bar x + V\Delta t\,[\cos(\bar\theta + \omega_j\Delta t),
\sin(\bar\theta + \omega_j\Delta t)]` (posterior mean position, circular-mean heading; the
:math:`\Delta t` on V is missing in print) to the goal, in ``distance_unit`` (millimetres by
default, see ``docs/corrections.md#defaults-the-paper-leaves-out``; the expected position is
``docs/corrections.md#expected-position``, paper eqs. 15-16).

EER (bits), paper eqs. 21-22 in the corrected form of ``docs/corrections.md#future-entropy-indices``
and ``docs/corrections.md#eer-weighting``, with the "horizon-end" reading of "M = 30, 10 steps":

1. draw M hypothesis particles from the belief (systematic resampling) and standard-normal
   motion-noise draws for H steps, the same for every action;
2. propagate the M particles H steps under the held action;
3. hypothesis h: the true state is particle h, the reading is :math:`z_h = m(x_h)` (plus
   :math:`\sigma\eta_h` if ``hypothesis_noise``); its posterior weights are
   :math:`w^{(h)}_i \propto p(z_h\mid x_i)` and its entropy :math:`H^{(h)}_{post}` is the Boers
   estimate over the last propagation step;
4. :math:`\mathrm{EER} = H_{ref} - \tfrac1M\sum_h H^{(h)}_{post}`, where :math:`H_{ref}` is by
   default the Boers estimate of the same M-particle set without a measurement ("predicted"),
   so that EER is an estimate of the mutual information between the reading and the state, in
   :math:`[0, \log_2 M]` up to Monte Carlo error; ``reference="filter"`` uses the filter's
   own current entropy instead.

Options: ``update="sequential"`` applies a hypothetical measurement at every step of the
horizon (each hypothesis' weights accumulate over the horizon); ``weighting="paper"`` weights
the hypotheses by the density :math:`p(z_h \mid x_h)` [1/nT] as printed, instead of 1/M
(an ablation: with noise-free hypotheses every factor is :math:`1/(\sqrt{2\pi}\sigma)`).
Everything is vectorised over actions x hypotheses x particles.

Off the map (``off_map="reject"``): the map's edge carries no information. Per action, the
hypothesis particles that end the horizon off the map (or leave it at any step of the
sequential update) are dropped: the prior, :math:`H_{ref}` and every posterior are
renormalised over the inside set :math:`I` (weights :math:`1/|I|`), and the mean over
hypotheses runs over :math:`I`. So on a flat map EER = 0 exactly, and EER stays in
:math:`[0, \log_2 |I|]` near an edge. An action with :math:`I = \emptyset` is infeasible:
EER 0, cost :math:`+\infty`, never chosen while another is feasible; when none is,
:meth:`EERPlanner.plan` falls back to the action whose expected position is nearest the map
centre and sets :attr:`PlanResult.fallback`.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from magnav._numba import eer as compiled_eer
from magnav._numba.predictive import compute_backend
from magnav.estimation.angles import circular_mean, wrap_angle
from magnav.estimation.entropy import LN2, boers_from_log_predictive, logsumexp
from magnav.estimation.models import LOG_2PI, MeasurementModel, MotionModel, evaluate_clamped
from magnav.estimation.resampling import systematic_indexes
from magnav.params import PAPER_OMEGAS_DEG
from magnav.validate import check_int, check_number

__all__ = ["EERPlanner", "PlanResult", "DISTANCE_UNITS", "PAPER_OMEGAS_DEG", "systematic_indexes"]

DISTANCE_UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}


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
        EER of the chosen action [bits].
    omegas, eers, d, cost : ndarray (n_actions,)
        Every action's angular velocity [rad/s], EER [bits], distance d [distance unit] and
        cost J (``+inf`` for an infeasible action).
    feasible : ndarray (n_actions,) of bool
        Whether some hypothesis of the action stays on the map (an infeasible action has
        EER 0 and is never chosen while a feasible one exists).
    fallback : bool
        No action was feasible: the chosen one is that whose expected position is nearest the
        map centre.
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

    @property
    def table(self) -> pd.DataFrame:
        """One row per action: ``omega`` [rad/s], ``omega_deg``, ``eer`` [bits], ``d``, ``J``,
        ``chosen`` (built on access, so the 10 Hz loop pays nothing for it)."""
        return pd.DataFrame({"omega": self.omegas, "omega_deg": np.rad2deg(self.omegas),
                             "eer": self.eers, "d": self.d, "J": self.cost,
                             "feasible": (np.ones(self.cost.size, dtype=bool)
                                          if self.feasible is None else self.feasible),
                             "chosen": np.arange(self.cost.size) == self.index})


class EERPlanner:
    """Greedy one-step planner over a discrete action set (paper Sec. III-C, D).

    Parameters
    ----------
    field : GridMap
        The magnetic map [nT].
    v : float
        Linear velocity of every action [m/s] (0.2).
    omegas_deg : sequence of float
        Angular velocities [deg/s] ((-25, -15, -5, 5, 15, 25)).
    n_hypotheses : int
        M, hypothesis particles for EER (30).
    horizon : int
        H, steps the action is held (10).
    alpha : float
        Base of the EER term (0.9).
    w_d : float
        Distance weight (1/500 per distance unit).
    distance_unit : {"mm", "cm", "m"}
        Unit of d in J ("mm").
    update : {"horizon_end", "sequential"}
        Where hypothetical measurements are applied.
    weighting : {"corrected", "paper"}
        Average over hypotheses (1/M) or the paper's density weighting.
    reference : {"predicted", "filter"}
        What H_ref is (see the module docstring).
    hypothesis_noise : bool
        Add measurement noise to the hypothesised readings.
    motion, measurement : MotionModel, MeasurementModel
        Models used for the prediction (the paper's defaults).
    backend : {"numpy", "numba", "auto"}
        :meth:`plan` computes EER with numpy, or with the compiled kernel of
        :mod:`magnav._numba.eer` (same draws and result; numpy for the options it lacks);
        "auto" is "numba" on a bilinear map, else "numpy"
        (:func:`magnav._numba.predictive.compute_backend`).
    """

    def __init__(self, field, *, v: float = 0.2,
                 omegas_deg: ArrayLike = PAPER_OMEGAS_DEG, n_hypotheses: int = 30,
                 horizon: int = 10, alpha: float = 0.9, w_d: float = 1.0 / 500.0,
                 distance_unit: str = "mm", update: str = "horizon_end",
                 weighting: str = "corrected", reference: str = "predicted",
                 hypothesis_noise: bool = False, motion: MotionModel | None = None,
                 measurement: MeasurementModel | None = None, backend: str = "numpy") -> None:
        self.backend = compute_backend(backend, field)
        if distance_unit not in DISTANCE_UNITS:
            raise ValueError(f"distance_unit must be one of {sorted(DISTANCE_UNITS)}; "
                             f"got {distance_unit!r}")
        if update not in ("horizon_end", "sequential"):
            raise ValueError(f"update must be 'horizon_end' or 'sequential'; got {update!r}")
        if weighting not in ("corrected", "paper"):
            raise ValueError(f"weighting must be 'corrected' or 'paper'; got {weighting!r}")
        if reference not in ("predicted", "filter"):
            raise ValueError(f"reference must be 'predicted' or 'filter'; got {reference!r}")
        check_int("n_hypotheses", n_hypotheses, minimum=2)
        check_int("horizon", horizon, minimum=1)
        check_number("alpha", alpha, minimum=0.0, exclusive=True, maximum=1.0)
        if alpha == 1:
            raise ValueError(f"alpha must be in (0, 1); got {alpha!r}")
        check_number("v", v, minimum=0.0, exclusive=True)
        check_number("w_d", w_d, minimum=0.0)
        om = np.deg2rad(np.asarray(omegas_deg, dtype=float))
        if om.ndim != 1 or om.size == 0 or not np.all(np.isfinite(om)):
            raise ValueError("omegas_deg must be a non-empty 1-D list of finite numbers")
        self.field = field
        self.v = float(v)
        self.omegas = om
        self.m = int(n_hypotheses)
        self.horizon = int(horizon)
        self.alpha = float(alpha)
        self.w_d = float(w_d)
        self.distance_unit = distance_unit
        self.update = update
        self.weighting = weighting
        self.reference = reference
        self.hypothesis_noise = bool(hypothesis_noise)
        self.motion = MotionModel() if motion is None else motion
        self.measurement = MeasurementModel() if measurement is None else measurement

    # ---------------------------------------------------------------- EER
    def _loglik(self, z: NDArray, values: NDArray, inside: NDArray) -> NDArray:
        """[..., h, i] = log p(z_h | x_i) for readings (..., h) and map values (..., i)."""
        ll = self.measurement.log_likelihood_of_values(z[..., :, None], values[..., None, :])
        if self.measurement.off_map == "reject":
            ll = np.where(inside[..., None, :], ll, -np.inf)
        return ll

    def expected_entropy_reduction(self, particles: ArrayLike, weights: ArrayLike,
                                   rng: np.random.Generator,
                                   filter_entropy: float | None = None,
                                   return_feasible: bool = False
                                   ) -> NDArray | tuple[NDArray, NDArray]:
        """EER [bits] of every action, shape (n_actions,). See the module docstring.

        Parameters
        ----------
        particles : array_like (N, 3)
            Belief particles (x [m], y [m], theta [rad]).
        weights : array_like (N,)
            Normalised weights.
        rng : numpy.random.Generator
            Source of the hypothesis draws and noise (shared by all actions).
        filter_entropy : float, optional
            The filter's current entropy [nats]; required when ``reference="filter"``.
        return_feasible : bool
            Also return ``feasible`` (n_actions,) bool: whether any hypothesis stays on the
            map (see "Off the map" in the module docstring; an infeasible action has EER 0).
        """
        p = np.asarray(particles, dtype=float)
        w = np.asarray(weights, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or w.shape != (p.shape[0],):
            raise ValueError(f"particles must be (N, 3) and weights (N,); got {p.shape}, {w.shape}")
        m, hzn, n_a = self.m, self.horizon, self.omegas.size
        x = p[systematic_indexes(w, m, rng)]
        noise = rng.standard_normal((hzn, m, 3)) * self.motion.std
        eta = rng.standard_normal(m) if self.hypothesis_noise else None

        omega = self.omegas[:, None]  # (A, 1)
        x = np.broadcast_to(x, (n_a, m, 3))
        steps = []  # (values, inside) of the steps 1 .. H-1 of the sequential update
        x_prev = x
        for t in range(hzn):
            x_prev = x
            x = self.motion.mean(x, self.v, omega) + noise[t]
            x[..., 2] = wrap_angle(x[..., 2])
            if self.update == "sequential" and t < hzn - 1:
                steps.append(evaluate_clamped(self.field, x[..., 0], x[..., 1]))
        return self._eer_tail(x, x_prev, steps, eta, filter_entropy, return_feasible)

    def _eer_tail(self, x: NDArray, x_prev: NDArray, steps: list, eta: NDArray | None,
                  filter_entropy: float | None, return_feasible: bool = False
                  ) -> NDArray | tuple[NDArray, NDArray]:
        """EER [bits] (A,) from the horizon-end particles ``x`` and the step before, (A, M, 3);
        ``steps`` holds ``(values, inside)`` of the earlier steps for the sequential update.

        Particles off the map (at the horizon end, or at any step of the sequential update) are
        dropped: the prior, the reference and every posterior are renormalised over the inside
        set I, and the mean over hypotheses runs over I (``off_map="reject"``).
        """
        n_a, m = self.omegas.size, self.m
        values, inside = evaluate_clamped(self.field, x[..., 0], x[..., 1])
        if self.measurement.off_map != "reject":
            inside = np.ones_like(inside)
        for _, ins in steps:
            inside = inside & ins
        feasible = inside.any(axis=-1)  # (A,)
        inside = inside | ~feasible[:, None]  # computed on every particle, reported as EER 0
        n_in = inside.sum(axis=-1)
        log_w0 = np.where(inside, -np.log(n_in)[:, None], -np.inf)  # (A, i) uniform over I
        z = self._hypothesis_readings(values, eta)
        ll = self._loglik(z, values, inside)  # (A, h, i)
        lt = self.motion.log_transition(x, x_prev, self.v, self.omegas)  # (A, i, j)
        # (A, i), prior uniform over I (written so that I = all gives the 1/M arithmetic)
        log_pred = logsumexp(np.where(inside[:, None, :], lt, -np.inf), axis=-1)
        log_pred = log_pred - np.log(n_in)[:, None]
        if self.update == "horizon_end":
            log_w = np.broadcast_to(log_w0[:, None, :], (n_a, m, m))
            log_pred_h = log_pred[:, None, :]
        else:
            log_w = np.broadcast_to(log_w0[:, None, :], (n_a, m, m))
            for vals, _ in steps:
                log_w = log_w + self._loglik(self._hypothesis_readings(vals, eta), vals, inside)
                log_w = log_w - logsumexp(log_w, axis=-1, keepdims=True)
            log_pred_h = logsumexp(lt[:, None, :, :] + log_w[:, :, None, :], axis=-1)
        h_post = boers_from_log_predictive(log_pred_h, log_w, ll)  # (A, h) nats
        h_post = np.where(inside, h_post, 0.0)
        if self.reference == "predicted":
            # no-measurement Boers with w = 1/|I|
            h_ref = -np.sum(np.where(inside, log_pred, 0.0), axis=-1) / n_in
        else:
            if filter_entropy is None or not np.isfinite(filter_entropy):
                raise ValueError("reference='filter' needs the filter's finite entropy")
            h_ref = np.full(n_a, float(filter_entropy))
        if self.weighting == "corrected":
            expected = h_post.sum(axis=-1) / n_in
        else:
            dens = np.exp(np.diagonal(ll, axis1=1, axis2=2))  # p(z_h | x_h) [1/nT]
            expected = np.sum(dens * h_post, axis=-1)
        eer = np.where(feasible, (h_ref - expected) / LN2, 0.0)
        return (eer, feasible) if return_feasible else eer

    def expected_entropy_reduction_fast(self, particles: ArrayLike, weights: ArrayLike,
                                        rng: np.random.Generator,
                                        filter_entropy: float | None = None,
                                        return_feasible: bool = False
                                        ) -> NDArray | tuple[NDArray, NDArray]:
        """Same as :meth:`expected_entropy_reduction` (same random draws, same result to
        about 1e-12) with about 40 numpy calls instead of 200.

        The horizon is propagated in closed form over all steps at once: with the action held,
        the unwrapped heading is :math:`\\theta_t = \\theta_0 + \\sum_{s<t}(\\omega\\Delta t +
        \\epsilon_{\\theta,s})` and the position a cumulative sum of
        :math:`V\\Delta t(\\cos\\theta_t, \\sin\\theta_t) + \\epsilon_t`. With the
        default options (horizon-end update, noise-free hypotheses, every hypothesis
        particle on the map) the likelihood and transition terms are fused: the predicted
        means of the last step are ``x_H - noise_{H-1}``, and the log-likelihood of
        hypothesis h peaks at particle h, so no log-sum-exp needs a maximum. Other options
        take the reference tail (:meth:`_eer_tail`) on the same propagated particles.
        """
        p = np.asarray(particles, dtype=float)
        w = np.asarray(weights, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or w.shape != (p.shape[0],):
            raise ValueError(f"particles must be (N, 3) and weights (N,); got {p.shape}, {w.shape}")
        if self.update != "horizon_end":
            return self.expected_entropy_reduction(p, w, rng, filter_entropy, return_feasible)
        m, hzn, dt = self.m, self.horizon, self.motion.dt
        x0 = p[systematic_indexes(w, m, rng)]
        noise = rng.standard_normal((hzn, m, 3)) * self.motion.std
        eta = rng.standard_normal(m) if self.hypothesis_noise else None
        # unwrapped headings theta_0 .. theta_H, shape (A, H + 1, M)
        inc = (self.omegas * dt)[:, None, None] + noise[None, :, :, 2]
        th = np.empty((self.omegas.size, hzn + 1, m))
        th[:, 0] = x0[:, 2]
        np.cumsum(inc, axis=1, out=th[:, 1:])
        th[:, 1:] += x0[:, 2]
        vdt = self.v * dt
        dx = vdt * np.cos(th[:, :-1]) + noise[None, :, :, 0]
        dy = vdt * np.sin(th[:, :-1]) + noise[None, :, :, 1]
        px = x0[:, 0] + np.cumsum(dx, axis=1)  # positions x_1 .. x_H, (A, H, M)
        py = x0[:, 1] + np.cumsum(dy, axis=1)
        xh, yh = px[:, -1], py[:, -1]
        values, inside = evaluate_clamped(self.field, xh, yh)
        if not (eta is None and inside.all()):
            x = np.stack([xh, yh, wrap_angle(th[:, -1])], axis=-1)
            prev_x = px[:, -2] if hzn > 1 else np.broadcast_to(x0[:, 0], xh.shape)
            prev_y = py[:, -2] if hzn > 1 else np.broadcast_to(x0[:, 1], xh.shape)
            x_prev = np.stack([prev_x, prev_y, wrap_angle(th[:, -2])], axis=-1)
            return self._eer_tail(x, x_prev, [], eta, filter_entropy, return_feasible)
        n_a = self.omegas.size
        std = self.motion.std
        # -d^2/2 between x_H^i and the last-step means mu_j = x_H^j - n_j (noise-scaled), as one
        # batched product of augmented coordinates centred per action (rounding ~1e-16 |y|^2)
        th_h = th[:, -1]
        y = np.empty((n_a, m, 5))
        y[..., 0] = xh / std[0]
        y[..., 1] = yh / std[1]
        y[..., 2] = th_h / std[2]
        b = np.empty((n_a, 5, m))
        b[:, :3] = np.swapaxes(y[..., :3], 1, 2) - (noise[-1] / std).T
        ctr = b[:, :3].mean(axis=-1)  # (A, 3)
        b[:, :3] -= ctr[:, :, None]
        y[..., :3] -= ctr[:, None, :]
        y[..., 3] = -0.5 * np.einsum("aik,aik->ai", y[..., :3], y[..., :3])
        y[..., 4] = 1.0
        b[:, 3] = 1.0
        b[:, 4] = -0.5 * np.einsum("aki,aki->ai", b[:, :3], b[:, :3])
        buf = np.matmul(y, b)  # (A, i, j) = -d_ij^2 / 2
        if np.ptp(th_h, axis=-1).max() + np.abs(noise[-1, :, 2]).max() >= np.pi:
            # headings straddle +-pi within an action: explicit wrapped differences
            dth = th_h[:, :, None] - (th_h[:, None, :] - noise[-1, :, 2])
            dth -= 2.0 * np.pi * np.rint(dth / (2.0 * np.pi))
            dxy = y[..., :2][:, :, None, :] - np.swapaxes(b[:, :2], 1, 2)[:, None, :, :]
            buf = -0.5 * (np.square(dxy).sum(axis=-1) + np.square(dth / std[2]))
        np.maximum(buf, -700.0, out=buf)
        np.exp(buf, out=buf)
        # log_pred (A, i) = log sum_j p(x_i | x_j) / M; the j = i term keeps the sum > 0
        log_pred = np.log(buf.sum(axis=-1)) + (self.motion.log_norm - np.log(m))
        # hypothesis h reads z_h = m(x_h): ll[a, h, i] = c - (a_h - a_i)^2 / 2 with
        # a = (value - mean) / sigma, maximal (= c) at i = h; e = exp(ll - c) by the same
        # product trick, and the sums over i by one product with [1, a, a^2, log_pred]
        av = values / self.measurement.sigma
        av -= av.mean(axis=-1, keepdims=True)
        ya = np.stack([av, -0.5 * av * av, np.ones_like(av)], axis=-1)  # (A, h, 3)
        ba = np.stack([av, np.ones_like(av), -0.5 * av * av], axis=1)  # (A, 3, i)
        np.matmul(ya, ba, out=buf)
        np.minimum(buf, 0.0, out=buf)
        np.maximum(buf, -700.0, out=buf)
        np.exp(buf, out=buf)
        g = np.matmul(buf, np.stack([np.ones_like(av), av, av * av, log_pred], axis=-1))
        s = g[..., 0]  # >= 1
        c = -np.log(self.measurement.sigma) - 0.5 * LOG_2PI
        # h_post = log_ev - sum_i w_post (ll + log_pred), log_ev = c + log s - log M
        wq = -0.5 * (av * av * s - 2.0 * av * g[..., 1] + g[..., 2]) / s
        h_post = np.log(s) - np.log(m) - wq - g[..., 3] / s
        if self.reference == "predicted":
            h_ref = -np.mean(log_pred, axis=-1)
        else:
            if filter_entropy is None or not np.isfinite(filter_entropy):
                raise ValueError("reference='filter' needs the filter's finite entropy")
            h_ref = np.full(self.omegas.size, float(filter_entropy))
        if self.weighting == "corrected":
            expected = h_post.mean(axis=-1)
        else:
            expected = np.exp(c) * h_post.sum(axis=-1)  # p(z_h | x_h) = e^c for every h
        eer = (h_ref - expected) / LN2
        return (eer, np.ones(n_a, dtype=bool)) if return_feasible else eer

    def plan(self, particles: ArrayLike, weights: ArrayLike, goal: ArrayLike, *, w_h: float,
             rng: np.random.Generator, filter_entropy: float | None = None,
             fast: bool = True) -> PlanResult:
        """Choose :math:`\\arg\\min_j J(a_j)`; return it with the per-action numbers.

        ``fast=True`` computes EER with :meth:`expected_entropy_reduction_fast`, ``False``
        with the reference :meth:`expected_entropy_reduction`: the same random draws, EER
        within about 1e-12 and the same choice (tested).
        """
        w_h = check_number("w_h", w_h, minimum=0.0)
        eer_fn = self.expected_entropy_reduction_fast if fast else self.expected_entropy_reduction
        if self.backend == "numba" and compiled_eer.supported(self):  # one compiled call
            eer, feasible, d = compiled_eer.eer_and_distance(self, particles, weights, goal, rng,
                                                             filter_entropy)
            d = d * DISTANCE_UNITS[self.distance_unit]
        else:
            if self.backend == "numba":
                eer, feasible = compiled_eer.expected_entropy_reduction(
                    self, particles, weights, rng, filter_entropy, return_feasible=True)
            else:
                eer, feasible = eer_fn(particles, weights, rng, filter_entropy,
                                       return_feasible=True)
            d = self.expected_distance(particles, weights, goal)
        cost = np.where(feasible, w_h * self.alpha ** eer + self.w_d * d, np.inf)
        fallback = not feasible.any()
        if fallback:  # every action drives every hypothesis off the map: head for the centre
            x0, x1, y0, y1 = self.field.extent
            j = int(np.argmin(self.expected_distance(particles, weights,
                                                     (0.5 * (x0 + x1), 0.5 * (y0 + y1)))))
        else:
            j = int(np.argmin(cost))
        return PlanResult(index=j, v=self.v, omega=float(self.omegas[j]), eer=float(eer[j]),
                          omegas=self.omegas, eers=eer, d=d, cost=cost, feasible=feasible,
                          fallback=fallback)

    def _hypothesis_readings(self, values: NDArray, eta: NDArray | None) -> NDArray:
        return values if eta is None else values + self.measurement.sigma * eta

    # ---------------------------------------------------------------- distance, cost
    def expected_distance(self, particles: ArrayLike, weights: ArrayLike,
                          goal: ArrayLike) -> NDArray:
        """d(a_j) in ``distance_unit`` from the posterior mean and circular-mean heading."""
        p = np.asarray(particles, dtype=float)
        w = np.asarray(weights, dtype=float)
        xy = w @ p[:, :2]
        th = circular_mean(p[:, 2], w)
        step = self.v * self.motion.dt
        hx = xy[0] + step * np.cos(th + self.omegas * self.motion.dt)
        hy = xy[1] + step * np.sin(th + self.omegas * self.motion.dt)
        g = np.asarray(goal, dtype=float)
        return np.hypot(hx - g[0], hy - g[1]) * DISTANCE_UNITS[self.distance_unit]
