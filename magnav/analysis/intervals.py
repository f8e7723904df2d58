"""Bootstrap confidence intervals: the one implementation every table of the suite uses.

A percentile bootstrap (:func:`scipy.stats.bootstrap`, ``method="percentile"``) of a
statistic of one sample, from an explicit seed, so that a table's intervals are the same on
every run. Paired intervals over seeds (the claims of :mod:`magnav.analysis.claims`) resample
whole seeds and are built there on the same scipy routine.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

__all__ = ["bootstrap_ci", "N_RESAMPLES"]

#: Bootstrap resamples of every interval.
N_RESAMPLES = 2000


def bootstrap_ci(x, statistic=np.mean, *, seed: int = 0, n_resamples: int = N_RESAMPLES,
                 confidence: float = 0.95) -> tuple[float, float, float]:
    """``(value, low, high)``: ``statistic`` of the sample ``x`` and its percentile bootstrap
    interval at ``confidence`` (a constant sample gives ``(v, v, v)``).

    Raises
    ------
    ValueError
        Fewer than two values, or a NaN or inf among them (a caller decides what a missing
        value means and says so; nothing is dropped here).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2 or not np.isfinite(x).all():
        raise ValueError(f"need >= 2 finite values for a bootstrap interval; got {x}")
    value = float(statistic(x))
    if np.ptp(x) == 0:
        return value, value, value
    res = stats.bootstrap((x,), statistic, n_resamples=n_resamples, confidence_level=confidence,
                          rng=np.random.default_rng(seed), method="percentile")
    return value, float(res.confidence_interval.low), float(res.confidence_interval.high)
