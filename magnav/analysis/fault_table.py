r"""The fault table: the paper's filter against the robust preset under injected faults.

Every case of :data:`FAULT_CASES` runs a straight (``w_h = 0``) episode with one fault at step
:data:`FAULT_STEP`, for each seed and for each filter (``"paper"``: the defaults;
``"robust"``: :data:`magnav.params.ROBUST_DEFAULTS`; ``"fogm"``: the bias-aware filter,
``bias_model="fogm"``), next to the fault-free run of the same
seed and filter. Per run (:func:`fault_metrics`), with :math:`k_f` the fault step and
:math:`k_e` its last step:

- ``ess_frac``: ESS at :math:`k_f` / N;
- ``err_before``, ``nees_before``: median position error [m] and NEES
  :math:`e^T P^{-1} e` (2-D position) over the 20 steps before :math:`k_f`;
- ``err_after``: error 20 steps after :math:`k_e`, ``err_after_delta`` its difference from the
  fault-free run at the same step [m]; ``nees_after``: median NEES over those 20 steps;
- ``flag_steps``: steps from :math:`k_f` to the first ``filter_status`` other than "ok";
- ``recover_steps``: steps from :math:`k_e` until the error is below twice the fault-free
  run's mean error over :math:`[k_f, k_f + 100]`;
- ``completed``: the true robot ended within the goal tolerance; ``raised``: the run raised
  (the paper's filter on a NaN reading).

:func:`fault_table` aggregates them per case and filter (medians, and the fraction of seeds that
meet each target of GitHub issue 11).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from magnav.params import (
    LAB_GOAL,
    LAB_PLANNER_DEFAULTS,
    LAB_START,
    PAPER_GOAL,
    PAPER_START,
    ROBUST_DEFAULTS,
)
from magnav.sim.episode import run_episode
from magnav.sim.faults import Bias, Dropout, Kidnap, Outlier

__all__ = ["FAULT_STEP", "FAULT_CASES", "FILTERS", "TARGETS", "fault_metrics", "fault_runs",
           "fault_table", "format_table", "target_checks"]

#: Step at which every fault starts.
FAULT_STEP = 100
#: Case name -> (map key, fault list). "paper": the paper's synthetic map; "lab": the UF lab.
FAULT_CASES: dict[str, tuple[str, list]] = {
    "outlier +20000 nT": ("paper", [Outlier(FAULT_STEP, 20_000.0)]),
    "bias +500 nT x 50": ("paper", [Bias(FAULT_STEP, 50, 500.0)]),
    "dropout x 10": ("paper", [Dropout(FAULT_STEP, 10)]),
    "kidnap +1 m (lab)": ("lab", [Kidnap(FAULT_STEP, 0.0, 1.0)]),
}
#: Filter name -> run_episode keywords.
FILTERS: dict[str, dict] = {"paper": {}, "robust": dict(ROBUST_DEFAULTS),
                            "fogm": {"bias_model": "fogm"}}
#: Start, goal and planner keywords of each map key.
SCENES = {"paper": ((*PAPER_START, 0.0), PAPER_GOAL, {}),
          "lab": (LAB_START, LAB_GOAL, dict(LAB_PLANNER_DEFAULTS))}
WINDOW = 20


def _nees(df: pd.DataFrame) -> np.ndarray:
    """Position NEES per row from the 2x2 covariance (inf where it is singular)."""
    ex = (df.x - df.x_est).to_numpy()
    ey = (df.y - df.y_est).to_numpy()
    a, b, d = df.cov_xx.to_numpy(), df.cov_xy.to_numpy(), df.cov_yy.to_numpy()
    det = a * d - b * b
    out = np.full(ex.shape, np.inf)
    ok = det > 0
    out[ok] = (d[ok] * ex[ok] ** 2 - 2 * b[ok] * ex[ok] * ey[ok] + a[ok] * ey[ok] ** 2) / det[ok]
    return out


def _window(values: np.ndarray, lo: int, hi: int) -> float:
    """Median of ``values`` over steps lo .. hi-1 (1-based), NaN when the run ended before."""
    part = values[max(lo - 1, 0):max(hi - 1, 0)]
    return float(np.median(part)) if part.size else float("nan")


def _span(faults: Sequence) -> tuple[int, int]:
    f = faults[0]
    if isinstance(f, (Bias, Dropout)):
        return f.start, f.start + f.steps - 1
    return f.step, f.step


def fault_metrics(df: pd.DataFrame, clean: pd.DataFrame, faults: Sequence,
                  n_particles: int) -> dict:
    """The per-run numbers of the module docstring (``df``: faulty run, ``clean``: fault-free
    run of the same seed and filter)."""
    k_f, k_e = _span(faults)
    err, nees = df.err.to_numpy(), _nees(df)
    n = len(df)
    after = k_e + WINDOW
    ref = float(clean.err.to_numpy()[k_f - 1:k_f + 100].mean())
    flag = np.flatnonzero(df.filter_status.to_numpy()[k_f - 1:] != "ok")
    rec = np.flatnonzero(err[k_e - 1:] < 2.0 * ref)
    return {
        "ess_frac": float(df.ess.iloc[k_f - 1]) / n_particles if n >= k_f else float("nan"),
        "err_before": _window(err, k_f - WINDOW, k_f),
        "nees_before": _window(nees, k_f - WINDOW, k_f),
        "err_after": float(err[after - 1]) if n >= after else float("nan"),
        "err_after_delta": (float(err[after - 1] - clean.err.iloc[after - 1])
                            if n >= after and len(clean) >= after else float("nan")),
        "nees_after": _window(nees, k_e + 1, after + 1) if n >= after else float("nan"),
        "flag_steps": float(flag[0]) if flag.size else float("nan"),
        "recover_steps": float(rec[0]) if rec.size else float("nan"),
        "completed": bool(df.attrs["reached_goal"]),
        "raised": False,
    }


def _task(fields: Mapping, scene: str, filt: str, seed: int, cases: Mapping,
          common: Mapping) -> list[dict]:
    start, goal, planner_kw = SCENES[scene]
    kw = {**planner_kw, **FILTERS[filt], **common}
    field = fields[scene]
    clean = run_episode(field, start=start, goal=goal, w_h=0.0, seed=seed, **kw)
    rows = []
    for name, (sc, faults) in cases.items():
        if sc != scene:
            continue
        row = {"fault": name, "map": scene, "filter": filt, "seed": seed}
        try:
            df = run_episode(field, start=start, goal=goal, w_h=0.0, seed=seed, faults=faults,
                             **kw)
        except ValueError as exc:  # the paper's filter refuses a NaN reading
            row.update({"completed": False, "raised": True, "error": str(exc)[:80]})
        else:
            row.update(fault_metrics(df, clean, faults, kw.get("n_particles", 250)))
        row["clean_completed"] = bool(clean.attrs["reached_goal"])
        rows.append(row)
    return rows


def fault_runs(fields: Mapping, *, seeds: int = 50, cases: Mapping = FAULT_CASES,
               n_jobs: int = 2, **common) -> pd.DataFrame:
    """One row per (case, filter, seed); ``fields`` maps ``"paper"`` and ``"lab"`` to maps.

    ``common``: run_episode keywords for every run (e.g. ``backend="numba"``).
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds must be a positive integer; got {seeds!r}")
    scenes = sorted({sc for sc, _ in cases.values()})
    tasks = [(sc, f, s) for sc in scenes for f in FILTERS for s in range(seeds)]
    out = Parallel(n_jobs=n_jobs)(delayed(_task)(fields, sc, f, s, cases, common)
                                  for sc, f, s in tasks)
    rows = [r for part in out for r in part]
    order = {name: i for i, name in enumerate(cases)}
    filters = {name: i for i, name in enumerate(FILTERS)}
    keys = {"fault": order, "filter": filters}
    df = pd.DataFrame(rows)
    return df.sort_values(["fault", "filter", "seed"], key=lambda c: c.map(keys[c.name])
                          if c.name in keys else c, kind="stable").reset_index(drop=True)


def _frac(mask: pd.Series) -> float:
    return float(mask.mean()) if len(mask) else float("nan")


def fault_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (fault, filter): medians of the per-run numbers and the target fractions.

    ``ess_ok``: ESS at the fault >= 10 % of N; ``after_ok``: error 20 steps after the fault
    within 0.1 m of the fault-free run; ``flag20``: status left "ok" within 20 steps;
    ``rec100``: error back under twice its fault-free value within 100 steps.
    """
    rows = []
    for (fault, filt), g in runs.groupby(["fault", "filter"], sort=False):
        ran = g[~g.raised]

        def med(col, ran=ran):
            v = ran[col].dropna() if col in ran else pd.Series(dtype=float)
            return float(v.median()) if len(v) else float("nan")

        rows.append({
            "fault": fault, "map": g["map"].iloc[0], "filter": filt, "seeds": len(g),
            "raised": _frac(g.raised), "completion": _frac(g.completed),
            "ess_frac_median": med("ess_frac"),
            "ess_ok": _frac(ran.get("ess_frac", pd.Series(dtype=float)) >= 0.1),
            "err_before": med("err_before"), "err_after": med("err_after"),
            "after_ok": _frac(ran.get("err_after_delta", pd.Series(dtype=float)).abs() < 0.1),
            "nees_before": med("nees_before"), "nees_after": med("nees_after"),
            "flag20": _frac(ran.get("flag_steps", pd.Series(dtype=float)) < 20),
            "recover_steps": med("recover_steps"),
            "rec100": _frac(ran.get("recover_steps", pd.Series(dtype=float)) <= 100),
        })
    return pd.DataFrame(rows)


def format_table(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with the fractions and medians rounded for the CSV (NaN as "")."""
    out = table.copy()
    for c in out.columns:
        if out[c].dtype.kind == "f":
            out[c] = out[c].map(lambda v: "" if math.isnan(v) else f"{v:.3g}")
    return out


#: The targets of GitHub issue 11: (description, fault, filter, column, required fraction).
TARGETS = (
    ("one +20,000 nT reading leaves ESS >= 10 % of N", "outlier +20000 nT", "robust", "ess_ok",
     1.0),
    ("... and the error 20 steps later within 0.1 m of the fault-free run", "outlier +20000 nT",
     "robust", "after_ok", 1.0),
    ("a 10-step dropout rides through (the run does not raise)", "dropout x 10", "robust",
     "ran", 1.0),
    ("... and reaches the goal whenever its fault-free twin does", "dropout x 10", "robust",
     "completion_vs_clean", 1.0),
    ("... with those steps flagged", "dropout x 10", "robust", "flag20", 1.0),
    ("after a 1 m kidnap (lab) the status leaves 'ok' within 20 steps", "kidnap +1 m (lab)",
     "robust", "flag20", 0.9),
    ("... and the error is back under 2x its fault-free value within 100 steps",
     "kidnap +1 m (lab)", "robust", "rec100", 0.9),
)


def target_checks(table: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """One row per target of :data:`TARGETS`: the fraction of seeds that meet it, the required
    fraction, whether it is met and by how much it misses. ``completion_vs_clean`` compares the
    dropout's completion rate with the fault-free robust runs' (seeds that complete without the
    fault must complete with it)."""
    rows = []
    for text, fault, filt, col, need in TARGETS:
        row = table[(table.fault == fault) & (table["filter"] == filt)]
        if col == "completion_vs_clean":
            g = runs[(runs.fault == fault) & (runs["filter"] == filt)]
            clean_ok = g["clean_completed"] if "clean_completed" in g else g["completed"]
            value = float((g.completed | ~clean_ok).mean()) if len(g) else float("nan")
        elif col == "ran":
            value = 1.0 - float(row["raised"].iloc[0]) if len(row) else float("nan")
        else:
            value = float(row[col].iloc[0]) if len(row) else float("nan")
        rows.append({"target": text, "fault": fault, "filter": filt, "value": value,
                     "required": need, "met": bool(value >= need),
                     "miss": max(0.0, need - value) if value == value else need})
    return pd.DataFrame(rows)
