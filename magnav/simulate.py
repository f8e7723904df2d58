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

The loop itself is :func:`closed_loop`, shared with the emulated lab runs
(:func:`magnav.lab.run_lab_episode`): it takes a ``measure`` callable that produces the
filter's reading (here the map plus Gaussian noise; in the lab the TL-compensated emulated
magnetometer) and any extra values to record.

Random streams: one :class:`numpy.random.SeedSequence` from ``seed`` is split into independent
generators for the true motion, the sensor, the filter and the planner, so that the same seed
gives an identical frame, and changing the planner does not change the sensor noise.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from itertools import product
from pathlib import Path

import numpy as np
import pandas as pd

from magnav.entropy import LN2, gaussian_entropy
from magnav.filter import ParticleFilter
from magnav.maps import PAPER_GOAL, PAPER_START
from magnav.models import MeasurementModel, MotionModel
from magnav.planner import PAPER_OMEGAS_DEG, EERPlanner

__all__ = ["run_episode", "run_sweep", "summarize_episode", "build_filter_and_planner",
           "closed_loop", "LoopResult", "LOOP_KEYS", "prepare_episode", "episode_rngs",
           "default_max_steps", "PAPER_DEFAULTS", "COLUMNS"]

#: Defaults of every keyword parameter of :func:`run_episode` (the paper's values; inferred ones
#: from NOTES.md).
PAPER_DEFAULTS: dict = {
    "n_particles": 250,
    "n_hypotheses": 30,
    "horizon": 10,
    "v": 0.2,
    "omegas_deg": PAPER_OMEGAS_DEG,
    "alpha": 0.9,
    "w_d": 1.0 / 500.0,
    "distance_unit": "mm",
    "dt": 0.1,
    "motion_std": (0.01, 0.01, math.radians(0.15)),
    "sigma": 150.0,
    "init_std": (0.1, 0.1, math.radians(5.0)),
    "resample_threshold": 0.5,
    "resampling": "systematic",
    "goal_tolerance": 0.15,
    "eer_update": "horizon_end",
    "eer_weighting": "corrected",
    "eer_reference": "predicted",
    "hypothesis_noise": False,
    "stop_on": "estimate",
    "entropy_method": "auto",
    "backend": "numpy",
}

#: Columns of the frame returned by :func:`run_episode`.
COLUMNS = ("step", "t", "x", "y", "theta", "x_est", "y_est", "theta_est", "cov_xx", "cov_xy",
           "cov_yy", "cov_tt", "det_cov", "det_cov_full", "entropy", "entropy_printed",
           "entropy_gauss", "omega",
           "v", "z", "eer", "ess", "resampled", "update_skipped", "err")


def default_max_steps(start, goal, v: float, dt: float) -> int:
    """Default step cap: 3x the straight-line start-goal distance in steps, plus 50."""
    dist = math.hypot(goal[0] - start[0], goal[1] - start[1])
    return int(math.ceil(3.0 * dist / (v * dt))) + 50


def prepare_episode(field, start, goal, params: Mapping, defaults: Mapping = PAPER_DEFAULTS,
                    max_steps: int | None = None
                    ) -> tuple[dict, np.ndarray, np.ndarray, int]:
    """Check the arguments of a closed-loop episode and fill in the defaults.

    Returns ``(cfg, start, goal, max_steps)``: ``cfg`` is ``defaults`` updated with
    ``params`` (every key must be one of :data:`PAPER_DEFAULTS`), ``start`` (3,) and ``goal``
    (2,) as float arrays, ``max_steps`` the given cap or :func:`default_max_steps`.
    """
    unknown = set(params) - set(PAPER_DEFAULTS)
    if unknown:
        raise TypeError(f"unknown parameter(s) {sorted(unknown)}; known: {sorted(PAPER_DEFAULTS)}")
    cfg = {**defaults, **params}
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if start.shape != (3,) or goal.shape != (2,):
        raise ValueError(f"start must be (x, y, theta) and goal (x, y); got {start.shape}, "
                         f"{goal.shape}")
    for name, p in (("start", start[:2]), ("goal", goal)):
        if not field.contains(p[0], p[1]):
            x0, x1, y0, y1 = field.extent
            raise ValueError(f"{name} ({p[0]:g}, {p[1]:g}) is not on the map: x in [{x0:g}, "
                             f"{x1:g}], y in [{y0:g}, {y1:g}] m")
    if cfg["stop_on"] not in ("estimate", "truth"):
        raise ValueError(f"stop_on must be 'estimate' or 'truth'; got {cfg['stop_on']!r}")
    if max_steps is None:
        max_steps = default_max_steps(start, goal, cfg["v"], cfg["dt"])
    return cfg, start, goal, int(max_steps)


def episode_rngs(seed: int) -> tuple[np.random.Generator, ...]:
    """The four independent streams of an episode: ``(truth, sensor, filter, planner)``.

    ``SeedSequence(seed).spawn(4)`` in this order, so that the same seed gives the same run and
    changing, e.g., the sensor does not change the motion noise.
    """
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))


#: Keys of every record of :func:`closed_loop` (before the ``measure`` extras).
LOOP_KEYS = ("step", "t", "x", "y", "theta", "x_est", "y_est", "theta_est", "cov_xx", "cov_xy",
             "cov_yy", "cov_tt", "det_cov", "det_cov_full", "entropy", "entropy_printed",
             "entropy_gauss", "omega", "v", "z", "eer", "ess", "resampled", "update_skipped",
             "err")


@dataclass
class LoopResult:
    """Output of :func:`closed_loop`.

    Attributes
    ----------
    records : list of dict
        One per completed step, keys :data:`LOOP_KEYS` plus the ``measure`` extras.
    termination : str
        ``"goal"``, ``"left_map"`` or ``"max_steps"``.
    final_xy : ndarray (2,)
        True position of the last recorded step (the start when no step was recorded).
    cycle_s : list of float
        Wall time of every recorded cycle, planning to resampling [s].
    wall_s : float
        Wall time of the whole loop [s].
    """

    records: list[dict]
    termination: str
    final_xy: np.ndarray
    cycle_s: list[float] = dc_field(default_factory=list)
    wall_s: float = float("nan")

    def frame(self, columns: Sequence[str], aliases: Mapping[str, str] | None = None
              ) -> pd.DataFrame:
        """The records as a frame with ``columns`` (in order); ``aliases`` maps a column name
        to the record key it is taken from (e.g. ``{"v_cmd": "v"}``)."""
        aliases = {} if aliases is None else aliases
        return pd.DataFrame({c: [r[aliases.get(c, c)] for r in self.records] for c in columns},
                            columns=list(columns))


Measure = Callable[[np.ndarray, float, float, np.random.Generator], tuple[float, dict]]


def closed_loop(field, pf: ParticleFilter, planner: EERPlanner, *, start, goal, w_h: float,
                max_steps: int, cfg: Mapping, rng_truth: np.random.Generator,
                rng_sensor: np.random.Generator, rng_plan: np.random.Generator,
                measure: Measure) -> LoopResult:
    r"""The 10 Hz closed loop shared by :func:`run_episode` and :func:`magnav.lab.run_lab_episode`.

    Per step k = 1 .. ``max_steps``: ``planner.plan`` from the current belief; the true pose
    moves with ``pf.motion`` (noise from ``rng_truth``); stop with ``"left_map"`` if it left
    ``field``; ``z, extra = measure(truth, v, omega, rng_sensor)``; ``pf.predict``,
    ``pf.update(z)``, ``pf.estimate``, ``pf.ess``, ``pf.resample_if_needed``; record; stop with
    ``"goal"`` when the estimated (``cfg["stop_on"] == "estimate"``) or true position is within
    ``cfg["goal_tolerance"]`` of ``goal``.

    Parameters
    ----------
    field : GridMap
        The true field (for the map-exit test).
    pf, planner : ParticleFilter, EERPlanner
        Initialised filter and planner (:func:`build_filter_and_planner`).
    start : (3,) array
        True start pose.
    goal : (2,) array
        Goal position [m].
    w_h : float
        EER weight.
    max_steps : int
        Step cap.
    cfg : mapping
        Uses ``dt``, ``stop_on`` and ``goal_tolerance``.
    rng_truth, rng_sensor, rng_plan : numpy.random.Generator
        Streams of the true motion, the sensor (passed to ``measure``) and the planner.
    measure : callable
        ``measure(truth, v, omega, rng_sensor) -> (z, extra)``: the filter's reading ``z``
        [nT] at the true pose ``truth`` (x, y, theta) after the commanded ``(v, omega)``, and a
        dict of further per-step values to record.

    Returns
    -------
    LoopResult
        Record keys (:data:`LOOP_KEYS`): truth ``x, y, theta``; estimate (before resampling)
        and its covariance; ``det_cov`` (position) and ``det_cov_full``; ``entropy``,
        ``entropy_printed`` (bits, of the set propagated from step k-1, before resampling at
        step k), ``entropy_gauss`` (bits); ``omega, v``; ``z``; ``eer``; ``ess`` (before
        resampling); ``resampled`` (at step k, after the entropy); ``update_skipped``; ``err``.
    """
    motion = pf.motion
    truth = np.array(start, dtype=float)
    records: list[dict] = []
    cycle_s: list[float] = []
    termination = "max_steps"
    dt, tol, stop_on = cfg["dt"], cfg["goal_tolerance"], cfg["stop_on"]
    t_start = time.perf_counter()
    # the belief at k = 0 is the Gaussian N(start, diag(init_std^2)): its exact entropy stands in
    # for the filter's (undefined before the first propagation) when reference="filter"
    h_initial = gaussian_entropy(np.diag(np.square(np.asarray(cfg["init_std"], dtype=float))))
    for k in range(1, max_steps + 1):
        t0 = time.perf_counter()
        plan = planner.plan(pf.particles, pf.weights, goal, w_h=w_h, rng=rng_plan,
                            filter_entropy=pf.entropy if k > 1 else h_initial)
        truth = motion.sample(truth, plan.v, plan.omega, rng_truth)
        if not field.contains(truth[0], truth[1]):
            termination = "left_map"
            break
        z, extra = measure(truth, plan.v, plan.omega, rng_sensor)
        pf.predict(plan.v, plan.omega)
        pf.update(z)
        est = pf.estimate()
        ess = pf.ess()
        resampled = pf.resample_if_needed()
        cycle_s.append(time.perf_counter() - t0)
        c = est.cov
        records.append({
            "step": k, "t": k * dt, "x": truth[0], "y": truth[1], "theta": truth[2],
            "x_est": est.mean[0], "y_est": est.mean[1], "theta_est": est.mean[2],
            "cov_xx": c[0, 0], "cov_xy": c[0, 1], "cov_yy": c[1, 1], "cov_tt": c[2, 2],
            "det_cov": est.det_pos_cov, "det_cov_full": est.det_cov,
            "entropy": pf.entropy / LN2, "entropy_printed": pf.entropy_printed / LN2,
            "entropy_gauss": _gauss_bits(c), "omega": plan.omega, "v": plan.v, "z": z,
            "eer": plan.eer, "ess": ess, "resampled": resampled,
            "update_skipped": pf.last_update_skipped,
            "err": math.hypot(truth[0] - est.mean[0], truth[1] - est.mean[1]), **extra})
        ref = truth[:2] if stop_on == "truth" else est.mean[:2]
        if math.hypot(ref[0] - goal[0], ref[1] - goal[1]) < tol:
            termination = "goal"
            break
    final = (np.array([records[-1]["x"], records[-1]["y"]]) if records
             else np.array(start, dtype=float)[:2])
    return LoopResult(records=records, termination=termination, final_xy=final,
                      cycle_s=cycle_s, wall_s=time.perf_counter() - t_start)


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
        Any key of :data:`PAPER_DEFAULTS`: ``n_particles`` (N = 250), ``n_hypotheses``
        (M = 30), ``horizon`` (10), ``v`` (0.2 m/s), ``omegas_deg``, ``alpha`` (0.9), ``w_d``
        (1/500), ``distance_unit`` ("mm"), ``dt`` (0.1 s), ``motion_std`` (0.01 m, 0.01 m,
        0.15 deg), ``sigma`` (150 nT), ``init_std`` (0.1 m, 0.1 m, 5 deg),
        ``resample_threshold`` (0.5), ``resampling``, ``goal_tolerance`` (0.15 m),
        ``eer_update``, ``eer_weighting``, ``eer_reference``, ``hypothesis_noise``,
        ``stop_on`` ("estimate" or "truth"), ``entropy_method`` (the filter's Boers kernel,
        "auto": exact dense product up to 500 particles, bounded truncation above),
        ``backend`` ("numpy" or the compiled "numba" kernels, same results).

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
    final, cycle_s = loop.final_xy, loop.cycle_s
    df.attrs.update({k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.items()})
    df.attrs.update({
        "w_h": float(w_h), "seed": int(seed), "start": start.tolist(), "goal": goal.tolist(),
        "max_steps": int(max_steps),
        "init_mean": (start if init_mean is None else np.asarray(init_mean)).tolist(),
        "termination": loop.termination,
        "reached_goal": bool(math.hypot(final[0] - goal[0], final[1] - goal[1])
                             < cfg["goal_tolerance"]),
        "stopped_at_goal": loop.termination == "goal",
        "cycle_ms_median": float(np.median(cycle_s) * 1e3) if cycle_s else float("nan"),
        "cycle_ms_max": float(np.max(cycle_s) * 1e3) if cycle_s else float("nan"),
    })
    return df


def build_filter_and_planner(field, cfg: Mapping, rng_filter: np.random.Generator
                             ) -> tuple[ParticleFilter, EERPlanner]:
    """The particle filter and the planner of a closed-loop run, from a parameter mapping.

    ``cfg`` holds every key of :data:`PAPER_DEFAULTS`; the filter draws from ``rng_filter``
    and skips (rather than raises on) a measurement that every particle finds impossible,
    recording it in ``update_skipped``.
    """
    motion = MotionModel(dt=cfg["dt"], noise_std=tuple(cfg["motion_std"]))
    sensor = MeasurementModel(sigma=cfg["sigma"])
    pf = ParticleFilter(field, n_particles=cfg["n_particles"], motion=motion,
                        measurement=sensor, resample_threshold=cfg["resample_threshold"],
                        resampling=cfg["resampling"], rng=rng_filter, on_degenerate="skip",
                        entropy_method=cfg["entropy_method"], backend=cfg["backend"])
    planner = EERPlanner(field, v=cfg["v"], omegas_deg=cfg["omegas_deg"],
                         n_hypotheses=cfg["n_hypotheses"], horizon=cfg["horizon"],
                         alpha=cfg["alpha"], w_d=cfg["w_d"], distance_unit=cfg["distance_unit"],
                         update=cfg["eer_update"], weighting=cfg["eer_weighting"],
                         reference=cfg["eer_reference"],
                         hypothesis_noise=cfg["hypothesis_noise"], motion=motion,
                         measurement=sensor, backend=cfg["backend"])
    return pf, planner


def _gauss_bits(cov: np.ndarray) -> float:
    try:
        return gaussian_entropy(cov) / LN2
    except ValueError:  # a collapsed (singular) particle cloud
        return float("-inf")


def summarize_episode(df: pd.DataFrame) -> dict:
    """One row of run-level statistics for a sweep table.

    ``path_length`` [m]; ``max_dev_left`` / ``max_dev_right`` / ``max_abs_dev``: largest
    distance [m] of the true path to the left of / to the right of / either side of the line
    start -> goal; ``mean_log_det`` (time-average of log10 det_cov [m^4]); ``final_det_cov``;
    ``rmse`` [m] of the position estimate; ``nees_mean`` (mean position NEES, 2 for a
    consistent filter); ``final_dist_goal`` [m], the true distance to the goal when the run
    stopped (runs stop on the *estimate*, see :func:`run_episode`); ``reached_goal`` (that
    distance < ``goal_tolerance``); ``time_s`` [s] when it stopped. A run with no step (the
    robot left the map at once) gives NaN statistics.
    """
    a = df.attrs
    s, g = np.asarray(a["start"][:2]), np.asarray(a["goal"])
    row = {"w_h": a["w_h"], "seed": a["seed"], "steps": len(df),
           "reached_goal": a["reached_goal"], "termination": a["termination"],
           "cycle_ms_median": a["cycle_ms_median"]}
    keys = ("time_s", "path_length", "max_dev_right", "max_dev_left", "max_abs_dev",
            "mean_log_det", "final_det_cov", "rmse", "final_err", "final_dist_goal",
            "nees_mean")
    if len(df) == 0:
        return {**row, **dict.fromkeys(keys, float("nan")), "n_resampled": 0, "n_skipped": 0}
    u = (g - s) / np.linalg.norm(g - s)
    xy = df[["x", "y"]].to_numpy()
    rel = xy - s
    signed = u[0] * rel[:, 1] - u[1] * rel[:, 0]  # + to the left of start -> goal
    steps = np.diff(np.vstack([s, xy]), axis=0)
    ex, ey = (df.x - df.x_est).to_numpy(), (df.y - df.y_est).to_numpy()
    det = (df.cov_xx * df.cov_yy - df.cov_xy**2).to_numpy()
    nees = (df.cov_yy * ex**2 - 2 * df.cov_xy * ex * ey + df.cov_xx * ey**2).to_numpy() / det
    return {
        **row,
        "time_s": float(df.t.iloc[-1]),
        "path_length": float(np.hypot(steps[:, 0], steps[:, 1]).sum()),
        "max_dev_right": float(max(0.0, -signed.min())),
        "max_dev_left": float(max(0.0, signed.max())),
        "max_abs_dev": float(np.abs(signed).max()),
        "mean_log_det": float(np.mean(np.log10(df.det_cov))),
        "final_det_cov": float(df.det_cov.iloc[-1]),
        "rmse": float(np.sqrt(np.mean(ex**2 + ey**2))),
        "final_err": float(df.err.iloc[-1]),
        "final_dist_goal": float(np.hypot(*(xy[-1] - g))),
        "nees_mean": float(np.mean(nees)),
        "n_resampled": int(df.resampled.sum()),
        "n_skipped": int(df.update_skipped.sum()),
    }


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
