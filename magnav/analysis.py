"""Statistics over sweeps of closed-loop runs: the paper's claims with confidence intervals.

Input is the run table of :func:`magnav.simulate.run_sweep` (one row per run, columns from
:func:`magnav.simulate.summarize_episode`). Every interval is a 95 % bootstrap interval
(:func:`scipy.stats.bootstrap`, BCa where possible) over independent runs (seeds), drawn from
an explicit seeded generator.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["bootstrap_ci", "spearman_ci", "claims_table", "metrics_table", "toward_peak_column"]


def bootstrap_ci(x, statistic=np.mean, *, seed: int = 0, n_resamples: int = 2000,
                 confidence: float = 0.95) -> tuple[float, float, float]:
    """``(value, low, high)`` of ``statistic`` over the sample ``x`` with a bootstrap interval."""
    x = np.asarray(x, dtype=float)
    if x.size < 2 or np.isnan(x).any():
        raise ValueError(f"need >= 2 finite values for a bootstrap interval; got {x}")
    value = float(statistic(x))
    if np.ptp(x) == 0:
        return value, value, value
    res = stats.bootstrap((x,), statistic, n_resamples=n_resamples, confidence_level=confidence,
                          rng=np.random.default_rng(seed), method="percentile")
    return value, float(res.confidence_interval.low), float(res.confidence_interval.high)


def spearman_ci(x, y, *, seed: int = 0, n_resamples: int = 2000,
                confidence: float = 0.95) -> tuple[float, float, float]:
    """Spearman's rank correlation of paired samples with a paired bootstrap interval."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)

    def rho(a, b):
        return stats.spearmanr(a, b).statistic

    res = stats.bootstrap((x, y), rho, paired=True, vectorized=False, n_resamples=n_resamples,
                          confidence_level=confidence, rng=np.random.default_rng(seed),
                          method="percentile")
    return float(rho(x, y)), float(res.confidence_interval.low), float(res.confidence_interval.high)


def toward_peak_column(start, goal, peak) -> str:
    """``"max_dev_left"`` or ``"max_dev_right"``: the side of start -> goal the peak is on."""
    s, g, p = (np.asarray(v, dtype=float)[:2] for v in (start, goal, peak))
    u = g - s
    cross = u[0] * (p[1] - s[1]) - u[1] * (p[0] - s[0])
    return "max_dev_left" if cross > 0 else "max_dev_right"


def _row(claim, statistic, value, lo, hi, holds, note=""):
    return {"claim": claim, "statistic": statistic, "value": value, "ci_low": lo, "ci_high": hi,
            "CI": f"[{lo:.4g}, {hi:.4g}]", "holds": bool(holds), "note": note}


def claims_table(runs: pd.DataFrame, *, dev_col: str, straight_tol: float = 0.25,
                 compare=(0.0, 5.0), seed: int = 0) -> pd.DataFrame:
    """Test the paper's simulation claims C1-C4 on a sweep over ``w_h`` and seeds.

    C1: at w_h = 0 the path is nearly straight: mean over seeds of the largest distance from
    the start-goal line [m]; holds when the upper bound < ``straight_tol``.
    C2: the deviation toward the peak (``dev_col``) grows with w_h: Spearman's rho over runs;
    holds when the lower bound > 0.
    C3: the time-averaged log10 det(cov) falls with w_h: Spearman's rho; holds when the upper
    bound < 0.
    C4: the final covariance is larger at w_h = compare[0] than at compare[1]: difference of the
    mean log10 final det(cov) (bootstrap over seeds of both groups); holds when lower > 0.
    """
    out = []
    w0 = runs[runs.w_h == 0.0]
    v, lo, hi = bootstrap_ci(w0["max_abs_dev"], seed=seed)
    out.append(_row("C1: w_h = 0 is nearly straight", "mean max |deviation| from the line at "
                    "w_h=0 [m]", v, lo, hi, hi < straight_tol, f"threshold {straight_tol} m"))
    v, lo, hi = spearman_ci(runs.w_h, runs[dev_col], seed=seed)
    means = runs.groupby("w_h")[dev_col].mean()
    out.append(_row("C2: deviation toward the peak grows with w_h", f"Spearman rho(w_h, "
                    f"{dev_col})", v, lo, hi, lo > 0,
                    "means by w_h: " + ", ".join(f"{k:g}: {m:.3f} m" for k, m in means.items())))
    v, lo, hi = spearman_ci(runs.w_h, runs["mean_log_det"], seed=seed)
    means = runs.groupby("w_h")["mean_log_det"].mean()
    out.append(_row("C3: time-averaged log det cov falls with w_h", "Spearman rho(w_h, "
                    "mean log10 det cov)", v, lo, hi, hi < 0,
                    "means by w_h: " + ", ".join(f"{k:g}: {m:.3f}" for k, m in means.items())))
    a = np.log10(runs[runs.w_h == compare[0]]["final_det_cov"].to_numpy())
    b = np.log10(runs[runs.w_h == compare[1]]["final_det_cov"].to_numpy())
    res = stats.bootstrap((a, b), lambda p, q: np.mean(p) - np.mean(q), n_resamples=2000,
                          rng=np.random.default_rng(seed), method="percentile")
    v = float(a.mean() - b.mean())
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    out.append(_row(f"C4: final covariance larger for w_h = {compare[0]:g} than {compare[1]:g}",
                    "difference of mean log10 final det cov", v, lo, hi, lo > 0,
                    f"factor 10^{v:.3f} = {10**v:.3g}"))
    return pd.DataFrame(out)


def metrics_table(runs: pd.DataFrame, by: str | list[str] = "w_h", *, seed: int = 0
                  ) -> pd.DataFrame:
    """Per-group mean and 95 % CI of RMSE, NEES, time to goal, path length; arrival rate."""
    rows = []
    for key, g in runs.groupby(by):
        row = dict(zip([by] if isinstance(by, str) else by,
                       key if isinstance(key, tuple) else (key,), strict=True))
        row["n_runs"] = len(g)
        row["arrival_rate"] = float(g.reached_goal.mean())
        row["stopped_at_goal_rate"] = float((g.termination == "goal").mean())
        for col in ("rmse", "nees_mean", "time_s", "path_length", "mean_log_det",
                    "final_err"):
            v, lo, hi = bootstrap_ci(g[col], seed=seed) if len(g) > 1 else (g[col].iloc[0],) * 3
            row[col] = v
            row[f"{col}_ci"] = f"[{lo:.4g}, {hi:.4g}]"
        rows.append(row)
    return pd.DataFrame(rows)
