r"""Bootstrap particle filter for localisation on a scalar magnetic map.

One cycle of :class:`ParticleFilter`:

1. :meth:`~ParticleFilter.predict` propagates every particle through the unicycle model with
   noise, :math:`x_k^i \sim p(x_k \mid x_{k-1}^i, u_k)`, and keeps the propagated-from set
   :math:`\{x_{k-1}^j, w_{k-1}^j\}` for the entropy;
2. :meth:`~ParticleFilter.update` adds the log-likelihood to the log-weights,
   :math:`\log w_k^i = \log w_{k-1}^i + \log p(z_k \mid x_k^i) - \log\sum_j(\cdot)` (log-sum-exp),
   and computes the Boers entropy of the belief *before* any resampling;
3. :meth:`~ParticleFilter.resample_if_needed` resamples (systematic by default, the scheme
   of :mod:`magnav.estimation.resampling`, tested equal to filterpy's ``systematic_resample``,
   driven by the filter's own :class:`numpy.random.Generator`) when
   :math:`\mathrm{ESS} = 1/\sum_i w_i^2 < \text{threshold}\cdot N`.

Estimates (:meth:`~ParticleFilter.estimate`): :mod:`magnav.estimation.estimate`.

Off by default (the paper's filter): a reading bias marginalised in each particle (``bias``,
:mod:`magnav.estimation.bias`; belief and entropy are the pose's, the bias integrated out) and
KLD-sampling (``kld``, :mod:`magnav.estimation.kld`; the count :attr:`n` varies).

Every computation of the cycle (propagation, likelihood, predictive sums, entropies, estimate,
ESS) goes through the backend chosen once (:func:`magnav.estimation.backend.get_backend`):
the filter itself has no numpy/numba branch.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.angles import wrap_angle
from magnav.estimation.backend import check_entropy_method, get_backend
from magnav.estimation.bias import FOGMBias, bias_moments
from magnav.estimation.entropy import logsumexp
from magnav.estimation.estimate import Estimate
from magnav.estimation.kld import KLDOptions, kld_count, kld_resample
from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.estimation.resampling import METHODS, resample, roughen
from magnav.estimation.robust import (
    EvidenceTracker,
    RobustOptions,
    gate_threshold,
    inlier_probability,
    mixture_log_likelihood,
    recovery_draws,
)
from magnav.validate import check_int, check_number

__all__ = ["ParticleFilter", "FilterDegeneracyError"]


class FilterDegeneracyError(RuntimeError):
    """Every particle has zero likelihood for a measurement (the filter has lost the robot)."""


class ParticleFilter:
    r"""Bootstrap particle filter with log-domain weights and Boers entropy.

    Parameters
    ----------
    field : GridMap
        Magnetic map :math:`m(x, y)` [nT].
    n_particles : int
        N, the paper's 250.
    motion : MotionModel, optional
        Unicycle model (dt, noise); the paper's defaults.
    measurement : MeasurementModel, optional
        Gaussian magnetometer model (sigma = 150 nT by default).
    resample_threshold : float
        Resample when ESS < resample_threshold * N (the paper's N/2: 0.5).
    resampling : {"systematic", "stratified", "multinomial", "residual"}
        Scheme; see :mod:`magnav.estimation.resampling`.
    rng : numpy.random.Generator
        Source of every random draw of the filter (propagation noise and resampling).
    compute_entropy : bool
        Compute the Boers entropy at every update (O(N^2)).
    entropy_method : {"exact", "truncated", "auto"}
        How the Boers entropy's predictive sums are computed, the same on every backend
        (:mod:`magnav.estimation.backend`): every pair, those within ``entropy_cutoff``, or
        exact up to :data:`magnav.params.DENSE_MAX_N` particles and truncated above.
    entropy_cutoff : float
        Truncation radius [noise standard deviations] of "truncated" (and "auto" above
        :data:`magnav.params.DENSE_MAX_N` particles).
    on_degenerate : {"raise", "skip"}
        What to do when every particle has zero likelihood: raise
        :class:`FilterDegeneracyError`, or skip the measurement (the weights stay as they were,
        ``last_update_skipped`` is set and the entropy takes the no-measurement form).
    backend : {"numpy", "numba", "auto"}
        The readable reference or the compiled kernels (same draws, same numbers to rounding;
        bilinear maps only); "auto": :func:`magnav.estimation.backend.compute_backend`.
    roughening : float
        K of Gordon et al.'s (1993) roughening after each resampling
        (:func:`magnav.estimation.resampling.roughen`); 0, the paper's filter, switches it off.
    bias : FOGMBias, optional
        The reading bias marginalised in each particle (:mod:`magnav.estimation.bias`;
        :attr:`bias_mean` (N,) [nT], :attr:`bias_var` [nT^2]); None: the paper's filter.
    kld : KLDOptions, optional
        KLD-sampling (:mod:`magnav.estimation.kld`): ``kld.n_max`` particles at the start
        (``n_particles`` ignored), as many as the bound asks at each resampling (:attr:`n`).
    robust : RobustOptions, optional
        Outlier mixture, evidence gate, missing readings and Augmented-MCL recovery
        (:mod:`magnav.estimation.robust`); off by default. :attr:`last_status` is one of
        :data:`magnav.estimation.robust.STATUSES` after every update.
    """

    def __init__(self, field, *, n_particles: int = 250, motion: MotionModel | None = None,
                 measurement: MeasurementModel | None = None, resample_threshold: float = 0.5,
                 resampling: str = "systematic", rng: np.random.Generator,
                 compute_entropy: bool = True, on_degenerate: str = "raise",
                 entropy_method: str = "exact", entropy_cutoff: float = 7.0,
                 backend: str = "numpy", robust: RobustOptions | None = None,
                 roughening: float = 0.0, bias: FOGMBias | None = None,
                 kld: KLDOptions | None = None) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")
        check_int("n_particles", n_particles, minimum=2)
        if resampling not in METHODS:
            raise ValueError(f"unknown resampling {resampling!r}; choose from {sorted(METHODS)}")
        check_number("resample_threshold", resample_threshold, minimum=0.0, maximum=1.0)
        entropy_method = check_entropy_method(entropy_method)
        if on_degenerate not in ("raise", "skip"):
            raise ValueError(f"on_degenerate must be 'raise' or 'skip'; got {on_degenerate!r}")
        self._backend = get_backend(backend, field)
        #: The backend in use, "numpy" or "numba" ("auto" resolved).
        self.backend = self._backend.name
        self.field = field
        for name, val, cls in (("bias", bias, FOGMBias), ("kld", kld, KLDOptions)):
            if val is not None and not isinstance(val, cls):
                raise TypeError(f"{name} must be a {cls.__name__} or None; got {val!r}")
        self.bias, self.kld = bias, kld
        #: The current particle count (changes at each resampling with ``kld``).
        self.n = int(n_particles) if kld is None else kld.n_max
        #: Per-particle bias means [nT] and their shared variance [nT^2] (``bias`` only).
        self.bias_mean: NDArray | None = None
        self.bias_var: float = 0.0
        self.motion = MotionModel() if motion is None else motion
        self.measurement = MeasurementModel() if measurement is None else measurement
        self.resample_threshold = float(resample_threshold)
        self.resampling = resampling
        self.rng = rng
        self.compute_entropy = compute_entropy
        self.on_degenerate = on_degenerate
        self.entropy_method = entropy_method
        self.entropy_cutoff = float(entropy_cutoff)
        self.particles: NDArray | None = None
        self.log_weights: NDArray | None = None
        self._prev: tuple[NDArray, NDArray, float, float] | None = None
        self.entropy: float = float("nan")
        #: The paper's printed (uncorrected) estimate of the same step [nats], for the ablation.
        self.entropy_printed: float = float("nan")
        self.last_update_skipped = False
        self.last_resampled = False
        self.roughening = check_number("roughening", roughening, minimum=0.0)
        self.robust = RobustOptions() if robust is None else robust
        if not isinstance(self.robust, RobustOptions):
            raise TypeError(f"robust must be a RobustOptions; got {robust!r}")
        ra = self.robust.recovery_alphas
        self._tracker = None if ra is None else EvidenceTracker(*ra)
        self._inject_p = 0.0
        #: "ok", "gated", "no_reading", "recovering" or "degenerate" (see magnav.estimation.robust).
        self.last_status = "ok"

    def initialize(self, particles: ArrayLike, weights: ArrayLike | None = None) -> None:
        """Set the particle set directly (shape (N, 3); with ``kld`` any N from ``n_min`` to
        ``n_max``); uniform weights when omitted; the bias (``bias``) at its prior."""
        p = np.array(particles, dtype=float)
        if self.kld is not None and p.ndim == 2 and self.kld.n_min <= len(p) <= self.kld.n_max:
            self.n = len(p)
        if p.shape != (self.n, 3):
            raise ValueError(f"particles must have shape ({self.n}, 3); got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("particles contain NaN or inf")
        p[:, 2] = wrap_angle(p[:, 2])
        if weights is None:
            lw = np.full(self.n, -np.log(self.n))
        else:
            w = np.asarray(weights, dtype=float)
            if w.shape != (self.n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
                raise ValueError(f"weights must be {self.n} finite non-negative numbers with a "
                                 "positive sum")
            with np.errstate(divide="ignore"):
                lw = np.log(w / w.sum())
        self.particles, self.log_weights = p, lw
        if self.bias is not None:
            self.bias_mean, self.bias_var = self.bias.prior(self.n)
        self._prev = None
        self.entropy = float("nan")

    def initialize_gaussian(self, mean: ArrayLike, std: ArrayLike) -> None:
        """Draw N particles (``kld``: as many as its bound asks) from N(mean, diag(std^2)),
        ``mean`` = (x [m], y [m], theta [rad]), ``std`` in the same units."""
        mean = np.asarray(mean, dtype=float)
        std = np.asarray(std, dtype=float)
        if mean.shape != (3,) or std.shape != (3,):
            raise ValueError(f"mean and std must have shape (3,); got {mean.shape}, {std.shape}")
        if np.any(std < 0) or not np.all(np.isfinite(np.r_[mean, std])):
            raise ValueError("mean and std must be finite, std non-negative")
        n = self.n if self.kld is None else self.kld.n_max
        draws = mean + std * self.rng.standard_normal((n, 3))
        self.initialize(draws if self.kld is None else draws[:kld_count(draws, self.kld)])

    def _require(self) -> None:
        if self.particles is None:
            raise RuntimeError("the filter has no particles: call initialize() or "
                               "initialize_gaussian() first")

    @property
    def weights(self) -> NDArray:
        """Normalised weights (N,)."""
        self._require()
        return np.exp(self.log_weights)

    def ess(self) -> float:
        """Effective sample size :math:`1/\\sum_i w_i^2`."""
        self._require()
        return self._backend.ess(self.log_weights)

    def predict(self, v: float, omega: float) -> None:
        """Propagate the particles with control (v [m/s], omega [rad/s]) and motion noise."""
        self._require()
        self._prev = (self.particles, self.log_weights, float(v), float(omega))
        self.particles = self._backend.propagate(self.particles, v, omega, self.motion, self.rng)
        if self.bias is not None:
            self.bias_mean, self.bias_var = self.bias.predict(self.bias_mean, self.bias_var)
        self.last_resampled = False
        self.entropy = float("nan")  # set by update(), or by no_measurement_entropy()

    def no_measurement_entropy(self) -> float:
        """Boers entropy [nats] of the predicted belief (no-measurement form); also stored."""
        self._require()
        self.entropy = self._entropy(None)
        return self.entropy

    def _entropy(self, log_likelihood: NDArray | None) -> float:
        """Boers entropy [nats] of the current set; also sets :attr:`entropy_printed`."""
        if self._prev is None:
            self.entropy_printed = float("nan")
            return float("nan")
        x_old, lw_old, v, omega = self._prev
        log_pred = self._backend.log_predictive(self.particles, x_old, lw_old, motion=self.motion,
                                                v=v, omega=omega, method=self.entropy_method,
                                                cutoff_sigma=self.entropy_cutoff)
        h, self.entropy_printed = self._backend.entropies(log_pred, lw_old, log_likelihood)
        return h

    def update(self, z: float) -> float:
        """Weight the particles by the reading ``z`` [nT]; return the Boers entropy [nats].

        The entropy is the posterior's before any resampling (NaN before the first
        :meth:`predict` or without ``compute_entropy``). A NaN reading with
        ``robust.on_missing="predict"``, a gated reading or a degenerate update
        (``on_degenerate="skip"``) is a prediction-only step (:attr:`last_status`).

        Raises
        ------
        ValueError
            ``z`` is NaN (without ``on_missing="predict"``) or infinite.
        FilterDegeneracyError
            Every particle has zero likelihood and ``on_degenerate="raise"``.
        """
        self._require()
        rob = self.robust
        self.last_status = "ok"
        self._inject_p = 0.0
        if rob.on_missing == "predict" and (z is None or math.isnan(float(z))):
            return self._skip("no_reading")
        args = (self.particles, self.log_weights, z, self.field, self.measurement)
        if self.bias is None:
            (ll, a, total), innov = self._backend.weigh(*args), None
        else:  # the bias-marginal likelihood, sigma^2 + P^- (magnav.estimation.bias)
            s = math.sqrt(self.measurement.sigma ** 2 + self.bias_var)
            ll, a, total, innov = self._backend.weigh_offset(*args, self.bias_mean, s)
        responsibility = 1.0
        self.last_update_skipped = False
        if rob.active and np.isfinite(total):
            if self._tracker is not None:
                p = self._tracker.add(float(total))
                self._inject_p = p if p > rob.recovery_min else 0.0
            if rob.gate_sigma is not None and total < gate_threshold(self.measurement.sigma,
                                                                     rob.gate_sigma):
                return self._skip("gated")
            if rob.outlier_prob > 0:
                good, ll = ll, mixture_log_likelihood(ll, rob.outlier_prob, rob.outlier_range)
                if innov is not None:  # P(not an outlier | z, x_i) scales the bias update
                    responsibility = inlier_probability(good, ll, rob.outlier_prob)
                a = self.log_weights + ll
                total = logsumexp(a)
        if not np.isfinite(total):
            if self.on_degenerate == "raise":
                best = np.nanmax(ll) if np.isfinite(ll).any() else -np.inf
                raise FilterDegeneracyError(
                    f"every particle has zero likelihood for z = {z:.1f} nT (best log-likelihood "
                    f"{best}); the particles have left the map or the reading is far from every "
                    "predicted value. Re-initialise the filter or use on_degenerate='skip'.")
            if self._tracker is not None:  # every particle impossible: redraw them all
                self._tracker.add(-np.inf)
                self._inject_p = 1.0
            return self._skip("degenerate")
        self.log_weights = a - total
        if innov is not None:
            self.bias_mean, self.bias_var = self.bias.update(
                self.bias_mean, self.bias_var, innov, self.measurement.sigma, responsibility)
        if self.compute_entropy:
            self.entropy = self._entropy(ll)
        return self.entropy

    def _skip(self, status: str) -> float:
        """A prediction-only step: weights unchanged, no-measurement entropy, ``status``."""
        self.last_update_skipped = True
        self.last_status = status
        if self.compute_entropy:
            self.entropy = self._entropy(None)
        return self.entropy

    def resample(self) -> None:
        """Resample now (indexes from :func:`magnav.estimation.resampling.resample`, or with
        ``kld`` from :func:`magnav.estimation.kld.kld_resample`), weights to 1/N."""
        self._require()
        if self.kld is None:
            idx = resample(self.weights, self.rng, self.resampling)
        else:
            idx = kld_resample(self.weights, self.particles, self.rng, self.kld)
            self.n = int(idx.size)
        self.particles = self.particles[idx]
        if self.bias is not None:
            self.bias_mean = self.bias_mean[idx]
        self.log_weights = np.full(self.n, -np.log(self.n))
        self.last_resampled = True
        if self.roughening > 0:
            self.particles = roughen(self.particles, self.roughening, self.rng)

    def inject(self, p: float) -> int:
        r"""Resample, then replace each particle with probability ``p`` by a draw from
        :math:`\mathcal N(\hat x, \mathrm{diag}(s^2))` around the estimate (``s`` =
        ``robust.recovery_std``; the estimate clamped onto the map's extent, so that a filter
        whose particles all left the map recovers); return how many were replaced."""
        self._require()
        mean, b_mean = self.estimate().mean, self.bias_estimate()[0]
        self.resample()
        mask, new = recovery_draws(mean, self.field.extent, self.robust.recovery_std, p, self.n,
                                   self.rng)
        k = int(mask.sum())
        self.particles = self.particles.copy()
        self.particles[mask] = new
        if self.bias is not None:  # a drawn particle takes the bias belief's mean
            self.bias_mean = self.bias_mean.copy()
            self.bias_mean[mask] = b_mean
        return k

    def resample_if_needed(self) -> bool:
        """Resample when ESS < threshold * N (with Augmented-MCL injection when the recovery
        rule fires: status ``"recovering"``); return whether it did."""
        if self._inject_p > 0.0:
            self.inject(self._inject_p)
            self._inject_p = 0.0
            if self.last_status != "degenerate":
                self.last_status = "recovering"
            return True
        if self.ess() < self.resample_threshold * self.n:
            self.resample()
            return True
        self.last_resampled = False
        return False

    def reading_noise(self) -> float:
        r"""Standard deviation [nT] of the next reading given the pose, for the planners:
        :math:`\sigma`, with ``bias`` :math:`\sqrt{\sigma^2 + \phi^2 P + q}`."""
        if self.bias is None:
            return self.measurement.sigma
        return math.sqrt(self.measurement.sigma ** 2 + self.bias.predict_var(self.bias_var))

    def bias_estimate(self, weights: NDArray | None = None) -> tuple[float, float]:
        """(mean, standard deviation) [nT] of the bias belief (:func:`magnav.estimation.bias.
        bias_moments`; ``weights``: :attr:`weights` when the caller already has them); (0, 0)
        for the paper's filter, whose reading has no bias."""
        self._require()
        if self.bias is None:
            return 0.0, 0.0
        return bias_moments(self.bias_mean, self.bias_var,
                            self.weights if weights is None else weights)

    def estimate(self) -> Estimate:
        """Weighted mean (circular for theta) and covariance of the current belief."""
        self._require()
        return Estimate(*self._backend.estimate(self.particles, self.log_weights))

    def step(self, v: float, omega: float, z: float | None) -> dict:
        """predict, update (when ``z`` is not None), estimate, resample if needed; a dict of
        ``estimate`` and ``ess`` (before resampling), ``entropy`` [nats] and ``resampled``."""
        self.predict(v, omega)
        if z is not None:
            self.update(z)
        elif self.compute_entropy:
            self.no_measurement_entropy()
        est, ess = self.estimate(), self.ess()
        resampled = self.resample_if_needed()
        return {"estimate": est, "entropy": self.entropy, "ess": ess, "resampled": resampled}
