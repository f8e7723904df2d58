"""Every paper value and every inferred default, in one place, each with its provenance.

The modules read their defaults from here (``magnav.maps.grid``, ``magnav.estimation.models``,
``magnav.planning.eer``, ``magnav.sim.episode``, ``magnav.lab.emulator``, ``magnav.lab.experiment``,
``magnav.io.datasets``), so a value is changed, checked or cited in exactly one place.
:data:`PROVENANCE` says where each constant comes from: ``"paper, <where>"`` for a value the
paper states, ``"inferred: <why>"`` for a choice the paper leaves open (the reasoning is in
``docs/corrections.md#defaults-the-paper-leaves-out``); :data:`EPISODE_PROVENANCE` does the same
for every key of :data:`PAPER_DEFAULTS`. ``tests/test_params.py`` checks that nothing lacks one.

Units: positions [m], angles [rad] unless the name ends in ``_DEG``, fields [nT], times [s].
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

__all__ = ["PAPER_START", "PAPER_GOAL", "PAPER_PEAK", "SYNTHETIC_BASE_NT",
           "SYNTHETIC_AMPLITUDE_NT", "SYNTHETIC_SIGMA_M", "SYNTHETIC_X_RANGE",
           "SYNTHETIC_Y_RANGE", "SYNTHETIC_RESOLUTION_M", "PAPER_OMEGAS_DEG", "PAPER_DT",
           "PAPER_MOTION_STD", "PAPER_SIGMA_NT", "DENSE_MAX_N", "PAPER_DEFAULTS",
           "EPISODE_PROVENANCE", "ROBUST_DEFAULTS", "ROBUST_PROVENANCE",
           "LAB_HEADINGS_DEG", "LAB_EXTENT", "LAB_START", "LAB_GOAL", "LAB_WH",
           "LAB_PLANNER_DEFAULTS", "PAPER_W_D", "CALIBRATION_TERMS", "OWNSHIP_DEFAULTS",
           "SURVEY_PRESET", "SURVEY_PROVENANCE", "PROVENANCE", "ROADMAP_DEFAULTS",
           "RECEDING_DEFAULTS", "PLANNER_PROVENANCE"]

# ---------------------------------------------------------------------------- synthetic map
#: Start position (x, y) [m] of the paper's synthetic runs.
PAPER_START = (0.5, 2.25)
#: Goal position (x, y) [m] of the paper's synthetic runs.
PAPER_GOAL = (5.5, 2.25)
#: Centre (x, y) [m] of the Gaussian bump of the synthetic map, beside the start-goal line.
PAPER_PEAK = (3.0, 0.75)
#: Uniform field of the synthetic map [nT].
SYNTHETIC_BASE_NT = 25000.0
#: Height of the bump above the uniform field [nT] (the variant reading is 25,000 nT).
SYNTHETIC_AMPLITUDE_NT = 1000.0
#: Spatial standard deviation of the bump [m].
SYNTHETIC_SIGMA_M = 1.0
#: Extent of the synthetic map along x and y [m] (about the UF lab's size).
SYNTHETIC_X_RANGE = (0.0, 6.0)
SYNTHETIC_Y_RANGE = (0.0, 4.5)
#: Grid spacing of the synthetic map [m].
SYNTHETIC_RESOLUTION_M = 0.05

# ---------------------------------------------------------------------------- models, planner
#: Angular velocities of the six actions [deg/s].
PAPER_OMEGAS_DEG = (-25.0, -15.0, -5.0, 5.0, 15.0, 25.0)
#: Time step [s] (10 Hz).
PAPER_DT = 0.1
#: Motion-noise standard deviations (x [m], y [m], theta [rad]).
PAPER_MOTION_STD = (0.01, 0.01, math.radians(0.15))
#: Magnetometer noise standard deviation [nT].
PAPER_SIGMA_NT = 150.0

#: Largest particle count for which ``entropy_method="auto"`` sums every pair (the exact dense
#: kernel); above it the error-bounded truncated kernel is used.
DENSE_MAX_N = 500

#: Defaults of every keyword parameter of :func:`magnav.sim.episode.run_episode` (the paper's
#: values; the inferred ones are marked in :data:`EPISODE_PROVENANCE`).
PAPER_DEFAULTS: dict[str, Any] = {
    "n_particles": 250,
    "n_hypotheses": 30,
    "horizon": 10,
    "v": 0.2,
    "omegas_deg": PAPER_OMEGAS_DEG,
    "alpha": 0.9,
    "w_d": 1.0 / 500.0,
    "distance_unit": "mm",
    "dt": PAPER_DT,
    "motion_std": PAPER_MOTION_STD,
    "sigma": PAPER_SIGMA_NT,
    "init_std": (0.1, 0.1, math.radians(5.0)),
    "resample_threshold": 0.5,
    "resampling": "systematic",
    "roughening": 0.0,
    "goal_tolerance": 0.15,
    "eer_update": "horizon_end",
    "eer_weighting": "corrected",
    "eer_reference": "predicted",
    "hypothesis_noise": False,
    "stop_on": "estimate",
    "arrival_confidence": 0.95,
    "terminal_speeds": (1.0, 0.5, 0.25),
    "terminal_radius": None,
    "entropy_method": "auto",
    "backend": "auto",
    "planner": "eer",
    "planner_weight": None,
    # the filter's robust options (magnav.estimation.robust), off: the paper's plain Gaussian filter
    "outlier_prob": 0.0,
    "outlier_range": 1.0e5,
    "gate_sigma": None,
    "on_missing": "raise",
    "recovery_alphas": None,
    "recovery_min": 0.5,
    "recovery_std": (0.5, 0.5, math.radians(10.0)),
    "bias_model": None,
    "fogm_sigma": 300.0,
    "fogm_tau": 600.0,
    "kld_epsilon": 0.05,
    "kld_z": 2.326,
    "kld_bin": (0.25, 0.25, math.radians(20.0)),
}

#: The robust filter preset: ``run_episode(..., **ROBUST_DEFAULTS)`` (and the lab pipeline for
#: real logs). Provenance: :data:`ROBUST_PROVENANCE`.
ROBUST_DEFAULTS: MappingProxyType = MappingProxyType({
    "outlier_prob": 0.05,
    "outlier_range": 1.0e5,
    "gate_sigma": 6.0,
    "on_missing": "predict",
    "recovery_alphas": (0.01, 0.3),
    "recovery_min": 0.5,
    "recovery_std": (0.5, 0.5, math.radians(10.0)),
})

_CORR = "docs/corrections.md"
#: Where every key of :data:`PAPER_DEFAULTS` comes from.
EPISODE_PROVENANCE: MappingProxyType = MappingProxyType({
    "n_particles": "paper, Sec. IV (N = 250 particles)",
    "n_hypotheses": "paper, Sec. IV (M = 30 EER particles)",
    "horizon": "paper, Sec. IV ('10 time steps ahead'; held action, inferred reading: "
               f"{_CORR}#future-entropy-indices)",
    "v": "paper, Sec. IV (V = 0.2 m/s)",
    "omegas_deg": "paper, Sec. IV (omega_j in {-25, -15, -5, 5, 15, 25} deg/s)",
    "alpha": "paper, Sec. IV (alpha = 0.9 in the cost, eq. cost_function)",
    "w_d": "paper, Sec. IV (w_d = 1/500)",
    "distance_unit": "inferred: with metres the distance term is 10-500x smaller than the EER "
                     "term and every w_h >= 0.5 orbits the peak; millimetres reproduce the "
                     "paper's gradual bending",
    "dt": "paper, Sec. IV (10 Hz)",
    "motion_std": "paper, Sec. IV (0.01 m, 0.01 m, 0.15 deg)",
    "sigma": "paper, Sec. IV (150 nT)",
    "init_std": "inferred: the paper gives no initial belief; a Gaussian of 0.1 m, 0.1 m, "
                "5 deg around the start",
    "resample_threshold": "paper, Sec. IV (resampling threshold N/2)",
    "resampling": "inferred: the paper does not name the scheme; systematic (low variance)",
    "roughening": "implementation choice: 0, the paper's filter; K > 0 jitters the particles "
                  "after each resampling (Gordon et al. 1993), which the confident-arrival "
                  "benchmark uses (K = 0.1) so that a sharp reading does not leave an "
                  "overconfident set of copies (magnav.estimation.resampling.roughen)",
    "goal_tolerance": "inferred: the paper gives no stopping rule; 0.15 m",
    "eer_update": "inferred: one hypothetical measurement at the horizon end "
                  f"({_CORR}#future-entropy-indices)",
    "eer_weighting": f"corrected: 1/M average over hypotheses ({_CORR}#eer-weighting)",
    "eer_reference": "inferred: H_ref is the Boers entropy of the same M-particle set without a "
                     f"measurement, so EER <= log2 M ({_CORR}#eer-weighting)",
    "hypothesis_noise": "inferred: noise-free hypothesised readings z_h = m(x_h)",
    "stop_on": "inferred: the robot stops when its estimate is within the tolerance (it does "
               "not know the truth); 'confident' stops only when the belief's probability of "
               "being within the tolerance reaches arrival_confidence (magnav.sim.stopping)",
    "arrival_confidence": "implementation choice: 0.95, the belief's probability of being "
                          "within goal_tolerance at which stop_on='confident' declares arrival",
    "terminal_speeds": "inferred: with stop_on='confident' the terminal approach "
                       "(magnav.planning.terminal) may slow to 1/2 and 1/4 of v near the goal: "
                       "at 0.2 m/s and 25 deg/s the turn radius is 0.46 m, three times the "
                       "tolerance, so the robot could not hold the goal; at v/4 it circles the "
                       "centre at 0.115 m. Slower speeds rather than a zero-speed action: the "
                       "paper's motion noise is per 10 Hz step, so a stopped robot would still "
                       "drift in the model, and an aircraft holds a point by loitering",
    "terminal_radius": "implementation choice: None = twice the turn radius at v (0.92 m in "
                       "the lab): the distance of the estimate from the goal within which the "
                       "terminal approach takes over from the planner",
    "entropy_method": "implementation choice: exact dense kernel up to 500 particles, bounded "
                      "truncation above (magnav.estimation.predictive)",
    "backend": "implementation choice: 'auto' = the compiled 'numba' kernels "
               "on a bilinear map, else 'numpy' (the readable reference); "
               "the same decisions, numbers to 1e-9 (magnav._numba.predictive.compute_backend)",
    "planner": "paper, Sec. III-C/D (the greedy EER planner); 'straight', 'roadmap', 'receding' "
               "or a planner object: magnav.planning.base",
    "planner_weight": "implementation choice: None = each planner's own default trade-off "
                      "weight (roadmap and receding lam = 0.25); 'eer' uses w_h, 'straight' "
                      "has none",
    "outlier_prob": "implementation choice: 0, the paper's plain Gaussian likelihood "
                    "(ROBUST_DEFAULTS for the robust filter)",
    "outlier_range": "implementation choice: range R [nT] of the uniform wild-reading term "
                     "(used only when outlier_prob > 0)",
    "gate_sigma": "implementation choice: None, no evidence gate (the paper's filter)",
    "on_missing": "implementation choice: 'raise' on a NaN reading (the paper's filter)",
    "recovery_alphas": "implementation choice: None, no Augmented-MCL recovery",
    "recovery_min": "implementation choice: inject only when 1 - w_fast/w_slow > 0.5",
    "recovery_std": "implementation choice: injected particles within 0.5 m, 0.5 m, 10 deg "
                    "of the estimate",
    "bias_model": "implementation choice: None, the paper's filter (no bias state); 'fogm' "
                  "marginalises a first-order Gauss-Markov reading bias in each particle "
                  "(magnav.estimation.bias, as MagNav.jl's mpf.jl)",
    "fogm_sigma": "inferred: 300 nT, the bias's stationary and prior standard deviation at the "
                  "lab and paper scale: a user switches the bias state on because the offset "
                  "is unknown, and map or sensor offsets, a survey levelled to another datum "
                  "and a day's diurnal variation are tens to a few hundred nT; 2 sigma = 600 nT "
                  "makes those plausible without giving up the map's 1,000 nT bump",
    "fogm_tau": "inferred: 600 s (MagNav.jl's value): a run of a minute sees the bias as a "
                "random walk of sqrt(2 sigma^2 / tau) = 17 nT per sqrt(s), enough to follow a "
                "few nT/s of drift; 3600 s (the diurnal hour-scale) followed a 100 nT lab "
                "offset too slowly (1 of 6 runs left the map; math.inf, a constant offset, "
                "is accepted)",
    "kld_epsilon": "inferred: 0.05, Fox 2003's epsilon of the KL bound (AMCL: 0.01 with 0.5 m "
                   "bins)",
    "kld_z": "inferred: Fox 2003's delta = 0.01: the standard-normal quantile z_(1-delta) = "
             "2.326 (Nav2's pf_z = 0.99 is the probability where the quantile belongs, "
             "issue 4190)",
    "kld_bin": "inferred: 0.25 m, 0.25 m, 20 deg bins (AMCL's are 0.5 m, 10 deg): on the "
               "synthetic map the mean count of (50, 500) is 245 with the RMSE of a fixed 500 "
               "(0.125 against 0.129 m, 6 seeds); 0.1 m bins kept 500 throughout",
})

#: Where every value of :data:`ROBUST_DEFAULTS` comes from.
ROBUST_PROVENANCE: MappingProxyType = MappingProxyType({
    "outlier_prob": "inferred: 5 % wild readings, the order of Nav2 AMCL's z_rand = 0.05",
    "outlier_range": "inferred: 100,000 nT, about the full scale of the Earth's field",
    "gate_sigma": "inferred: a reading 6 sigma from every particle is implausible (a Gaussian "
                  "gives one in 1e9)",
    "on_missing": "inferred: a dropout is a prediction-only step",
    "recovery_alphas": "inferred: Thrun et al. 2005, Table 8.3 (alpha_slow << alpha_fast), "
                       "tuned on the fault notebook (notebooks/reliability_faults.ipynb)",
    "recovery_min": "inferred: ignore short evidence dips (one wild reading)",
    "recovery_std": "inferred: a local injection around the estimate (Thrun's uniform draw "
                    "over the map does not scale to a 7 km survey)",
})

# ---------------------------------------------------------------------------- belief planners
#: Defaults of the roadmap planner's own parameters (:class:`magnav.planning.roadmap.
#: RoadmapPlanner`); lengths in steps of v dt, so that the lattice scales with the scenario.
ROADMAP_DEFAULTS: MappingProxyType = MappingProxyType({
    "lam": 0.25,
    "objective": "integral",
    "lam_goal": 0.5,
    "replan_every": 20,
    "spacing_steps": 12.5,
    "margin_steps": 12.5,
    "corridor_steps": 15.0,
    "lookahead_steps": 20.0,
    "band": 2.0,
})
#: Defaults of the receding-horizon planner's own parameters (:class:`magnav.planning.
#: receding.RecedingPlanner`).
RECEDING_DEFAULTS: MappingProxyType = MappingProxyType({
    "lam": 0.25,
    "segments": 3,
    "segment_steps": 10,
    "objective": "integral",
    "arrival_weight_steps": 100.0,
})
#: Where every value of :data:`ROADMAP_DEFAULTS` and :data:`RECEDING_DEFAULTS` comes from.
PLANNER_PROVENANCE: MappingProxyType = MappingProxyType({
    "lam": "implementation choice: 0.25 m of path per unit of log det held over a metre, tuned "
           "on the planner benchmark so that the roadmap detours over the synthetic map's peak "
           "and still arrives (notebooks/fig11_planner_benchmark.ipynb)",
    "objective": "implementation choice: the time-integral of the log det (Prentice & Roy "
                 "2009's belief roadmap trades the covariance along the way); 'arrival' "
                 "plans for the probability of arriving within the tolerance instead",
    "arrival_weight_steps": "implementation choice: a failed arrival costs as much as 100 "
                            "steps of v dt (2 m in the lab) in the receding planner's "
                            "'arrival' objective, about the length of a second approach",
    "lam_goal": "implementation choice: weight of the goal's log det for objective='goal'",
    "replan_every": "implementation choice: a new plan every 2 s at 10 Hz",
    "spacing_steps": "implementation choice: lattice every 12.5 steps (0.25 m in the lab)",
    "margin_steps": "implementation choice: lattice 12.5 steps inside the map's border",
    "corridor_steps": "implementation choice: replan when the estimate is 15 steps off the path",
    "lookahead_steps": "implementation choice: pure pursuit 20 steps ahead (0.4 m in the lab)",
    "band": "implementation choice: labels within 2 spacings of the best expanded together",
    "segments": "implementation choice: three held segments (216 sequences, 3 s ahead)",
    "segment_steps": "implementation choice: 1 s segments at 10 Hz",
})

# ---------------------------------------------------------------------------- UF lab
#: Headings [deg] at which the UF lab floor was surveyed.
LAB_HEADINGS_DEG = (0, 90, 180, 270)
#: (xmin, xmax, ymin, ymax) of the UF lab map [m].
LAB_EXTENT = (-3.0, 3.0, -1.75, 1.75)
#: Start pose (x [m], y [m], theta [rad]) of the emulated lab runs, facing +y.
LAB_START = (-1.5, -1.0, math.pi / 2)
#: Goal (x, y) [m] of the emulated lab runs.
LAB_GOAL = (2.5, 1.0)
#: The paper's lab entropy weights (Fig. 8 a-d).
LAB_WH = (0.0, 0.5, 1.0, 5.0)
#: Planner parameters of the emulated lab runs that differ from :data:`PAPER_DEFAULTS`. With the
#: paper's w_d = 1/500 per mm every run with w_h >= 0.5 drives off the lab map: the lab field
#: has large gradients everywhere, so the EER term never vanishes and the one-step distance
#: differences between actions (about 2 mm) weigh nothing. w_d = 0.1 per mm gives the
#: behaviour the paper describes for its lab runs (w_h = 0 turns straight to the goal, larger
#: w_h detour via the peak and arrive).
LAB_PLANNER_DEFAULTS: dict[str, Any] = {"w_d": 0.1}
#: The paper's distance weight [per mm] (``PAPER_DEFAULTS["w_d"]``, 1/500).
PAPER_W_D = float(PAPER_DEFAULTS["w_d"])
#: Tolles-Lawson term set for a ground robot (well conditioned with a varying speed;
#: ``docs/corrections.md#tolles-lawson``).
CALIBRATION_TERMS = ("permanent", "induced5", "bias", "velocity")
#: Defaults of the emulated platform field and magnetometers (:class:`magnav.lab.emulator.
#: OwnshipModel`): permanent field [nT, body frame], induced matrix D [1], bias [nT], motor term
#: [nT per m/s], scalar and vector noise [nT], roll/pitch std [deg], earth-field inclination and
#: azimuth [deg].
OWNSHIP_DEFAULTS: MappingProxyType = MappingProxyType({
    "permanent": (730.0, -500.0, 250.0),
    "induced": ((-0.004, 0.0015, 0.001), (0.0015, 0.0085, -0.0005), (0.001, -0.0005, 0.003)),
    "bias": 120.0,
    "velocity": 300.0,
    "scalar_noise": 10.0,
    "vector_noise": 5.0,
    "tilt_std_deg": 0.3,
    "inclination_deg": 57.0,
    "azimuth_deg": 0.0,
})

#: Parameters of the survey-scale scenario on MagNav.jl's aeromagnetic map (``load_field(
#: "magnavjl")``, 86 km x 110 km): a small aircraft or fixed-wing drone crossing 40 km. Each
#: value's reason is in :data:`SURVEY_PROVENANCE` and ``docs/survey_preset.md``.
SURVEY_PRESET: dict[str, Any] = {
    "v": 60.0,
    "dt": 1.0,
    "omegas_deg": (-3.0, -2.0, -1.0, 1.0, 2.0, 3.0),
    "motion_std": (3.0, 3.0, math.radians(0.05)),
    "sigma": 10.0,
    "init_std": (300.0, 300.0, math.radians(2.0)),
    "goal_tolerance": 500.0,
    "w_d": 1.0 / 500.0,
    "distance_unit": "m",
    "fogm_sigma": 3.0,
    "fogm_tau": 600.0,
}
#: Start (x, y, theta) and goal (x, y) [m] of the survey scenario, in the map's local frame
#: (x east from the map's west edge, y north from its south edge).
SURVEY_START = (20000.0, 55000.0, 0.0)
SURVEY_GOAL = (60000.0, 55000.0)
__all__ += ["SURVEY_START", "SURVEY_GOAL"]
SURVEY_PROVENANCE: MappingProxyType = MappingProxyType({
    "v": "inferred: 60 m/s, the cruise speed of a light survey aircraft or a large fixed-wing "
         "drone",
    "dt": "inferred: 1 Hz updates (one reading per 60 m, about 1/15 of the map's 865 m grid)",
    "omegas_deg": "inferred: up to the standard-rate turn of 3 deg/s (turn radius about 1.1 km)",
    "motion_std": "inferred: 3 m per second of dead-reckoning (INS/air-data velocity error of "
                  "about 3 m/s) and 0.05 deg of heading drift per second",
    "sigma": "inferred: 10 nT, aeromagnetic map error plus a compensated magnetometer "
             "(sensor noise alone is below 1 nT; the map's interpolation error dominates)",
    "init_std": "inferred: 300 m and 2 deg, the position after some minutes without GNSS",
    "goal_tolerance": "inferred: 500 m, below one map cell (865 m x 1115 m)",
    "w_d": "paper's 1/500, but per metre (distance_unit 'm'): at survey scale millimetres would "
           "make the distance term dominate",
    "distance_unit": "inferred: see w_d",
    "fogm_sigma": "MagNav.jl's marginalised particle filter (mpf.jl, run_filt defaults): "
                  "fogm_sigma = 3 nT, the catch-all bias of a compensated airborne "
                  "magnetometer on a levelled survey map (used with bias_model='fogm')",
    "fogm_tau": "MagNav.jl (mpf.jl, run_filt defaults): fogm_tau = 600 s",
})

#: Provenance of every constant of this module (``name -> "paper, ..."`` or
#: ``"inferred: ..."``).
PROVENANCE: MappingProxyType = MappingProxyType({
    "PAPER_START": "inferred: the paper shows but does not give the start; (0.5, 2.25) on a "
                   "6 m x 4.5 m workspace",
    "PAPER_GOAL": "inferred: 5 m along +x from the start",
    "PAPER_PEAK": "inferred: beside the straight start-goal line, so that the paths bend "
                  "toward it as w_h grows (paper Fig. 5)",
    "SYNTHETIC_BASE_NT": "paper, Sec. IV ('a uniform value of 25,000 nT')",
    "SYNTHETIC_AMPLITUDE_NT": "inferred: the paper's 'standard deviation of 1000 nT' read as "
                              "the bump's height (variant reading 25,000 nT: "
                              "load_field('synthetic_25000'))",
    "SYNTHETIC_SIGMA_M": "inferred: 1 m spatial std, so the bump fills the paper's Fig. 4a",
    "SYNTHETIC_X_RANGE": "inferred: about the UF lab's 6 m",
    "SYNTHETIC_Y_RANGE": "inferred: 4.5 m, room for the start-goal line at y = 2.25 m",
    "SYNTHETIC_RESOLUTION_M": "inferred: 5 cm, far below the bump's 1 m scale",
    "PAPER_OMEGAS_DEG": "paper, Sec. IV",
    "PAPER_DT": "paper, Sec. IV (10 Hz)",
    "PAPER_MOTION_STD": "paper, Sec. IV",
    "PAPER_SIGMA_NT": "paper, Sec. IV",
    "PAPER_DEFAULTS": "per key: EPISODE_PROVENANCE",
    "ROBUST_DEFAULTS": "per key: ROBUST_PROVENANCE",
    "ROBUST_PROVENANCE": "this module",
    "DENSE_MAX_N": "inferred: below about 500 particles the exact dense kernel is the "
                   "fastest (make bench)",
    "EPISODE_PROVENANCE": "this module",
    "LAB_HEADINGS_DEG": "paper data: the four UF lab surveys (uf_lab/<H>_map.csv)",
    "LAB_EXTENT": "paper data: the UF lab survey grid",
    "LAB_START": "inferred: facing +y as in the paper's lab runs; the strong peak near (0, 0.7) "
                 "and the trough near (-1.3, 0.5) lie beside the start-goal line",
    "LAB_GOAL": "inferred: see LAB_START",
    "LAB_WH": "paper, Fig. 8 a-d",
    "LAB_PLANNER_DEFAULTS": "inferred: w_d = 0.1 per mm; with the paper's 1/500 every lab run "
                            "with w_h >= 0.5 leaves the map (see the comment above)",
    "PAPER_W_D": "paper, Sec. IV (w_d = 1/500)",
    "SURVEY_PRESET": "per key: SURVEY_PROVENANCE",
    "SURVEY_PROVENANCE": "this module",
    "SURVEY_START": "inferred: 40 km west-east crossing through the middle of the MagNav.jl map",
    "SURVEY_GOAL": "inferred: see SURVEY_START",
    "ROADMAP_DEFAULTS": "per key: PLANNER_PROVENANCE",
    "RECEDING_DEFAULTS": "per key: PLANNER_PROVENANCE",
    "PLANNER_PROVENANCE": "this module",
    "CALIBRATION_TERMS": "inferred: the paper's augmented TL model is collinear for a ground "
                         "robot; 3 permanent + 5 induced + bias + velocity is well conditioned "
                         f"({_CORR}#tolles-lawson)",
    "OWNSHIP_DEFAULTS": "inferred: chosen so that the emulated heading effect has the size the "
                        "four UF heading surveys show (first harmonic about 480 nT, second "
                        "about 80 nT); 57 deg inclination as in Gainesville, FL",
})
