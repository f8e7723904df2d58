r"""Robust measurement handling of the particle filter: outlier mixture, evidence gate,
missing readings and Augmented-MCL recovery.

All options are off by default (the paper's plain Gaussian filter); :data:`ROBUST_PRESET` is the
preset :data:`magnav.params.ROBUST_DEFAULTS` (also :data:`magnav.sim.episode.ROBUST_DEFAULTS`).

1. **Outlier mixture** (Nav2 AMCL's ``z_hit`` / ``z_rand``): a reading is the map value plus
   Gaussian noise with probability :math:`1-\varepsilon`, or a "wild" reading spread uniformly
   over a range :math:`R` [nT] with probability :math:`\varepsilon`:

   .. math:: p(z \mid x) = (1-\varepsilon)\,\mathcal N(z; m(x), \sigma^2)
             + \varepsilon / R \quad [1/\mathrm{nT}].

   Off-map particles keep probability 0 (``off_map="reject"``).
2. **Gate** on the predictive evidence of the Gaussian part,
   :math:`\log \sum_i w_{k-1}^i \mathcal N(z_k; m(x_k^i), \sigma^2)` (the log-normaliser the
   update computes): a reading whose evidence is below that of a reading ``gate_sigma``
   standard deviations from every particle, :math:`-\log\sigma - \tfrac12\log 2\pi
   - \tfrac12 g^2`, is rejected (prediction-only step, status ``"gated"``).
3. **Missing reading** (NaN, e.g. a dropout): ``on_missing="predict"`` takes a prediction-only
   step (status ``"no_reading"``) instead of raising.
4. **Recovery** (Augmented MCL, Thrun, Burgard & Fox, *Probabilistic Robotics*, 2005, Table 8.3):
   short- and long-term averages of the evidence :math:`w_{avg} = \sum_i w_{k-1}^i p(z_k\mid
   x_k^i)`, :math:`w_{slow} \mathrel{+}= \alpha_{slow}(w_{avg} - w_{slow})`,
   :math:`w_{fast} \mathrel{+}= \alpha_{fast}(w_{avg} - w_{fast})`; when
   :math:`p = 1 - w_{fast}/w_{slow}` exceeds ``recovery_min``, the filter resamples and
   replaces each particle with probability :math:`p` by a draw from
   :math:`\mathcal N(\hat x, \mathrm{diag}(s^2))` around its estimate (a local injection:
   Thrun's uniform draw over the map is hopeless on a 7 km survey), status ``"recovering"``.
   A degenerate update (every particle impossible, e.g. all off the map) redraws every particle
   around the estimate clamped onto the map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from magnav.estimation.angles import wrap_angle
from magnav.estimation.models import LOG_2PI

__all__ = ["RobustOptions", "EvidenceTracker", "mixture_log_likelihood", "gate_threshold",
           "recovery_draws", "inlier_probability",
           "STATUSES", "ROBUST_KEYS", "robust_options"]

#: Values of the per-step ``filter_status`` column.
STATUSES = ("ok", "gated", "no_reading", "recovering", "degenerate")

@dataclass(frozen=True)
class RobustOptions:
    """The filter's robust options (all off by default: the paper's Gaussian filter).

    Parameters
    ----------
    outlier_prob : float
        :math:`\\varepsilon` in [0, 1), weight of the uniform wild-reading term (0: off).
    outlier_range : float
        :math:`R` [nT], the range over which a wild reading is spread.
    gate_sigma : float or None
        Gate [sigma] on the Gaussian predictive evidence (None: no gate).
    on_missing : {"raise", "predict"}
        What a NaN reading does.
    recovery_alphas : (float, float) or None
        :math:`(\\alpha_{slow}, \\alpha_{fast})`, 0 < slow < fast <= 1 (None: no recovery).
    recovery_min : float
        Inject only when :math:`p = 1 - w_{fast}/w_{slow}` exceeds this, in [0, 1).
    recovery_std : (float, float, float)
        Spread of the injected particles around the estimate [m, m, rad].
    """

    outlier_prob: float = 0.0
    outlier_range: float = 1.0e5
    gate_sigma: float | None = None
    on_missing: str = "raise"
    recovery_alphas: tuple[float, float] | None = None
    recovery_min: float = 0.5
    recovery_std: tuple[float, float, float] = (0.5, 0.5, math.radians(10.0))

    def __post_init__(self) -> None:
        if not 0.0 <= self.outlier_prob < 1.0:
            raise ValueError(f"outlier_prob must be in [0, 1); got {self.outlier_prob!r}")
        if not (math.isfinite(self.outlier_range) and self.outlier_range > 0):
            raise ValueError(f"outlier_range must be a positive number of nT; got "
                             f"{self.outlier_range!r}")
        if self.gate_sigma is not None and not (math.isfinite(self.gate_sigma)
                                                and self.gate_sigma > 0):
            raise ValueError(f"gate_sigma must be a positive number or None; got "
                             f"{self.gate_sigma!r}")
        if self.on_missing not in ("raise", "predict"):
            raise ValueError(f"on_missing must be 'raise' or 'predict'; got {self.on_missing!r}")
        if self.recovery_alphas is not None:
            a = tuple(self.recovery_alphas)
            if len(a) != 2 or not 0.0 < a[0] < a[1] <= 1.0:
                raise ValueError("recovery_alphas must be (alpha_slow, alpha_fast) with "
                                 f"0 < alpha_slow < alpha_fast <= 1; got {self.recovery_alphas!r}")
        if not 0.0 <= self.recovery_min < 1.0:
            raise ValueError(f"recovery_min must be in [0, 1); got {self.recovery_min!r}")
        s = np.asarray(self.recovery_std, dtype=float)
        if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s < 0):
            raise ValueError("recovery_std must be three non-negative numbers [m, m, rad]; got "
                             f"{self.recovery_std!r}")

    @property
    def active(self) -> bool:
        """Whether any option differs from the paper's filter."""
        return (self.outlier_prob > 0 or self.gate_sigma is not None
                or self.on_missing != "raise" or self.recovery_alphas is not None)


def mixture_log_likelihood(ll_gauss: NDArray, outlier_prob: float,
                           outlier_range: float) -> NDArray:
    """:math:`\\log((1-\\varepsilon)e^{\\ell} + \\varepsilon/R)` [log 1/nT]; ``-inf`` stays
    ``-inf`` (a particle off the map)."""
    if outlier_prob == 0.0:
        return ll_gauss
    off = np.isneginf(ll_gauss)
    out = np.logaddexp(math.log1p(-outlier_prob) + np.where(off, 0.0, ll_gauss),
                       math.log(outlier_prob / outlier_range))
    out[off] = -np.inf
    return out


def gate_threshold(sigma: float, gate_sigma: float) -> float:
    """Log-evidence [log 1/nT] of a reading ``gate_sigma`` standard deviations from every
    particle: :math:`-\\log\\sigma - \\tfrac12\\log 2\\pi - \\tfrac12 g^2`."""
    return -math.log(sigma) - 0.5 * LOG_2PI - 0.5 * gate_sigma * gate_sigma


#: The run_episode keywords that configure :class:`RobustOptions`.
ROBUST_KEYS = ("outlier_prob", "outlier_range", "gate_sigma", "on_missing", "recovery_alphas",
               "recovery_min", "recovery_std")


def robust_options(cfg) -> RobustOptions:
    """:class:`RobustOptions` from a parameter mapping holding :data:`ROBUST_KEYS`."""
    kw = {k: cfg[k] for k in ROBUST_KEYS}
    if kw["recovery_alphas"] is not None:
        kw["recovery_alphas"] = tuple(kw["recovery_alphas"])
    kw["recovery_std"] = tuple(kw["recovery_std"])
    return RobustOptions(**kw)


class EvidenceTracker:
    """Augmented-MCL averages :math:`w_{slow}, w_{fast}` of the evidence [1/nT].

    Parameters
    ----------
    alpha_slow, alpha_fast : float
        Smoothing factors, 0 < alpha_slow < alpha_fast <= 1.
    """

    def __init__(self, alpha_slow: float, alpha_fast: float) -> None:
        self.alpha_slow = float(alpha_slow)
        self.alpha_fast = float(alpha_fast)
        self.w_slow: float | None = None
        self.w_fast: float | None = None

    def add(self, log_evidence: float) -> float:
        """Fold in one log-evidence [log 1/nT] (``-inf`` allowed); return the injection
        probability :math:`\\max(0, 1 - w_{fast}/w_{slow})`."""
        w = math.exp(log_evidence) if log_evidence > -700.0 else 0.0
        if self.w_slow is None:
            self.w_slow = self.w_fast = w
        else:
            self.w_slow += self.alpha_slow * (w - self.w_slow)
            self.w_fast += self.alpha_fast * (w - self.w_fast)
        if self.w_slow <= 0.0:
            return 0.0
        return max(0.0, 1.0 - self.w_fast / self.w_slow)


def recovery_draws(mean: NDArray, extent, std, p: float, n: int, rng: np.random.Generator
                   ) -> tuple[NDArray, NDArray]:
    r"""Augmented-MCL's injection: ``(mask, new)``, each of ``n`` particles replaced with
    probability ``p`` (``rng.random(n)``) by a draw ``new`` from :math:`\mathcal N(\hat x,
    \mathrm{diag}(s^2))` (``std`` = s; heading wrapped), the estimate ``mean`` clamped onto the
    map's ``extent`` so that a filter whose particles all left the map recovers."""
    x0, x1, y0, y1 = extent
    mean = np.array(mean, dtype=float)
    mean[0], mean[1] = min(max(mean[0], x0), x1), min(max(mean[1], y0), y1)
    mask = rng.random(n) < p
    new = mean + np.asarray(std, dtype=float) * rng.standard_normal((int(mask.sum()), 3))
    new[:, 2] = wrap_angle(new[:, 2])
    return mask, new


def inlier_probability(log_good: NDArray, log_mixed: NDArray, outlier_prob: float) -> NDArray:
    r"""Posterior probability that the reading is not an outlier, per particle:
    :math:`(1 - \epsilon)\,p(z \mid x_i) / p_{mix}(z \mid x_i)` from the Gaussian and the
    mixture log-likelihoods (0 where the Gaussian one is -inf, off the map)."""
    good = np.asarray(log_good, dtype=float)
    out = np.zeros(good.shape)
    ok = np.isfinite(good)
    out[ok] = np.exp(math.log1p(-outlier_prob) + good[ok] - np.asarray(log_mixed)[ok])
    return out
