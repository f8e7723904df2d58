r"""Closed-loop simulation: true robot, magnetometer, particle filter and EER planner at 10 Hz.

Each step k = 1, 2, ...:

1. the planner picks :math:`a_k = [V, \omega_k]` from the current belief;
2. the true robot moves with the unicycle model and motion noise;
3. the magnetometer reads the true field plus :math:`\mathcal N(0, \sigma^2)` noise;
4. the filter predicts, updates (Boers entropy before resampling), estimates, and resamples
   when ESS < N/2;
5. the run stops by its stopping rule (:mod:`magnav.sim.stopping`): by default when the
   *estimated* position is within ``goal_tolerance`` of the goal (the robot does not know the
   truth; ``stop_on="truth"`` is the oracle), with ``stop_on="confident"`` when the belief's
   probability of being within the tolerance reaches ``arrival_confidence``; or when the true
   robot leaves the map, or at ``max_steps``.

The loop itself and its set-up are in :mod:`magnav.sim.loop` (shared with the emulated lab runs,
:func:`magnav.lab.experiment.run_lab_episode`), the run statistics in :mod:`magnav.sim.metrics`,
sweeps over many runs in :mod:`magnav.sim.sweep`, the defaults in :mod:`magnav.params`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np
import pandas as pd

from magnav.estimation.information import episode_pcrb, position_det
from magnav.params import PAPER_DEFAULTS, PAPER_GOAL, PAPER_START
from magnav.planning.base import planner_name, planner_params
from magnav.sim.compiled import LOOPS, compiled_loop, compiled_unsupported
from magnav.sim.faults import check_faults
from magnav.sim.loop import (
    COLUMNS,
    build_filter_and_planner,
    closed_loop,
    episode_attrs,
    episode_rngs,
    prepare_episode,
)
from magnav.validate import ParameterError, check_number, check_seed

__all__ = ["run_episode", "StepCapWarning", "RunParameterError", "check_run_parameters"]


class StepCapWarning(UserWarning):
    """A run with the default step cap ended there without reaching its goal."""


class RunParameterError(ParameterError):
    """A run parameter that :func:`check_run_parameters` refused; ``key`` names it."""

    def __init__(self, key: str, value, reason: Exception) -> None:
        self.key, self.value = key, value
        super().__init__(f"{key} = {value!r}: {reason}")


#: Checked first: the keys that decide which other values are checked (the stopping rule).
_FIRST = ("stop_on", "goal_tolerance", "arrival_confidence")
#: Used only by the confident stop's terminal approach: checked under ``stop_on="confident"``.
_CONFIDENT_ONLY = ("terminal_speeds", "terminal_radius")


def check_run_parameters(field, start, goal, params: Mapping, *,
                         base: Mapping | None = None) -> None:
    """Check the :func:`run_episode` keywords ``params`` one at a time, before any run.

    Each value is checked by :func:`magnav.sim.loop.prepare_episode` and by building the
    filter and planner of a run (:func:`magnav.sim.loop.build_filter_and_planner`) on top of
    ``base`` and of the values already accepted (the stopping rule's keys first; the terminal
    approach's under ``stop_on="confident"``, the only rule that uses them), so that the error
    names the value at fault, not another one checked with it. Keys that are not
    :data:`magnav.params.PAPER_DEFAULTS` keys (``w_h``, ``max_steps``, ``init_mean``) are the
    caller's to check.

    Raises
    ------
    RunParameterError
        The first refused value: ``key``, the value and the reason.
    """
    accepted = {k: v for k, v in (base or {}).items() if k in PAPER_DEFAULTS}
    rng = np.random.default_rng(0)
    keys = [k for k in params if k in PAPER_DEFAULTS]
    for key in sorted(keys, key=lambda k: k not in _FIRST):
        one = {**accepted, key: params[key]}
        if key in _CONFIDENT_ONLY:
            one["stop_on"] = "confident"
        try:
            cfg, _, _, _ = prepare_episode(field, start, goal, one)
            build_filter_and_planner(field, cfg, rng)
        except (ValueError, TypeError) as exc:
            raise RunParameterError(key, params[key], exc) from exc
        accepted[key] = params[key]


def run_episode(field, *, start=(*PAPER_START, 0.0), goal=PAPER_GOAL, w_h: float, seed: int,
                max_steps: int | None = None, init_mean=None, faults=None,
                loop: str = "auto", **params) -> pd.DataFrame:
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
        :class:`~magnav.sim.faults.Dropout` (readings) and :class:`~magnav.sim.faults.Kidnap`
        (the true
        robot), applied at their steps. The robust filter is ``**ROBUST_DEFAULTS``.
    loop : {"auto", "python", "compiled"}
        How the steps run: "compiled" as one numba call per episode
        (:mod:`magnav.sim.compiled`: the EER planner and the paper's filter on the numba
        backend; an error naming what it lacks otherwise), "python" in the readable loop
        :func:`magnav.sim.loop.closed_loop`, "auto" compiled when it can. The same draws and
        the same run either way; ``df.attrs["loop"]`` says which ran.
    **params
        Any key of :data:`magnav.params.PAPER_DEFAULTS`: ``n_particles`` (N = 250), ``n_hypotheses``
        (M = 30), ``horizon`` (10), ``v`` (0.2 m/s), ``omegas_deg``, ``alpha`` (0.9), ``w_d``
        (1/500), ``distance_unit`` ("mm"), ``dt`` (0.1 s), ``motion_std`` (0.01 m, 0.01 m,
        0.15 deg), ``sigma`` (150 nT), ``init_std`` (0.1 m, 0.1 m, 5 deg),
        ``resample_threshold`` (0.5), ``resampling``, ``goal_tolerance`` (0.15 m),
        ``eer_update``, ``eer_weighting``, ``eer_reference``, ``hypothesis_noise``,
        ``stop_on`` ("estimate", "truth" or "confident", :mod:`magnav.sim.stopping`),
        ``arrival_confidence`` (0.95), ``terminal_speeds`` ((1, 0.5, 0.25) of v) and
        ``terminal_radius`` (None: twice the turn radius) of the terminal approach
        (:mod:`magnav.planning.terminal`, used with "confident"), ``entropy_method`` (the
        filter's Boers kernel,
        "auto": exact dense product up to 500 particles, bounded truncation above),
        ``backend`` ("numpy" or the compiled "numba" kernels, same results), ``planner``
        ("eer", "straight", "roadmap", "receding" or a planner object,
        :mod:`magnav.planning.base`; all but "eer" ignore ``w_h``), ``planner_weight`` (their
        trade-off weight; None for the default); the filter's robust options
        ``outlier_prob``, ``outlier_range``, ``gate_sigma``, ``on_missing``,
        ``recovery_alphas``, ``recovery_min``, ``recovery_std``
        (:mod:`magnav.estimation.robust`; off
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
        (:func:`magnav.estimation.information.episode_pcrb`; a bound on the MSE only when the
        true start is drawn from the prior, see
        :func:`magnav.estimation.information.mse_bound_ratio`). A run with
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

    faults = check_faults(() if faults is None else faults)
    which = _which_loop(loop, field, pf, planner, cfg, faults, max_steps)
    if which == "compiled":
        result = compiled_loop(field, pf, planner, start=start, goal=goal, w_h=w_h,
                               max_steps=max_steps, cfg=cfg, rng_truth=rng_truth,
                               rng_sensor=rng_sensor, rng_plan=rng_plan, faults=faults)
    else:
        result = closed_loop(field, pf, planner, start=start, goal=goal, w_h=w_h,
                             max_steps=max_steps, cfg=cfg, rng_truth=rng_truth,
                             rng_sensor=rng_sensor, rng_plan=rng_plan, measure=measure,
                             faults=faults)
    loop = result
    if loop.termination in ("max_steps", "not_confident") and not cap_given:
        why = ("at the goal without the confidence to claim it (p_goal "
               f"{loop.records[-1]['p_goal']:.3f} < {cfg['arrival_confidence']})"
               if loop.termination == "not_confident" else "without reaching the goal")
        warnings.warn(f"the run (seed={seed!r}, w_h={w_h!r}) ended at the default step cap "
                      f"max_steps={max_steps} {why}", StepCapWarning, stacklevel=2)
    df = loop.frame(COLUMNS)
    df.attrs.update(episode_attrs(cfg, loop, w_h=w_h, seed=seed, start=start, goal=goal,
                                  max_steps=max_steps, init_mean=init_mean))
    df.attrs["planner"] = planner_name(planner)
    df.attrs["planner_params"] = planner_params(planner)
    df.attrs["loop"] = which
    bound = episode_pcrb(field, df)
    df["pcrb_det"] = position_det(bound)
    df["pcrb_trace"] = bound[:, 0, 0] + bound[:, 1, 1]
    return df


def _which_loop(loop: str, field, pf, planner, cfg, faults, max_steps: int) -> str:
    """"compiled" or "python": the loop ``loop`` asks for (:data:`magnav.sim.compiled.LOOPS`)."""
    if loop not in LOOPS:
        raise ValueError(f"loop must be one of {LOOPS}; got {loop!r}")
    if loop == "python":
        return "python"
    why = compiled_unsupported(field, pf, planner, cfg, faults, max_steps)
    if why is None:
        return "compiled"
    if loop == "compiled":
        raise ValueError(f"loop='compiled' cannot run this episode: {why}")
    return "python"
