"""Ablations of the paper's choices: each variant swept over seeds at one entropy weight.

Each variant of :data:`ABLATIONS` changes one corrected or inferred choice back (see
``docs/corrections.md``): the paper-literal EER weighting, the distance term in metres, a
hypothetical measurement at every step of the horizon. :func:`ablation_table` runs each with
:func:`magnav.sim.sweep.run_sweep` and summarises it with
:func:`magnav.analysis.claims.metrics_table`
(``results/tables/sim_ablations.csv``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pandas as pd

from magnav.analysis.claims import metrics_table
from magnav.sim.sweep import run_sweep

__all__ = ["ABLATIONS", "ABLATION_METRICS", "ablation_table"]

#: Variant name -> the run_episode keywords it changes.
ABLATIONS: dict[str, dict[str, Any]] = {
    "baseline (corrected EER, mm, horizon-end)": {},
    "paper-literal EER weighting": {"eer_weighting": "paper"},
    "distance in metres": {"distance_unit": "m"},
    "sequential hypothetical updates": {"eer_update": "sequential"},
}
#: Columns of :func:`magnav.analysis.claims.metrics_table` reported per variant.
ABLATION_METRICS = ("arrival_rate", "time_s", "path_length", "mean_log_det", "rmse",
                    "nees_mean")


def ablation_table(field, *, w_h: float, seeds: int, dev_col: str,
                   variants: Mapping[str, Mapping[str, Any]] = ABLATIONS, n_jobs: int = 2,
                   **common) -> pd.DataFrame:
    """One row per variant: its keywords, the deviation toward the map feature, the metrics.

    Parameters
    ----------
    field : GridMap
        Map of every run.
    w_h : float
        Entropy weight of every run.
    seeds : int
        Seeds 0 .. seeds-1 per variant (the same seeds for every variant).
    dev_col : str
        ``"max_dev_left"`` or ``"max_dev_right"``: the side of the start-goal line the map
        feature is on (:func:`magnav.analysis.claims.toward_peak_column`) [m].
    variants : mapping
        Name -> run_episode keywords (default :data:`ABLATIONS`).
    n_jobs : int
        Parallel runs.
    **common
        Fixed run_episode keywords (start, goal, max_steps, n_particles, ...).

    Returns
    -------
    pandas.DataFrame
        ``variant``, the variant's keywords, ``w_h``, ``n_runs``, ``dev_toward_peak_mean``,
        ``dev_toward_peak_max`` [m] and :data:`ABLATION_METRICS`.
    """
    rows = []
    for name, kw in variants.items():
        runs, _ = run_sweep(field, {"w_h": [w_h], "seed": range(seeds)}, n_jobs=n_jobs,
                            name=name[:24], progress=False, **common, **kw)
        m = metrics_table(runs, "w_h").iloc[0].to_dict()
        dev = runs[dev_col]
        rows.append({"variant": name, **kw, "w_h": w_h, "n_runs": len(runs),
                     "dev_toward_peak_mean": dev.mean(), "dev_toward_peak_max": dev.max(),
                     **{k: m[k] for k in ABLATION_METRICS}})
    return pd.DataFrame(rows)
