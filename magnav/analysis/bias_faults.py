r"""Offsets and drift for the whole run: the paper's filter against the bias-aware one.

Every case of :data:`BIAS_CASES` adds a bias to every reading from step 1 (a constant offset,
:class:`~magnav.sim.faults.Bias`, or a linear drift, :class:`~magnav.sim.faults.Drift`) of a
straight (``w_h = 0``) run, for each seed, with the paper's filter (``"paper"``) and with
``bias_model="fogm"`` (``"fogm"``, :mod:`magnav.estimation.bias`), next to the fault-free runs
of the same seed with both filters. Per run (:func:`bias_runs`): ``rmse`` (position RMSE over
the run [m]), ``left_map``, ``completed`` (the true robot ended within the goal tolerance),
``bias_est`` and ``bias_std`` at the last step and ``bias_true`` there, ``bias_ok`` (within 3
``bias_std``). :func:`bias_table` aggregates per case, map and filter, with ``rmse_ratio`` =
mean RMSE / the mean fault-free RMSE of the *paper's* filter on the same seeds;
:func:`bias_targets` checks the targets of GitHub issue 19. :func:`kld_runs` compares
KLD-sampling with a fixed count on the fault-free runs.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from magnav.analysis.fault_table import SCENES
from magnav.params import ROBUST_DEFAULTS
from magnav.sim.episode import run_episode
from magnav.sim.faults import Bias, Drift, reading_fault

__all__ = ["BIAS_CASES", "BIAS_FILTERS", "bias_runs", "bias_table", "bias_targets",
           "kld_runs", "kld_table", "true_bias", "kld_kidnap_run"]

_ALL_RUN = 1_000_000  # steps of a Bias that lasts the whole run
#: Case name -> (map key, fault list); each fault starts at step 1 and lasts the whole run.
BIAS_CASES: dict[str, tuple[str, list]] = {
    "offset +100 nT": ("paper", [Bias(1, _ALL_RUN, 100.0)]),
    "offset +300 nT": ("paper", [Bias(1, _ALL_RUN, 300.0)]),
    "drift 5 nT/s": ("paper", [Drift(1, 5.0)]),
    "offset +100 nT (lab)": ("lab", [Bias(1, _ALL_RUN, 100.0)]),
    "offset +300 nT (lab)": ("lab", [Bias(1, _ALL_RUN, 300.0)]),
    "drift 5 nT/s (lab)": ("lab", [Drift(1, 5.0)]),
}
#: Filter name -> run_episode keywords.
BIAS_FILTERS: dict[str, dict] = {"paper": {}, "fogm": {"bias_model": "fogm"}}


def true_bias(faults, step: int) -> float:
    """The bias [nT] the reading faults add to the reading of ``step``
    (:func:`magnav.sim.faults.reading_fault` of a zero reading)."""
    return reading_fault(faults, step, 0.0)


def _row(df: pd.DataFrame, faults) -> dict:
    last = df.iloc[-1]
    truth = true_bias(faults, int(last.step))
    return {"rmse": float(np.sqrt(np.mean(np.square(df.err)))),
            "left_map": df.attrs["termination"] == "left_map",
            "completed": bool(df.attrs["reached_goal"]), "steps": len(df),
            "bias_est": float(last.bias_est), "bias_std": float(last.bias_std),
            "bias_true": truth,
            "bias_ok": bool(abs(last.bias_est - truth) <= 3.0 * last.bias_std)}


def _task(fields, scene, filt, seed, cases, common) -> list[dict]:
    start, goal, planner_kw = SCENES[scene]
    kw = {**planner_kw, **BIAS_FILTERS[filt], **common}
    rows = []
    for name, faults in [("none", [])] + [(n, f) for n, (sc, f) in cases.items() if sc == scene]:
        df = run_episode(fields[scene], start=start, goal=goal, w_h=0.0, seed=seed,
                         faults=faults or None, **kw)
        rows.append({"fault": name, "map": scene, "filter": filt, "seed": seed,
                     **_row(df, faults)})
    return rows


def bias_runs(fields: Mapping, *, seeds: int = 20, cases: Mapping = BIAS_CASES,
              n_jobs: int = 2, **common) -> pd.DataFrame:
    """One row per (case or ``"none"``, map, filter, seed); ``fields`` maps ``"paper"`` and
    ``"lab"`` to maps, ``common`` holds run_episode keywords for every run."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds must be a positive integer; got {seeds!r}")
    scenes = sorted({sc for sc, _ in cases.values()})
    out = Parallel(n_jobs=n_jobs)(delayed(_task)(fields, sc, f, s, cases, common)
                                  for sc in scenes for f in BIAS_FILTERS for s in range(seeds))
    return pd.DataFrame([r for part in out for r in part])


def bias_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (fault, map, filter): ``seeds``, ``completion``, ``left_map``, ``rmse`` (mean [m]),
    ``rmse_ratio`` (over the paper filter's fault-free mean RMSE on the same seeds) and
    ``bias_ok`` (share of runs whose final bias is within 3 ``bias_std``; the paper's filter
    reports a bias of 0 with std 0)."""
    rows = []
    for (fault, scene, filt), g in runs.groupby(["fault", "map", "filter"], sort=False):
        ref = runs[(runs.fault == "none") & (runs["map"] == scene) & (runs["filter"] == "paper")
                   & runs.seed.isin(g.seed)]
        rows.append({"fault": fault, "map": scene, "filter": filt, "seeds": len(g),
                     "completion": float(g.completed.mean()),
                     "left_map": float(g.left_map.mean()), "rmse": float(g.rmse.mean()),
                     "rmse_ratio": float(g.rmse.mean() / ref.rmse.mean()),
                     "bias_ok": float(g.bias_ok.mean())})
    return pd.DataFrame(rows)


def bias_targets(table: pd.DataFrame) -> pd.DataFrame:
    """The targets of GitHub issue 19 for ``bias_model="fogm"``: value, limit, met."""
    rows = []
    fogm = table[table["filter"] == "fogm"]
    for _, r in fogm.iterrows():
        if r.fault == "none":
            rows.append((f"no fault ({r['map']}): RMSE <= 1.05x the paper filter's",
                         r["map"], r.fault, r.rmse_ratio, 1.05, "<="))
            continue
        rows.append((f"{r.fault}: RMSE <= 1.2x fault-free", r["map"], r.fault, r.rmse_ratio,
                     1.2, "<="))
        rows.append((f"{r.fault}: no run leaves the map", r["map"], r.fault, r.left_map, 0.0,
                     "<="))
        if r.fault.startswith("offset"):
            rows.append((f"{r.fault}: final bias within 3 bias_std in >= 90 % of runs",
                         r["map"], r.fault, r.bias_ok, 0.9, ">="))
    out = pd.DataFrame(rows, columns=["target", "map", "fault", "value", "limit", "sense"])
    out["met"] = np.where(out.sense == "<=", out.value <= out.limit, out.value >= out.limit)
    return out


def _kld_task(field, seed, n_particles, common) -> dict:
    df = run_episode(field, w_h=0.0, seed=seed, n_particles=n_particles, **common)
    return {"n_particles": str(n_particles), "seed": seed,
            "rmse": float(np.sqrt(np.mean(np.square(df.err)))),
            "mean_count": float(df.n_particles.mean()), "completed": df.attrs["reached_goal"]}


def kld_runs(field, *, seeds: int = 20, n_min: int = 50, n_max: int = 500, n_jobs: int = 2,
             **common) -> pd.DataFrame:
    """Fault-free straight runs with KLD-sampling ``(n_min, n_max)`` and with a fixed
    ``n_max``: one row per (count setting, seed)."""
    out = Parallel(n_jobs=n_jobs)(delayed(_kld_task)(field, s, n, common)
                                  for n in ((n_min, n_max), n_max) for s in range(seeds))
    return pd.DataFrame(out)


def kld_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per count setting: seeds, mean RMSE [m], its ratio to the fixed count's, the mean
    particle count and its fraction of ``n_max``."""
    fixed = runs[~runs.n_particles.str.startswith("(")]
    n_max = float(fixed.n_particles.iloc[0])
    rows = []
    for n, g in runs.groupby("n_particles", sort=False):
        rows.append({"n_particles": n, "seeds": len(g), "rmse": float(g.rmse.mean()),
                     "rmse_ratio": float(g.rmse.mean() / fixed.rmse.mean()),
                     "mean_count": float(g.mean_count.mean()),
                     "count_fraction": float(g.mean_count.mean() / n_max),
                     "completion": float(g.completed.mean())})
    return pd.DataFrame(rows)


def kld_kidnap_run(field, kidnap, *, seed: int, n_particles: tuple[int, int],
                   **common) -> pd.DataFrame:
    """The lab run of the KLD figure: the robust filter (:data:`magnav.params.ROBUST_DEFAULTS`)
    with KLD-sampling ``n_particles = (n_min, n_max)`` and the ``kidnap`` faults."""
    start, goal, planner_kw = SCENES["lab"]
    return run_episode(field, start=start, goal=goal, w_h=0.0, seed=seed, faults=kidnap,
                       n_particles=n_particles, **planner_kw, **ROBUST_DEFAULTS, **common)
