r"""Uncertainty-aware action selection: expected entropy reduction (EER) against distance.

For each action :math:`a_j = [V, \omega_j]` the planner minimises (paper eq. 13)

.. math:: J(a_j) = w_h\, \alpha^{\mathrm{EER}(a_j)} + w_d\, d(a_j),

with :math:`d(a_j) = \lVert \hat x_{k+1} - x_f \rVert` the distance from the expected position
:math:`\hat x_{k+1} = \bar x + V\Delta t\,[\cos(\bar\theta + \omega_j\Delta t),
\sin(\bar\theta + \omega_j\Delta t)]` (posterior mean position, circular-mean heading; the
:math:`\Delta t` on V is missing in print) to the goal, in ``distance_unit`` (millimetres by
default, see NOTES.md).

EER (bits), corrected form of NOTES.md items 2-3 and the recommended "horizon-end" reading:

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
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from magnav.angles import circular_mean, wrap_angle
from magnav.entropy import LN2, logsumexp
from magnav.models import MeasurementModel, MotionModel, evaluate_clamped

__all__ = ["EERPlanner", "PlanResult", "DISTANCE_UNITS", "systematic_indexes"]

DISTANCE_UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}
PAPER_OMEGAS_DEG = (-25.0, -15.0, -5.0, 5.0, 15.0, 25.0)


def systematic_indexes(weights: ArrayLike, m: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """``m`` systematic-resampling indexes from normalised ``weights`` (one uniform draw)."""
    w = np.asarray(weights, dtype=float)
    cum = np.cumsum(w)
    positions = (rng.random() + np.arange(m)) / m * cum[-1]
    return np.minimum(np.searchsorted(cum, positions, side="right"), w.size - 1)


@dataclass(frozen=True)
class PlanResult:
    """The chosen action and the per-action table that explains it.

    Attributes
    ----------
    index : int
        Index of the chosen action.
    v, omega : float
        Chosen linear [m/s] and angular [rad/s] velocity.
    table : pandas.DataFrame
        One row per action: ``omega`` [rad/s], ``omega_deg``, ``eer`` [bits], ``d`` [distance
        unit], ``J`` and ``chosen``.
    """

    index: int
    v: float
    omega: float
    table: pd.DataFrame = dc_field(repr=False)

    @property
    def eer(self) -> float:
        """EER of the chosen action [bits]."""
        return float(self.table["eer"].iloc[self.index])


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
    """

    def __init__(self, field, *, v: float = 0.2,
                 omegas_deg: ArrayLike = PAPER_OMEGAS_DEG, n_hypotheses: int = 30,
                 horizon: int = 10, alpha: float = 0.9, w_d: float = 1.0 / 500.0,
                 distance_unit: str = "mm", update: str = "horizon_end",
                 weighting: str = "corrected", reference: str = "predicted",
                 hypothesis_noise: bool = False, motion: MotionModel | None = None,
                 measurement: MeasurementModel | None = None) -> None:
        if distance_unit not in DISTANCE_UNITS:
            raise ValueError(f"distance_unit must be one of {sorted(DISTANCE_UNITS)}; "
                             f"got {distance_unit!r}")
        if update not in ("horizon_end", "sequential"):
            raise ValueError(f"update must be 'horizon_end' or 'sequential'; got {update!r}")
        if weighting not in ("corrected", "paper"):
            raise ValueError(f"weighting must be 'corrected' or 'paper'; got {weighting!r}")
        if reference not in ("predicted", "filter"):
            raise ValueError(f"reference must be 'predicted' or 'filter'; got {reference!r}")
        if int(n_hypotheses) != n_hypotheses or n_hypotheses < 2:
            raise ValueError(f"n_hypotheses must be an integer >= 2; got {n_hypotheses}")
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1; got {horizon}")
        if not 0 < alpha < 1:
            raise ValueError(f"alpha must be in (0, 1); got {alpha}")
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
                                   filter_entropy: float | None = None) -> NDArray:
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
        log_w = np.full((n_a, m, m), -np.log(m))  # per hypothesis h (axis 1), particle i
        x_prev = x
        for t in range(hzn):
            x_prev = x
            x = self.motion.mean(x, self.v, omega) + noise[t]
            x[..., 2] = wrap_angle(x[..., 2])
            if self.update == "sequential" and t < hzn - 1:
                values, inside = evaluate_clamped(self.field, x[..., 0], x[..., 1])
                z = self._hypothesis_readings(values, eta)
                log_w = log_w + self._loglik(z, values, inside)
                log_w = log_w - logsumexp(log_w, axis=-1, keepdims=True)
        values, inside = evaluate_clamped(self.field, x[..., 0], x[..., 1])
        z = self._hypothesis_readings(values, eta)
        ll = self._loglik(z, values, inside)  # (A, h, i)
        lt = self.motion.log_transition(x, x_prev, self.v, self.omegas)  # (A, i, j)

        if self.update == "horizon_end":
            # uniform prior weights: sum_j p(x_i | x_j) w_j is shared by every hypothesis
            log_pred = logsumexp(lt, axis=-1) - np.log(m)  # (A, i)
            log_pred_h = log_pred[:, None, :]
        else:
            log_pred_h = logsumexp(lt[:, None, :, :] + log_w[:, :, None, :], axis=-1)
            log_pred = logsumexp(lt, axis=-1) - np.log(m)
        a = ll + log_w
        log_ev = logsumexp(a, axis=-1)  # (A, h)
        w_post = np.exp(a - log_ev[..., None])
        term = np.where(w_post > 0, ll + log_pred_h, 0.0)
        h_post = log_ev - np.sum(w_post * term, axis=-1)  # (A, h) nats
        if self.reference == "predicted":
            h_ref = -np.mean(log_pred, axis=-1)  # no-measurement Boers with w = 1/M
        else:
            if filter_entropy is None or not np.isfinite(filter_entropy):
                raise ValueError("reference='filter' needs the filter's finite entropy")
            h_ref = np.full(n_a, float(filter_entropy))
        if self.weighting == "corrected":
            expected = h_post.mean(axis=-1)
        else:
            dens = np.exp(np.diagonal(ll, axis1=1, axis2=2))  # p(z_h | x_h) [1/nT]
            expected = np.sum(dens * h_post, axis=-1)
        return (h_ref - expected) / LN2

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

    def plan(self, particles: ArrayLike, weights: ArrayLike, goal: ArrayLike, *, w_h: float,
             rng: np.random.Generator, filter_entropy: float | None = None) -> PlanResult:
        """Choose :math:`\\arg\\min_j J(a_j)`; return it with the per-action table."""
        if not np.isfinite(w_h) or w_h < 0:
            raise ValueError(f"w_h must be a non-negative number; got {w_h}")
        eer = self.expected_entropy_reduction(particles, weights, rng, filter_entropy)
        d = self.expected_distance(particles, weights, goal)
        cost = w_h * self.alpha ** eer + self.w_d * d
        j = int(np.argmin(cost))
        table = pd.DataFrame({"omega": self.omegas, "omega_deg": np.rad2deg(self.omegas),
                              "eer": eer, "d": d, "J": cost,
                              "chosen": np.arange(cost.size) == j})
        return PlanResult(index=j, v=self.v, omega=float(self.omegas[j]), table=table)
