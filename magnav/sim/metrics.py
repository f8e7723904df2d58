"""Run-level statistics of a closed-loop episode frame (simulated, emulated or a real log).

:func:`summarize_episode` gives one row of a sweep table; :func:`trajectory_metrics` the
statistics that need only the frame's columns and the start and goal (also for logs without
the simulation's attrs, :func:`magnav.analysis.report.run_summary`); :func:`cumulative_path_length`
the distance travelled at every step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

__all__ = ["summarize_episode", "arrival_outcome", "trajectory_metrics", "cumulative_path_length",
           "det_cov_trend", "position_rmse", "mean_log_det", "final_dist_goal",
           "TRAJECTORY_KEYS"]

#: Keys of :func:`trajectory_metrics`.
TRAJECTORY_KEYS = ("time_s", "path_length", "max_dev_right", "max_dev_left", "max_abs_dev",
                   "mean_log_det", "final_det_cov", "rmse", "final_err", "final_dist_goal",
                   "nees_mean")


def cumulative_path_length(df: pd.DataFrame, start: Sequence[float] | None = None
                           ) -> np.ndarray:
    """Distance [m] travelled by the true robot up to each row, from ``start`` (x, y).

    ``start`` defaults to ``df.attrs["start"]``, else the first row (whose length is then 0).
    """
    xy = df[["x", "y"]].to_numpy()
    s = np.asarray(df.attrs.get("start", xy[0]) if start is None else start)[:2]
    steps = np.diff(np.vstack([s, xy]), axis=0)
    return np.cumsum(np.hypot(steps[:, 0], steps[:, 1]))


def det_cov_trend(df: pd.DataFrame, i: int, k: int = 10) -> str:
    """``"grows"`` or ``"shrinks"``: how ``det_cov`` changes over the k rows around row i."""
    before = df.det_cov.iloc[max(0, i - k)]
    after = df.det_cov.iloc[min(len(df) - 1, i + k)]
    return "grows" if after > before else "shrinks"


def position_rmse(df: pd.DataFrame) -> float:
    """RMS position error [m] of the estimate over the rows: sqrt(mean((x - x_est)^2 +
    (y - y_est)^2))."""
    ex, ey = (df.x - df.x_est).to_numpy(), (df.y - df.y_est).to_numpy()
    return float(np.sqrt(np.mean(ex**2 + ey**2)))


def mean_log_det(df: pd.DataFrame) -> float:
    """Time-average of log10 det(position covariance) [log10 m^4] over the rows; ``-inf`` when
    a row's covariance collapsed (det <= 0: every particle on one point)."""
    det = df.det_cov.to_numpy(dtype=float)
    if np.any(det <= 0):
        return float("-inf")
    return float(np.mean(np.log10(det)))


def final_dist_goal(df: pd.DataFrame, goal: Sequence[float]) -> float:
    """True distance [m] of the last row's position to ``goal`` (x, y)."""
    xy = df[["x", "y"]].to_numpy(dtype=float)
    return float(np.hypot(*(xy[-1] - np.asarray(goal, dtype=float)[:2])))


def trajectory_metrics(df: pd.DataFrame, start: Sequence[float], goal: Sequence[float]
                       ) -> dict:
    r"""Statistics of a non-empty frame against the line ``start`` -> ``goal`` (x, y) [m].

    ``path_length`` [m]; ``max_dev_left`` / ``max_dev_right`` / ``max_abs_dev``: largest
    distance [m] of the true path to the left of / to the right of / either side of the line
    start -> goal; ``mean_log_det`` (time-average of log10 det_cov [m^4]); ``final_det_cov``;
    ``rmse`` [m] of the position estimate; ``final_err`` [m]; ``nees_mean`` (mean position
    NEES :math:`e^T \Sigma_{xy}^{-1} e`, 2 for a consistent filter); ``final_dist_goal`` [m],
    the true distance to the goal at the last row; ``time_s`` [s] of the last row.
    """
    s, g = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    u = (g - s) / np.linalg.norm(g - s)
    xy = df[["x", "y"]].to_numpy()
    rel = xy - s
    signed = u[0] * rel[:, 1] - u[1] * rel[:, 0]  # + to the left of start -> goal
    steps = np.diff(np.vstack([s, xy]), axis=0)
    ex, ey = (df.x - df.x_est).to_numpy(), (df.y - df.y_est).to_numpy()
    det = (df.cov_xx * df.cov_yy - df.cov_xy**2).to_numpy()
    num = (df.cov_yy * ex**2 - 2 * df.cov_xy * ex * ey + df.cov_xx * ey**2).to_numpy()
    ok = det > 0  # a collapsed covariance (every particle on one point) has infinite NEES
    nees = np.full(det.shape, np.inf)
    nees[ok] = num[ok] / det[ok]
    return {
        "time_s": float(df.t.iloc[-1]),
        "path_length": float(np.hypot(steps[:, 0], steps[:, 1]).sum()),
        "max_dev_right": float(max(0.0, -signed.min())),
        "max_dev_left": float(max(0.0, signed.max())),
        "max_abs_dev": float(np.abs(signed).max()),
        "mean_log_det": mean_log_det(df),
        "final_det_cov": float(df.det_cov.iloc[-1]),
        "rmse": position_rmse(df),
        "final_err": float(df.err.iloc[-1]),
        "final_dist_goal": final_dist_goal(df, g),
        "nees_mean": float(np.mean(nees)),
    }


def arrival_outcome(termination: str, reached_goal: bool) -> dict:
    """``arrived`` (stopped with ``"goal"`` and the truth within the tolerance),
    ``false_arrival`` (stopped with ``"goal"``, the truth outside), ``not_confident`` (ended
    ``"not_confident"``: at the goal by its estimate, not sure of it), as 0/1."""
    goal = termination == "goal"
    return {"arrived": int(goal and reached_goal), "false_arrival": int(goal and not reached_goal),
            "not_confident": int(termination == "not_confident")}


def summarize_episode(df: pd.DataFrame) -> dict:
    """One row of run-level statistics for a sweep table.

    ``w_h``, ``seed``, ``steps``, ``reached_goal`` (the true final distance to the goal <
    ``goal_tolerance``, whatever the stopping rule, :mod:`magnav.sim.stopping`),
    ``termination``, :func:`arrival_outcome` (``arrived``, ``false_arrival``,
    ``not_confident``), ``arrival_probability`` (the belief's probability of the goal at the
    stop), ``cycle_ms_median``, the keys of :func:`trajectory_metrics` (``time_s`` is the time
    to the stop [s], ``path_length`` [m]), and
    ``n_resampled``, ``n_skipped``, ``planner`` (``"eer"`` when the attrs do not say) and
    ``mse_pcrb_ratio`` (mean squared position error over the mean trace of the bound, the
    frame's ``pcrb_trace``: at least 1 within Monte Carlo error when the true start is drawn
    from the prior; NaN for a frame without that column). A run with no step (the robot left
    the map at once) gives NaN statistics.
    """
    a = df.attrs
    row = {"planner": a.get("planner", "eer"), "w_h": a["w_h"], "seed": a["seed"],
           "steps": len(df),
           "reached_goal": a["reached_goal"], "termination": a["termination"],
           **arrival_outcome(a["termination"], bool(a["reached_goal"])),
           "arrival_probability": a.get("arrival_probability", float("nan")),
           "cycle_ms_median": a["cycle_ms_median"]}
    if len(df) == 0:
        return {**row, **dict.fromkeys(TRAJECTORY_KEYS, float("nan")), "n_resampled": 0,
                "n_skipped": 0, "mse_pcrb_ratio": float("nan")}
    ratio = float("nan")
    if "pcrb_trace" in df:
        ratio = float(np.mean(df.err.to_numpy(dtype=float) ** 2)
                      / np.mean(df.pcrb_trace.to_numpy(dtype=float)))
    return {**row, **trajectory_metrics(df, a["start"], a["goal"]),
            "n_resampled": int(df.resampled.sum()), "n_skipped": int(df.update_skipped.sum()),
            "mse_pcrb_ratio": ratio}
