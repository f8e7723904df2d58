r"""Closed-loop simulation: true robot, magnetometer, particle filter and EER planner at 10 Hz.

Each step k = 1, 2, ...:

1. the planner picks :math:`a_k = [V, \omega_k]` from the current belief;
2. the true robot moves with the unicycle model and motion noise;
3. the magnetometer reads the true field plus :math:`\mathcal N(0, \sigma^2)` noise;
4. the filter predicts, updates (Boers entropy before resampling), estimates, and resamples
   when ESS < N/2;
5. the run stops when the *estimated* position is within ``goal_tolerance`` of the goal
   (the robot does not know the truth; ``stop_on="truth"`` changes that), when the true robot
   leaves the map, or at ``max_steps``.

The loop itself and its set-up are in :mod:`magnav.sim.loop` (shared with the emulated lab runs,
:func:`magnav.lab.experiment.run_lab_episode`), the run statistics in :mod:`magnav.sim.metrics`, the defaults
in :mod:`magnav.params`; their public names are importable from here too.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Iterable, Mapping
from itertools import product
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from tqdm.auto import tqdm

from magnav.estimation.information import episode_pcrb, position_det
from magnav.io.store import SweepStore, config_hash, normalize_values, run_key
from magnav.params import PAPER_DEFAULTS, PAPER_GOAL, PAPER_START, ROBUST_DEFAULTS
from magnav.planning.base import planner_name, planner_params
from magnav.sim.executors import resolve_backend, run_tasks
from magnav.sim.loop import (
    COLUMNS,
    LOOP_KEYS,
    LoopResult,
    build_filter_and_planner,
    closed_loop,
    default_max_steps,
    episode_attrs,
    episode_rngs,
    prepare_episode,
)
from magnav.sim.metrics import summarize_episode
from magnav.validate import check_episode_inputs, check_number, check_seed

__all__ = ["run_episode", "run_sweep", "summarize_episode", "build_filter_and_planner",
           "closed_loop", "LoopResult", "LOOP_KEYS", "prepare_episode", "episode_rngs",
           "default_max_steps", "PAPER_DEFAULTS", "COLUMNS", "split_runs", "ROBUST_DEFAULTS",
           "StepCapWarning"]


class StepCapWarning(UserWarning):
    """A run with the default step cap ended there without reaching its goal."""


def run_episode(field, *, start=(*PAPER_START, 0.0), goal=PAPER_GOAL, w_h: float, seed: int,
                max_steps: int | None = None, init_mean=None, faults=None,
                **params) -> pd.DataFrame:
    """Run one closed-loop episode and return one row per 10 Hz step.

    Parameters
    ----------
    field : GridMap
        The true field, which is also the filter's and the planner's map [nT].
    start : (x, y, theta)
        True start pose [m, m, rad] (the paper's (0.5, 2.25, 0)).
    goal : (x, y)
        Goal position [m] ((5.5, 2.25)).
    w_h : float
        Weight of the EER term.
    seed : int
        Seed of every random draw.
    max_steps : int, optional
        Step cap; default 3x the straight-line distance in steps, plus 50.
    init_mean : (x, y, theta), optional
        Mean of the initial belief; ``start`` by default.
    faults : list of magnav.sim.faults faults, optional
        :class:`~magnav.sim.faults.Outlier`, :class:`~magnav.sim.faults.Bias`,
        :class:`~magnav.sim.faults.Dropout` (readings) and :class:`~magnav.sim.faults.Kidnap` (the true
        robot), applied at their steps. The robust filter is ``**ROBUST_DEFAULTS``.
    **params
        Any key of :data:`magnav.params.PAPER_DEFAULTS`: ``n_particles`` (N = 250), ``n_hypotheses``
        (M = 30), ``horizon`` (10), ``v`` (0.2 m/s), ``omegas_deg``, ``alpha`` (0.9), ``w_d``
        (1/500), ``distance_unit`` ("mm"), ``dt`` (0.1 s), ``motion_std`` (0.01 m, 0.01 m,
        0.15 deg), ``sigma`` (150 nT), ``init_std`` (0.1 m, 0.1 m, 5 deg),
        ``resample_threshold`` (0.5), ``resampling``, ``goal_tolerance`` (0.15 m),
        ``eer_update``, ``eer_weighting``, ``eer_reference``, ``hypothesis_noise``,
        ``stop_on`` ("estimate" or "truth"), ``entropy_method`` (the filter's Boers kernel,
        "auto": exact dense product up to 500 particles, bounded truncation above),
        ``backend`` ("numpy" or the compiled "numba" kernels, same results), ``planner``
        ("eer", "straight", "roadmap", "receding" or a planner object,
        :mod:`magnav.planning.base`; all but "eer" ignore ``w_h``), ``planner_weight`` (their
        trade-off weight; None for the default); the filter's robust options
        ``outlier_prob``, ``outlier_range``, ``gate_sigma``, ``on_missing``,
        ``recovery_alphas``, ``recovery_min``, ``recovery_std`` (:mod:`magnav.estimation.robust`; off
        by default, :data:`ROBUST_DEFAULTS` turns them on).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: ``t`` [s]; truth ``x, y`` [m], ``theta`` [rad]; estimate
        ``x_est, y_est, theta_est``; position covariance ``cov_xx, cov_xy, cov_yy`` [m^2] and
        ``cov_tt`` [rad^2]; ``det_cov`` (position, m^4), ``det_cov_full`` (m^4 rad^2);
        ``entropy`` (Boers, bits, before resampling); ``entropy_printed`` (the paper's
        printed, uncorrected estimate of the same step, bits; ablation only);
        ``entropy_gauss`` (Gaussian moment entropy of the 3-D covariance, bits); ``omega``
        (chosen, rad/s), ``v`` [m/s]; ``z`` [nT]; ``eer`` of the chosen action [bits];
        ``ess``; ``resampled``; ``update_skipped``; ``err`` (position error, m);
        ``filter_status`` ("ok", "gated", "no_reading", "recovering", "degenerate");
        ``plan_fallback`` (no action kept a hypothesis on the map); then
        ``pcrb_det`` [m^4] and ``pcrb_trace`` [m^2], the determinant and trace of the position
        block of the posterior Cramér-Rao bound along the true path
        (:func:`magnav.estimation.information.episode_pcrb`; a bound on the MSE only when the true start
        is drawn from the prior, see :func:`magnav.estimation.information.mse_bound_ratio`). A run with
        the default step cap that ends there warns (:class:`StepCapWarning`).
        ``df.attrs`` holds every parameter, ``planner`` (its name) and ``planner_params``,
        the seed, ``reached_goal``, ``termination`` and
        timing.
    """
    cap_given = max_steps is not None
    check_number("w_h", w_h, minimum=0.0)
    check_seed(seed)
    cfg, start, goal, max_steps = prepare_episode(field, start, goal, params,
                                                  max_steps=max_steps)
    rng_truth, rng_sensor, rng_filter, rng_plan = episode_rngs(seed)
    pf, planner = build_filter_and_planner(field, cfg, rng_filter)
    sensor = pf.measurement
    pf.initialize_gaussian(start if init_mean is None else init_mean, cfg["init_std"])

    def measure(truth, v, omega, rng):
        return float(sensor.sample(field, truth[0], truth[1], rng)), {}

    loop = closed_loop(field, pf, planner, start=start, goal=goal, w_h=w_h,
                       max_steps=max_steps, cfg=cfg, rng_truth=rng_truth,
                       rng_sensor=rng_sensor, rng_plan=rng_plan, measure=measure,
                       faults=() if faults is None else faults)
    if loop.termination == "max_steps" and not cap_given:
        warnings.warn(f"the run (seed={seed!r}, w_h={w_h!r}) ended at the default step cap "
                      f"max_steps={max_steps} without reaching the goal", StepCapWarning,
                      stacklevel=2)
    df = loop.frame(COLUMNS)
    df.attrs.update(episode_attrs(cfg, loop, w_h=w_h, seed=seed, start=start, goal=goal,
                                  max_steps=max_steps, init_mean=init_mean))
    df.attrs["planner"] = planner_name(planner)
    df.attrs["planner_params"] = planner_params(planner)
    bound = episode_pcrb(field, df)
    df["pcrb_det"] = position_det(bound)
    df["pcrb_trace"] = bound[:, 0, 0] + bound[:, 1, 1]
    return df


def _run_one(field, kw: dict, episode_kw: dict, keep_steps: bool):
    """One sweep run (a picklable top-level task): ``(summary row, steps frame or None)``."""
    df = run_episode(field, **episode_kw, **kw)
    summary = {**{k: v for k, v in kw.items() if k not in ("w_h", "seed")},
               **summarize_episode(df)}
    steps = None
    if keep_steps:
        steps = df.assign(**{k: v for k, v in kw.items()
                             if not isinstance(v, (list, tuple))})
    return summary, steps


def split_runs(steps: pd.DataFrame, key: str = "w_h", **attrs) -> dict:
    """The per-step table of :func:`run_sweep` (``keep_steps=True``) split into one frame per
    value of ``key`` (index reset), each with ``attrs`` (e.g. ``start``, ``goal`` for the
    plots' markers)."""
    out = {}
    for value in steps[key].unique():
        df = steps[steps[key] == value].reset_index(drop=True)
        df.attrs = dict(attrs)
        out[value] = df
    return out


def run_sweep(field, grid: Mapping[str, Iterable], *, n_jobs: int = 2,
              out_dir: str | Path | None = None, name: str = "sweep", keep_steps: bool = False,
              progress: bool = True, store=None, backend: str | None = None,
              scheduler: str | None = None, retry_failed: bool = False,
              config: Mapping | None = None,
              **episode_kw) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Run :func:`run_episode` over the Cartesian product of ``grid`` in parallel.

    Rows follow the order of the product (the last key varies fastest), whatever the order
    in which runs complete; every run seeds its streams from its own ``seed``, so every
    backend gives the same numbers.

    Parameters
    ----------
    field : GridMap
        Map for every run.
    grid : mapping
        Parameter name -> values, e.g. ``{"w_h": [0, 0.5, 1, 5, 10], "seed": range(50)}``;
        must include ``w_h`` and ``seed``; any other key of :data:`PAPER_DEFAULTS`.
    n_jobs : int
        Worker processes (joblib, or the LocalCluster's workers).
    out_dir : path, optional
        When given, write ``<name>_runs.csv`` (one row per run) and, with ``keep_steps``,
        ``<name>_steps.csv.gz`` (one row per run and step) there.
    keep_steps : bool
        Also return (and store) the per-step tidy table.
    progress : bool
        tqdm progress bar. With a store, the line "N to run, M already stored" is always
        printed.
    store : path or magnav.io.store.SweepStore, optional
        Resumable Parquet store (:mod:`magnav.io.store`): only the runs whose key is not yet
        stored are run, each written as it completes; a run that raises is stored as a
        ``status="failed"`` row with its error instead of stopping the sweep. The returned
        tables then come from the store and have the extra columns ``status``, ``error`` and
        ``run_key``; ``steps`` holds the ok runs only.
    backend : {"joblib", "local-cluster", "scheduler"}, optional
        :func:`magnav.sim.executors.run_tasks`; default joblib (or "scheduler" with ``scheduler``).
    scheduler : str, optional
        Address of an existing Dask scheduler.
    retry_failed : bool
        With ``store``: run the stored failed runs again.
    config : mapping, optional
        With ``store``: the configuration recorded in ``sweep.toml`` (the command line's
        config file); default ``{"grid": grid, "params": episode_kw}``. The field's SHA-256
        and ``keep_steps`` are added; a store made by another configuration is refused.
    **episode_kw
        Fixed keyword arguments of :func:`run_episode` (``start``, ``goal``, ``max_steps``...).

    Returns
    -------
    (runs, steps) : DataFrame, DataFrame or None
    """
    keys = list(grid)
    if "w_h" not in keys or "seed" not in keys:
        raise ValueError("grid must contain 'w_h' and 'seed'")
    backend = resolve_backend(backend, scheduler)
    if store is None and (retry_failed or config is not None):
        raise ValueError("retry_failed and config need a store; got store=None")
    values = {k: list(grid[k]) if store is None else normalize_values(grid[k]) for k in keys}
    # in this (parent) process: a bad start/goal fails once here, not in every worker
    check_episode_inputs(field, episode_kw.get("start", (*PAPER_START, 0.0)),
                         episode_kw.get("goal", PAPER_GOAL),
                         max_steps=episode_kw.get("max_steps"), grid=values)
    combos = [dict(zip(keys, vals, strict=True)) for vals in product(*values.values())]
    if store is None and backend == "joblib":  # the original path, exceptions propagate
        jobs = (delayed(_run_one)(field, kw, episode_kw, keep_steps) for kw in combos)
        results = Parallel(n_jobs=n_jobs, return_as="generator")(jobs)
        results = list(tqdm(results, total=len(combos), disable=not progress, desc=name))
    elif store is None:
        tasks = {str(i): (kw, episode_kw, keep_steps) for i, kw in enumerate(combos)}
        results = [None] * len(combos)
        prefix = "magnav-" + config_hash({"grid": values, "params": episode_kw})[:12]
        outcomes = run_tasks(_run_one, tasks, shared=(field,), backend=backend, n_jobs=n_jobs,
                             scheduler=scheduler, key_prefix=prefix)
        for res in tqdm(outcomes, total=len(combos), disable=not progress, desc=name):
            if not res.ok:
                raise RuntimeError(f"run {combos[int(res.key)]!r} failed: {res.error}")
            results[int(res.key)] = res.value
    if store is None:
        runs = pd.DataFrame([r[0] for r in results])
        steps = pd.concat([r[1] for r in results], ignore_index=True) if keep_steps else None
    else:
        st = store if isinstance(store, SweepStore) else SweepStore(store)
        fp = hashlib.sha256()
        for arr in (field.x, field.y, field.values):
            fp.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        fp.update(f"{field.method}/{field.outside}".encode())
        record = dict(config) if config is not None else {"grid": values, "params": episode_kw}
        record["store"] = {"field_sha256": fp.hexdigest(), "keep_steps": bool(keep_steps)}
        rkeys = [run_key(kw) for kw in combos]
        if len(set(rkeys)) != len(rkeys):
            raise ValueError("grid has repeated values: every run must be distinct")
        st.open_config(record)
        done = st.stored_keys() - (st.failed_keys() if retry_failed else set())
        todo = {k: (kw, episode_kw, keep_steps) for k, kw in zip(rkeys, combos, strict=True)
                if k not in done}
        print(f"{len(todo)} to run, {len(rkeys) - len(todo)} already stored")
        by_key = dict(zip(rkeys, combos, strict=True))

        def failed_row(kw: dict, error: str) -> dict:
            """Same columns and types as an ok row: NaN statistics, zero counts."""
            every = {**episode_kw, **kw}
            empty = pd.DataFrame(columns=list(COLUMNS))
            empty.attrs = {"start": list(every.get("start", PAPER_START)),
                           "goal": list(every.get("goal", PAPER_GOAL)), "w_h": float(kw["w_h"]),
                           "seed": int(kw["seed"]), "reached_goal": False,
                           "termination": "failed", "cycle_ms_median": float("nan")}
            return {**{k: v for k, v in kw.items() if k not in ("w_h", "seed")},
                    **summarize_episode(empty), "status": "failed", "error": error}

        outcomes = run_tasks(_run_one, todo, shared=(field,), backend=backend, n_jobs=n_jobs,
                             scheduler=scheduler, key_prefix=f"magnav-{config_hash(record)[:12]}")
        for res in tqdm(outcomes, total=len(rkeys), initial=len(rkeys) - len(todo),
                        disable=not progress, desc=name):
            if res.ok:
                summary, frame = res.value
                st.write_run(res.key, {**summary, "status": "ok", "error": ""}, frame)
            else:
                st.write_run(res.key, failed_row(by_key[res.key], res.error), None)
        runs = st.read_runs(rkeys)
        steps = None
        if keep_steps:
            steps = st.read_steps(k for k, s in zip(rkeys, runs.status, strict=True) if s == "ok")
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        runs.to_csv(out / f"{name}_runs.csv", index=False)
        if steps is not None:
            steps.to_csv(out / f"{name}_steps.csv.gz", index=False)
    return runs, steps
