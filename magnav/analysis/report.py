"""Sentences and tables the notebooks print: labels of weights, how runs ended, outliers.

Formatting only: every number comes from :mod:`magnav.sim.metrics` (run statistics) or
:mod:`magnav.analysis.outliers` (IQR tables); the paper's and the inferred distance weights from
:mod:`magnav.params`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from magnav.params import LAB_GOAL, LAB_PLANNER_DEFAULTS, LAB_START, PAPER_DEFAULTS, PAPER_W_D
from magnav.sim.metrics import final_dist_goal, mean_log_det, position_rmse

__all__ = ["w_d_text", "w_d_source", "w_d_title", "RUN_TABLE_COLUMNS",
           "run_summary", "run_table", "run_table_text", "outlier_text"]


def w_d_source(w_d: float) -> str:
    """Where a distance weight [per mm] comes from: ``"paper"`` (1/500), ``"inferred"`` (the
    lab default of :data:`magnav.params.LAB_PLANNER_DEFAULTS`), ``"custom"``, or ``"unknown"``
    (NaN: not logged)."""
    w_d = float(w_d)
    if not math.isfinite(w_d):
        return "unknown"
    if math.isclose(w_d, PAPER_W_D, rel_tol=1e-9):
        return "paper"
    if math.isclose(w_d, float(LAB_PLANNER_DEFAULTS["w_d"]), rel_tol=1e-9):
        return "inferred"
    return "custom"


def _per_mm(w: float) -> str:
    """``0.1`` -> ``"0.1/mm"``, ``1/500`` -> ``"1/500 per mm"`` (1/n for n > 100)."""
    w = float(w)
    if 0 < w < 0.01 and abs(1 / w - round(1 / w)) < 1e-9 * (1 / w):
        return f"1/{round(1 / w)} per mm"
    return f"{w:g}/mm"


def w_d_text(w_d: float, *, tex: bool = False) -> str:
    """Label of a distance weight for titles and tables, saying where it comes from.

    ``w_d_text(0.1)`` -> ``"w_d = 0.1/mm (inferred; paper 1/500)"`` (the lab default
    :data:`LAB_PLANNER_DEFAULTS`), ``w_d_text(1/500)`` -> ``"w_d = 1/500 per mm (paper)"``, any
    other value -> ``"w_d = <value>/mm (paper 1/500)"``; NaN -> ``"w_d not logged"``.
    ``tex=True`` writes the symbol as ``$w_d$`` (matplotlib).
    """
    sym = "$w_d$" if tex else "w_d"
    source = w_d_source(w_d)
    if source == "unknown":
        return f"{sym} not logged"
    paper = _per_mm(PAPER_W_D).removesuffix(" per mm").removesuffix("/mm")
    if source == "paper":
        return f"{sym} = {_per_mm(w_d)} (paper)"
    if source == "inferred":
        return f"{sym} = {_per_mm(w_d)} (inferred; paper {paper})"
    return f"{sym} = {_per_mm(w_d)} (paper {paper})"


def w_d_title(w_ds: Iterable[float], *, tex: bool = True) -> str:
    """:func:`w_d_text` of several runs' distance weights, each distinct label once."""
    return ", ".join(dict.fromkeys(w_d_text(w, tex=tex) for w in w_ds))


#: Columns of :func:`run_table`.
RUN_TABLE_COLUMNS = ("w_d", "w_d_source", "w_h", "steps", "termination", "reached_goal",
                     "final_dist_goal_m", "rmse_m", "mean_log10_det_cov")


def run_summary(df: pd.DataFrame, *, w_d: float | None = None,
                w_h: float | None = None) -> dict[str, Any]:
    """One row of :func:`run_table` for a closed-loop log.

    ``w_d`` [per mm] and ``w_h`` default to ``df.attrs`` (NaN when missing). ``steps``: the
    recorded steps; ``termination`` (``"goal"``, ``"left_map"``, ``"max_steps"``, or
    ``"unknown"`` for a log without it); ``final_dist_goal_m``: distance [m] of the *true*
    position at the last recorded step to the goal (``attrs["goal"]``, default
    :data:`LAB_GOAL`; a run that left the map has no record of the step that left, so it is the
    last position on the map); ``reached_goal``: ``attrs["reached_goal"]`` when present, else
    that distance < ``goal_tolerance``; ``rmse_m``: RMS position error of the estimate over
    the run [m]; ``mean_log10_det_cov``: time-average of log10 det(position covariance)
    [log10 m^4] (the functions of :mod:`magnav.sim.metrics`; NaN for a run without steps).
    """
    a = df.attrs
    w_d = float(a.get("w_d", float("nan"))) if w_d is None else float(w_d)
    w_h = float(a.get("w_h", float("nan"))) if w_h is None else float(w_h)
    goal = np.asarray(a.get("goal", LAB_GOAL), dtype=float)[:2]
    start = np.asarray(a.get("start", LAB_START), dtype=float)[:2]
    tol = float(a.get("goal_tolerance", PAPER_DEFAULTS["goal_tolerance"]))
    if len(df):
        dist, rmse, log_det = final_dist_goal(df, goal), position_rmse(df), mean_log_det(df)
    else:
        dist = float(np.hypot(*(start - goal)))
        rmse = log_det = float("nan")
    reached = bool(a["reached_goal"]) if "reached_goal" in a else bool(dist < tol)
    return {"w_d": w_d, "w_d_source": w_d_source(w_d), "w_h": w_h, "steps": int(len(df)),
            "termination": str(a.get("termination", "unknown")), "reached_goal": reached,
            "final_dist_goal_m": dist, "rmse_m": rmse, "mean_log10_det_cov": log_det}


def run_table(runs: Mapping[tuple[float, float], pd.DataFrame]) -> pd.DataFrame:
    """Outcome of every run: one :func:`run_summary` row per ``(w_d, w_h)`` key of ``runs``.

    Columns :data:`RUN_TABLE_COLUMNS`, sorted by ``w_d`` (descending: the lab default first)
    and ``w_h``.
    """
    rows = [run_summary(df, w_d=wd, w_h=wh) for (wd, wh), df in runs.items()]
    table = pd.DataFrame(rows, columns=list(RUN_TABLE_COLUMNS))
    return table.sort_values(["w_d", "w_h"], ascending=[False, True],
                             ignore_index=True)


def run_table_text(table: pd.DataFrame) -> str:
    """One sentence per distance weight of a :func:`run_table`: how each run ended.

    E.g. ``"w_d = 0.1/mm (inferred; paper 1/500): w_h = 0 goal after 61 steps (0.14 m from
    the goal), w_h = 0.5 left_map after 22 steps (2.31 m from the goal); ..."``, then, per
    weight, how many of its runs with ``w_h > 0`` reached the goal and how many left the map.
    """
    out = []
    for wd, t in table.groupby("w_d", sort=False, dropna=False):
        parts = [f"w_h = {r.w_h:g} {r.termination} after {r.steps} steps "
                 f"({r.final_dist_goal_m:.2f} m from the goal)" for r in t.itertuples()]
        pos = t[t.w_h > 0]
        tail = ""
        if len(pos):
            tail = (f" Of the {len(pos)} runs with w_h > 0, {int(pos.reached_goal.sum())} "
                    f"reached the goal and {int((pos.termination == 'left_map').sum())} left "
                    "the map.")
        out.append(f"{w_d_text(wd)}: " + "; ".join(parts) + "." + tail)
    return "\n".join(out)


def outlier_text(table: pd.DataFrame) -> str:
    """One sentence per estimator of an :func:`iqr_outlier_table`: outliers and where they sit.

    E.g. ``"corrected estimator: 0 outliers in 4 runs."`` and ``"printed estimator: 36
    outliers in 4 runs (36 above the upper fence): 33 at resampling steps, 11 after one, 3
    elsewhere (a step can be both at and after a resampling)."``, one per line.
    """
    lines = []
    for name, t in table.groupby("estimator", sort=False):
        n = int(t.n_outliers.sum())
        line = f"{name} estimator: {n} outlier{'s' * (n != 1)} in {len(t)} runs"
        if n:
            line += (f" ({int(t.n_outliers_high.sum())} above the upper fence): "
                     f"{int(t.n_outliers_at_resampling.sum())} at resampling steps, "
                     f"{int(t.n_outliers_after_resampling.sum())} after one, "
                     f"{int(t.n_outliers_elsewhere.sum())} elsewhere (a step can be both at "
                     "and after a resampling)")
        lines.append(line + ".")
    return "\n".join(lines) if lines else "no entropy estimator in these logs."
