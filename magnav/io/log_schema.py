"""The lab log schema: the columns of a robot log (mocap, commands, magnetometers) and their units.

One row per sample (10 Hz in the paper's experiment). Required columns
(:data:`REQUIRED_COLUMNS`, units in :data:`UNITS`):

======================  ========  ========================================================
column                  unit      meaning
======================  ========  ========================================================
``t``                   s         time, strictly increasing
``x``, ``y``            m         motion-capture (ground-truth) position
``theta``               rad       motion-capture heading, in (-pi, pi] (any value with
                                  ``|theta| <= 2 pi`` is accepted)
``v_cmd``               m/s       commanded linear velocity
``omega_cmd``           rad/s     commanded angular velocity
``bt``                  nT        scalar (total-field) magnetometer, raw
``bx``, ``by``, ``bz``  nT        vector magnetometer, body frame, raw
======================  ========  ========================================================

Optional columns (:data:`OPTIONAL_COLUMNS`), present when the run was online or emulated: the
filter estimate ``x_est, y_est`` [m], ``theta_est`` [rad]; its covariance ``cov_xx, cov_xy,
cov_yy`` [m^2], ``cov_tt`` [rad^2], ``det_cov`` [m^4] (2x2 position block); ``entropy`` (Boers
estimate before resampling, bits); ``entropy_printed`` (the paper's printed, uncorrected
estimator of the same step, bits; it grows like N log N and jumps after resampling, ablation
only); ``eer`` (expected entropy reduction of the chosen action, bits); ``ess`` (effective
sample size); ``resampled`` and ``update_skipped`` (0/1); ``bt_comp`` (Tolles-Lawson-compensated
scalar reading fed to the filter, nT); ``be_ref`` (map value at the mocap pose, nT); ``step``;
``err`` (position error of the estimate, m). Optional columns may hold NaN (e.g. the entropy
before the first update); required ones may not. Any further column is kept as it is.

Reading and writing logs against this schema: :mod:`magnav.io.logs`.
"""

from __future__ import annotations

__all__ = ["REQUIRED_COLUMNS", "OPTIONAL_COLUMNS", "FIGURE_LOG_COLUMNS", "UNITS", "DESCRIPTIONS",
           "SCHEMA_VERSION", "FIELD_RANGE_NT"]

SCHEMA_VERSION = "magnav-lab-log/1"

#: Columns every log must have, in this order.
REQUIRED_COLUMNS: tuple[str, ...] = ("t", "x", "y", "theta", "v_cmd", "omega_cmd", "bt", "bx",
                                     "by", "bz")

#: Columns with a documented meaning that a log may have (online filter/planner outputs etc.).
OPTIONAL_COLUMNS: tuple[str, ...] = ("step", "x_est", "y_est", "theta_est", "cov_xx", "cov_xy",
                                     "cov_yy", "cov_tt", "det_cov", "entropy", "entropy_printed",
                                     "eer", "ess",
                                     "resampled", "update_skipped", "bt_comp", "be_ref", "err")
#: Columns a log needs for the Fig. 8/9 notebook: the required ones plus the online filter's
#: outputs (estimate, covariance, both entropy estimates, resampling flags).
FIGURE_LOG_COLUMNS = REQUIRED_COLUMNS + ("x_est", "y_est", "cov_xx", "cov_xy", "cov_yy",
                                         "det_cov", "entropy", "entropy_printed", "resampled")

#: Unit of every documented column ("1" = dimensionless, "bool" = 0/1).
UNITS: dict[str, str] = {
    "t": "s", "x": "m", "y": "m", "theta": "rad", "v_cmd": "m/s", "omega_cmd": "rad/s",
    "bt": "nT", "bx": "nT", "by": "nT", "bz": "nT",
    "step": "1", "x_est": "m", "y_est": "m", "theta_est": "rad", "cov_xx": "m^2",
    "cov_xy": "m^2", "cov_yy": "m^2", "cov_tt": "rad^2", "det_cov": "m^4", "entropy": "bit",
    "entropy_printed": "bit",
    "eer": "bit", "ess": "1", "resampled": "bool", "update_skipped": "bool", "bt_comp": "nT",
    "be_ref": "nT", "err": "m",
}

#: One-line meaning of every documented column.
DESCRIPTIONS: dict[str, str] = {
    "t": "time", "x": "mocap x", "y": "mocap y", "theta": "mocap heading",
    "v_cmd": "commanded linear velocity", "omega_cmd": "commanded angular velocity",
    "bt": "scalar magnetometer (raw)", "bx": "vector magnetometer x (body)",
    "by": "vector magnetometer y (body)", "bz": "vector magnetometer z (body)",
    "step": "filter step index", "x_est": "estimate x", "y_est": "estimate y",
    "theta_est": "estimate heading (circular mean)", "cov_xx": "covariance xx",
    "cov_xy": "covariance xy", "cov_yy": "covariance yy", "cov_tt": "covariance theta-theta",
    "det_cov": "det of 2x2 position covariance", "entropy": "Boers entropy before resampling",
    "entropy_printed": "paper's printed (uncorrected) entropy estimator, before resampling",
    "eer": "EER of the chosen action", "ess": "effective sample size",
    "resampled": "resampled at this step", "update_skipped": "measurement update skipped",
    "bt_comp": "TL-compensated scalar reading (filter input)",
    "be_ref": "map value at the mocap pose", "err": "position error of the estimate",
}

#: Plausible range of a magnetic field magnitude in nT (earth field ~25,000-65,000 nT; indoor
#: anomalies stay well inside this). A median outside it means another unit.
FIELD_RANGE_NT = (1.0e3, 1.0e6)
