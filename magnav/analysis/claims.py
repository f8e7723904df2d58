"""Statistics over sweeps of closed-loop runs: the paper's claims with confidence intervals.

Input is the run table of :func:`magnav.sim.episode.run_sweep` (one row per run, columns from
:func:`magnav.sim.episode.summarize_episode`). Runs at different weights share their seeds (the
same sensor and motion noise streams), so every interval here is a 95 % percentile bootstrap
over *seeds*: each resample draws seeds with replacement and keeps all the runs of a drawn
seed together (a paired, cluster bootstrap), from an explicit seeded generator.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from magnav.analysis.intervals import N_RESAMPLES, bootstrap_ci

__all__ = ["seed_matrix", "claims_table", "metrics_table", "toward_peak_column"]

def seed_matrix(runs: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray]:
    """``(weights, values)``: ``values[s, j]`` is ``column`` of seed s at the j-th weight.

    Raises
    ------
    ValueError
        The sweep is not a full grid (a seed lacks a weight or has it twice), or NaN values.
    """
    if runs.duplicated(["seed", "w_h"]).any():
        raise ValueError("more than one run per (seed, w_h): pass one sweep at a time")
    table = runs.pivot(index="seed", columns="w_h", values=column)
    if table.isna().any().any():
        raise ValueError(f"column {column!r}: the sweep is not a full seeds x weights grid, or "
                         "it holds NaN (a run with no step)")
    return table.columns.to_numpy(dtype=float), table.to_numpy(dtype=float)


def _paired_ci(values: np.ndarray, stat, *, seed: int, n_resamples: int = N_RESAMPLES,
               confidence: float = 0.95) -> tuple[float, float, float]:
    """Statistic of a (seeds x weights) matrix and its seed-cluster bootstrap interval."""
    rng = np.random.default_rng(seed)
    n = values.shape[0]
    boot = np.array([stat(values[rng.integers(0, n, n)]) for _ in range(n_resamples)])
    alpha = 100 * (1 - confidence) / 2
    lo, hi = np.percentile(boot, [alpha, 100 - alpha])
    return float(stat(values)), float(lo), float(hi)


def toward_peak_column(start, goal, peak) -> str:
    """``"max_dev_left"`` or ``"max_dev_right"``: the side of start -> goal the peak is on."""
    s, g, p = (np.asarray(v, dtype=float)[:2] for v in (start, goal, peak))
    u = g - s
    cross = u[0] * (p[1] - s[1]) - u[1] * (p[0] - s[0])
    return "max_dev_left" if cross > 0 else "max_dev_right"


def _row(claim, statistic, value, lo, hi, holds, effect, note=""):
    return {"claim": claim, "statistic": statistic, "value": value, "ci_low": lo, "ci_high": hi,
            "CI": f"[{lo:.4g}, {hi:.4g}]", "holds": bool(holds), "effect": effect,
            "note": note}


def claims_table(runs: pd.DataFrame, *, dev_col: str, straight_tol: float = 0.25,
                 compare: tuple[float, float] = (0.0, 5.0), seed: int = 0) -> pd.DataFrame:
    """Test the paper's simulation claims C1-C4 on a full sweep over ``w_h`` x seeds.

    C1: at w_h = 0 the path is nearly straight: mean over seeds of the largest distance of the
    true path from the start-goal line [m]; holds when the upper bound < ``straight_tol``
    (default 0.25 m, i.e. 5 % of the paper's 5 m start-goal distance; our threshold, the paper
    gives none).
    C2: the deviation toward the peak (``dev_col``) grows with w_h: Spearman's rho over all
    runs; holds when the lower bound > 0.
    C3: the time-averaged log10 det(cov) falls with w_h: Spearman's rho; holds when the upper
    bound < 0.
    C4: the final covariance is larger at w_h = compare[0] than at compare[1]: mean over seeds
    of the paired difference of log10 final det(cov); holds when the lower bound > 0.

    "holds" is a statement about the sign of an effect only; the ``effect`` column gives its
    size (deviation in m, covariance ratios), which is what a reader should weigh.
    """
    if not set(compare) <= set(runs.w_h):
        raise ValueError(f"compare={compare} needs both weights in the sweep; it has "
                         f"{sorted(set(runs.w_h))}")
    if 0.0 not in set(runs.w_h):
        raise ValueError("C1 needs runs at w_h = 0")
    out = []
    ws, dev_abs = seed_matrix(runs, "max_abs_dev")
    j0 = int(np.flatnonzero(ws == 0.0)[0])
    v, lo, hi = _paired_ci(dev_abs, lambda m: m[:, j0].mean(), seed=seed)
    out.append(_row("C1: w_h = 0 is nearly straight",
                    "mean max |deviation| from the line at w_h=0 [m]", v, lo, hi,
                    hi < straight_tol, f"{v:.3f} m", f"threshold {straight_tol} m"))

    def rho(m):
        return stats.spearmanr(np.broadcast_to(ws, m.shape).ravel(), m.ravel()).statistic

    for key, col, label, sign in (("C2", dev_col, "deviation toward the peak grows with w_h",
                                   1), ("C3", "mean_log_det",
                                        "time-averaged log det cov falls with w_h", -1)):
        _, m = seed_matrix(runs, col)
        v, lo, hi = _paired_ci(m, rho, seed=seed)
        means = m.mean(axis=0)
        if key == "C2":
            effect = f"{means[-1] - means[0]:+.3f} m from w_h={ws[0]:g} to {ws[-1]:g}"
        else:
            effect = (f"det cov x{10 ** (means[-1] - means[0]):.3g} from w_h={ws[0]:g} to "
                      f"{ws[-1]:g}")
        note = "means by w_h: " + ", ".join(f"{w:g}: {x:.3f}" for w, x in zip(ws, means,
                                                                             strict=True))
        holds = lo > 0 if sign > 0 else hi < 0
        out.append(_row(f"{key}: {label}", f"Spearman rho(w_h, {col})", v, lo, hi, holds,
                        effect, note))
    _, m = seed_matrix(runs, "final_det_cov")
    a = int(np.flatnonzero(ws == compare[0])[0])
    b = int(np.flatnonzero(ws == compare[1])[0])
    logm = np.log10(m)
    v, lo, hi = _paired_ci(logm, lambda x: np.mean(x[:, a] - x[:, b]), seed=seed)
    out.append(_row(f"C4: final covariance larger for w_h = {compare[0]:g} than {compare[1]:g}",
                    "mean paired difference of log10 final det cov", v, lo, hi, lo > 0,
                    f"det cov x{10 ** v:.3g}"))
    return pd.DataFrame(out)


def metrics_table(runs: pd.DataFrame, by: str | list[str] = "w_h", *, seed: int = 0
                  ) -> pd.DataFrame:
    """Per-group mean and 95 % CI of the run statistics the paper does not report.

    ``arrival_rate``: share of runs whose *true* position is within the goal tolerance when
    the run stops (runs stop when the estimate is); ``time_to_goal_s``: mean stop time of the
    runs that arrived (NaN if none); RMSE [m], mean NEES (2 = consistent), final true distance
    to the goal [m], path length [m], time-averaged log10 det cov.
    """
    rows = []
    keys = [by] if isinstance(by, str) else list(by)
    for key, g in runs.groupby(by):
        row = dict(zip(keys, key if isinstance(key, tuple) else (key,), strict=True))
        row["n_runs"] = len(g)
        row["arrival_rate"] = float(g.reached_goal.mean())
        row["stopped_at_goal_rate"] = float((g.termination == "goal").mean())
        arrived = g[g.reached_goal.astype(bool)]
        row["time_to_goal_s"] = float(arrived.time_s.mean()) if len(arrived) else float("nan")
        for col in ("rmse", "nees_mean", "final_dist_goal", "path_length", "mean_log_det",
                    "time_s"):
            if len(g) > 1:
                v, lo, hi = bootstrap_ci(g[col], seed=seed)
            else:
                v = lo = hi = float(g[col].iloc[0])
            row[col] = v
            row[f"{col}_ci"] = f"[{lo:.4g}, {hi:.4g}]"
        rows.append(row)
    return pd.DataFrame(rows)
