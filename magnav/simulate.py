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

The loop itself and its set-up are in :mod:`magnav.loop` (shared with the emulated lab runs,
:func:`magnav.lab.run_lab_episode`), the run statistics in :mod:`magnav.metrics`, the defaults
in :mod:`magnav.params`; their public names are importable from here too.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from itertools import product
from pathlib import Path

import pandas as pd

from magnav.loop import (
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
from magnav.metrics import summarize_episode
from magnav.params import PAPER_DEFAULTS, PAPER_GOAL, PAPER_START

__all__ = ["run_episode", "run_sweep", "summarize_episode", "build_filter_and_planner",
           "closed_loop", "LoopResult", "LOOP_KEYS", "prepare_episode", "episode_rngs",
           "default_max_steps", "PAPER_DEFAULTS", "COLUMNS"]


def run_episode(field, *, start=(*PAPER_START, 0.0), goal=PAPER_GOAL, w_h: float, seed: int,
                max_steps: int | None = None, init_mean=None, **params) -> pd.DataFrame:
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
    **params
        Any key of :data:`magnav.params.PAPER_DEFAULTS`: ``n_particles`` (N = 250), ``n_hypotheses``
        (M = 30), ``horizon`` (10), ``v`` (0.2 m/s), ``omegas_deg``, ``alpha`` (0.9), ``w_d``
        (1/500), ``distance_unit`` ("mm"), ``dt`` (0.1 s), ``motion_std`` (0.01 m, 0.01 m,
        0.15 deg), ``sigma`` (150 nT), ``init_std`` (0.1 m, 0.1 m, 5 deg),
        ``resample_threshold`` (0.5), ``resampling``, ``goal_tolerance`` (0.15 m),
        ``eer_update``, ``eer_weighting``, ``eer_reference``, ``hypothesis_noise``,
        ``stop_on`` ("estimate" or "truth"), ``entropy_method`` (the filter's Boers kernel,
        "auto": exact dense product up to 500 particles, bounded truncation above).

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
        ``ess``; ``resampled``; ``update_skipped``; ``err`` (position error, m).
        ``df.attrs`` holds every parameter, the seed, ``reached_goal``, ``termination`` and
        timing.
    """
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
                       rng_sensor=rng_sensor, rng_plan=rng_plan, measure=measure)
    df = loop.frame(COLUMNS)
    df.attrs.update(episode_attrs(cfg, loop, w_h=w_h, seed=seed, start=start, goal=goal,
                                  max_steps=max_steps, init_mean=init_mean))
    return df


def _run_one(field, kw: dict, episode_kw: dict, keep_steps: bool):
    df = run_episode(field, **episode_kw, **kw)
    summary = {**{k: v for k, v in kw.items() if k not in ("w_h", "seed")},
               **summarize_episode(df)}
    steps = None
    if keep_steps:
        steps = df.assign(**{k: v for k, v in kw.items()
                             if not isinstance(v, (list, tuple))})
    return summary, steps


def run_sweep(field, grid: Mapping[str, Iterable], *, n_jobs: int = 2,
              out_dir: str | Path | None = None, name: str = "sweep", keep_steps: bool = False,
              progress: bool = True, **episode_kw) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Run :func:`run_episode` over the Cartesian product of ``grid`` in parallel.

    Parameters
    ----------
    field : GridMap
        Map for every run.
    grid : mapping
        Parameter name -> values, e.g. ``{"w_h": [0, 0.5, 1, 5, 10], "seed": range(50)}``;
        must include ``w_h`` and ``seed``; any other key of :data:`PAPER_DEFAULTS`.
    n_jobs : int
        joblib workers (processes).
    out_dir : path, optional
        When given, write ``<name>_runs.csv`` (one row per run) and, with ``keep_steps``,
        ``<name>_steps.csv.gz`` (one row per run and step) there.
    keep_steps : bool
        Also return the per-step tidy table.
    progress : bool
        tqdm progress bar.
    **episode_kw
        Fixed keyword arguments of :func:`run_episode` (``start``, ``goal``, ``max_steps``...).

    Returns
    -------
    (runs, steps) : DataFrame, DataFrame or None
    """
    from joblib import Parallel, delayed
    from tqdm.auto import tqdm

    keys = list(grid)
    if "w_h" not in keys or "seed" not in keys:
        raise ValueError("grid must contain 'w_h' and 'seed'")
    combos = [dict(zip(keys, vals, strict=True)) for vals in product(*(list(grid[k])
                                                                       for k in keys))]
    jobs = (delayed(_run_one)(field, kw, episode_kw, keep_steps) for kw in combos)
    results = Parallel(n_jobs=n_jobs, return_as="generator")(jobs)
    results = list(tqdm(results, total=len(combos), disable=not progress, desc=name))
    runs = pd.DataFrame([r[0] for r in results])
    steps = pd.concat([r[1] for r in results], ignore_index=True) if keep_steps else None
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        runs.to_csv(out / f"{name}_runs.csv", index=False)
        if steps is not None:
            steps.to_csv(out / f"{name}_steps.csv.gz", index=False)
    return runs, steps
