"""Lab log schema: validated loading and writing of robot logs (mocap, commands, magnetometers).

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

:func:`load_log` validates and raises :class:`ValueError` naming the column and/or row of the
first problem; it never drops or repairs rows silently. :func:`write_log` writes CSV with a
commented (``#``) header giving the units and optional metadata, which :func:`load_log`
reads back into ``df.attrs``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["REQUIRED_COLUMNS", "OPTIONAL_COLUMNS", "FIGURE_LOG_COLUMNS", "UNITS", "DESCRIPTIONS",
           "SCHEMA_VERSION",
           "FIELD_RANGE_NT", "load_log", "write_log", "read_log_metadata"]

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

def _field_unit_hint(median: float) -> str:
    if median == 0:
        return "the readings are all zero"
    if median < 1e-2:
        return "this looks like tesla: multiply by 1e9 to get nT"
    if median < 1e1:
        return "this looks like gauss: multiply by 1e5 to get nT"
    if median < FIELD_RANGE_NT[0]:
        return "this looks like microtesla (uT): multiply by 1000 to get nT"
    return "this looks like picotesla (pT): divide by 1000 to get nT"


def read_log_metadata(path: str | Path) -> dict[str, Any]:
    """Metadata of a log written by :func:`write_log`: the ``# key: value`` header lines.

    Values are JSON-decoded where possible. Unit lines (``# column [unit]: ...``) are skipped.
    """
    meta: dict[str, Any] = {}
    with open(path) as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            body = line[1:].strip()
            if body.startswith("meta "):
                key, _, val = body[5:].partition(":")
                val = val.strip()
                try:
                    meta[key.strip()] = json.loads(val)
                except json.JSONDecodeError:
                    meta[key.strip()] = val
    return meta


def load_log(path_or_df: str | Path | pd.DataFrame, *,
             column_map: Mapping[str, str] | None = None, time_unit: str = "s",
             zero_time: bool = False, required: Sequence[str] = REQUIRED_COLUMNS,
             check_units: bool = True, max_position_m: float = 100.0,
             max_omega: float = 2.0 * math.pi, max_speed: float = 5.0) -> pd.DataFrame:
    """Load and validate a lab log (CSV path or DataFrame) against the schema.

    Parameters
    ----------
    path_or_df : str, pathlib.Path or pandas.DataFrame
        A CSV file (``#`` lines are comments; those written by :func:`write_log` become
        ``df.attrs``) or a frame (copied, never modified).
    column_map : mapping, optional
        Renames applied first, ``{source column: schema column}``, e.g. for a ROS-bag CSV
        export ``{"field.header.stamp": "t", "/odom/pose/x": "x", ...}``.
    time_unit : {"s", "ns"}
        Unit of ``t`` in the input; ``"ns"`` (ROS stamps) is converted to seconds.
    zero_time : bool
        Subtract the first time stamp (useful for epoch stamps).
    required : sequence of str
        Columns that must be present and finite (default :data:`REQUIRED_COLUMNS`).
    check_units : bool
        Order-of-magnitude unit checks (fields in nT, angles in rad, positions in m, rates in
        rad/s, time in s).
    max_position_m : float
        Largest plausible ``|x|``, ``|y|`` [m]; beyond it the positions are taken to be mm.
    max_omega : float
        Largest plausible ``|omega_cmd|`` [rad/s]; beyond it deg/s is suspected.
    max_speed : float
        Largest plausible ``|v_cmd|`` [m/s]; beyond it mm/s or cm/s is suspected.

    Returns
    -------
    pandas.DataFrame
        Required columns first (in :data:`REQUIRED_COLUMNS` order), then the documented
        optional ones present, then any other column, all rows kept, index 0..n-1;
        ``attrs`` holds the file's metadata plus ``"source"`` and ``"units"``.

    Raises
    ------
    ValueError
        A missing column (named), a non-numeric value (column and row), a NaN/inf value in a
        required column (column and first row), time not strictly increasing (the row), an
        implausible unit (column, observed magnitude and the likely unit), an unknown
        ``time_unit``, an empty log, or a ``column_map`` that produces duplicate columns.
    FileNotFoundError
        The path does not exist.
    """
    if time_unit not in ("s", "ns"):
        raise ValueError(f"time_unit must be 's' or 'ns', got {time_unit!r}")
    meta: dict[str, Any] = {}
    if isinstance(path_or_df, pd.DataFrame):
        df = path_or_df.copy()
        meta.update(path_or_df.attrs)
        source = "DataFrame"
    else:
        path = Path(path_or_df)
        if not path.is_file():
            raise FileNotFoundError(f"log file {path} does not exist")
        meta.update(read_log_metadata(path))
        if path.stat().st_size == 0:
            raise ValueError(f"log file {path} is empty (0 bytes)")
        try:
            df = pd.read_csv(path, comment="#", skipinitialspace=True)
        except pd.errors.EmptyDataError as exc:
            raise ValueError(f"log file {path} has no columns (only comments or blank "
                             "lines)") from exc
        except pd.errors.ParserError as exc:
            raise ValueError(f"log file {path} is not a valid CSV: {exc}") from exc
        source = str(path)
    df.columns = [str(c).strip() for c in df.columns]
    if column_map:
        unknown = [k for k in column_map if k not in df.columns]
        if unknown:
            raise ValueError(f"column_map names column(s) {unknown} that are not in the log "
                             f"({source}); its columns are {list(df.columns)}")
        df = df.rename(columns=dict(column_map))
    dup = df.columns[df.columns.duplicated()].tolist()
    if dup:
        raise ValueError(f"duplicate column(s) {dup} in {source} (after column_map)")
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise ValueError(f"log {source} is missing required column(s) {missing} "
                         f"(expected {list(required)}; found {list(df.columns)}); use "
                         "column_map={'your_name': 'schema_name'} to rename")
    if len(df) == 0:
        raise ValueError(f"log {source} has no rows")
    df = df.reset_index(drop=True)

    documented = [c for c in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS) if c in df.columns]
    t_int = None  # integer nanosecond stamps: subtract in int64 before going to float
    if time_unit == "ns" and "t" in df and pd.api.types.is_integer_dtype(df["t"]):
        t_int = df["t"].to_numpy(dtype=np.int64)
    for c in documented:
        if df[c].dtype == bool:
            df[c] = df[c].astype(int)
        num = pd.to_numeric(df[c], errors="coerce")
        bad = num.isna() & df[c].notna()
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise ValueError(f"column '{c}' has a non-numeric value {df[c].iloc[i]!r} at row "
                             f"{i} (0-based data row) in {source}")
        df[c] = num.astype(float)
    for c in required:
        vals = df[c].to_numpy(dtype=float)
        bad = ~np.isfinite(vals)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"column '{c}' has {int(bad.sum())} NaN/inf value(s), first at "
                             f"row {i} (0-based data row) in {source}; readings are not "
                             "dropped or interpolated silently: clean the log first")

    if "t" in df:
        t = df["t"].to_numpy(dtype=float)
        if check_units and time_unit == "s" and np.nanmedian(np.abs(t)) > 1e15:
            raise ValueError(f"column 't' has magnitude {np.nanmedian(np.abs(t)):.3g}: this "
                             "looks like nanosecond (ROS) stamps; pass time_unit='ns'")
        if time_unit == "ns":
            rel = (t_int - t_int[0]).astype(float) if t_int is not None else t - t[0]
            t = rel * 1e-9 + (0.0 if zero_time else float(t[0]) * 1e-9)
        elif zero_time:
            t = t - t[0]
        df["t"] = t
        dt = np.diff(t)
        if check_units and dt.size and np.nanmedian(dt) > 60.0:
            raise ValueError(f"column 't': the median time step is {np.nanmedian(dt):.3g} s in "
                             f"{source}; this looks like milliseconds (a robot log has steps of "
                             "about 0.1 s): convert t to seconds, or pass check_units=False")
        bad = np.flatnonzero(~(dt > 0))
        if bad.size:
            i = int(bad[0]) + 1
            raise ValueError(f"time 't' is not strictly increasing at row {i} (0-based data "
                             f"row): t[{i - 1}] = {t[i - 1]:.10g}, t[{i}] = {t[i]:.10g} in "
                             f"{source} "
                             f"({bad.size} such row(s)); sort or de-duplicate the log")

    if check_units:
        _check_units(df, source, max_position_m, max_omega, max_speed)

    extra = [c for c in df.columns if c not in documented]
    ordered = [c for c in REQUIRED_COLUMNS if c in df.columns]
    ordered += [c for c in OPTIONAL_COLUMNS if c in df.columns] + extra
    out = df[ordered].copy()
    out.attrs.update(meta)
    out.attrs["source"] = source
    out.attrs["units"] = {c: UNITS[c] for c in ordered if c in UNITS}
    return out


def _check_units(df: pd.DataFrame, source: str, max_pos: float, max_omega: float,
                 max_speed: float) -> None:
    lo, hi = FIELD_RANGE_NT
    if "bt" in df:
        med = float(np.nanmedian(np.abs(df["bt"].to_numpy(dtype=float))))
        if not lo <= med <= hi:
            raise ValueError(f"column 'bt' has median |B| = {med:.4g}, outside the plausible "
                             f"[{lo:.0e}, {hi:.0e}] nT: {_field_unit_hint(med)} (in {source})")
    if all(c in df for c in ("bx", "by", "bz")):
        b = df[["bx", "by", "bz"]].to_numpy(dtype=float)
        med = float(np.nanmedian(np.linalg.norm(b, axis=1)))
        if not lo <= med <= hi:
            raise ValueError(f"columns 'bx', 'by', 'bz' have median |B| = {med:.4g}, outside "
                             f"the plausible [{lo:.0e}, {hi:.0e}] nT: {_field_unit_hint(med)} "
                             f"(in {source})")
    eps = 1e-6
    for c in ("theta", "theta_est"):
        if c in df:
            a = np.abs(df[c].to_numpy(dtype=float))
            if np.any(a > 2 * math.pi + eps):
                i = int(np.nanargmax(a))
                raise ValueError(f"column '{c}' reaches |{c}| = {a[i]:.4g} at row {i}, more "
                                 "than 2 pi: this looks like degrees; convert with "
                                 f"numpy.deg2rad (in {source})")
    for c in ("x", "y", "x_est", "y_est"):
        if c in df:
            a = np.abs(df[c].to_numpy(dtype=float))
            if np.any(a > max_pos):
                i = int(np.nanargmax(a))
                raise ValueError(f"column '{c}' reaches |{c}| = {a[i]:.4g} at row {i}, more "
                                 f"than {max_pos:g} m: this looks like millimetres; divide by "
                                 f"1000 (or raise max_position_m) (in {source})")
    if "omega_cmd" in df:
        a = np.abs(df["omega_cmd"].to_numpy(dtype=float))
        if np.any(a > max_omega):
            i = int(np.argmax(a))
            raise ValueError(f"column 'omega_cmd' reaches {a[i]:.4g} at row {i}, more than "
                             f"{max_omega:.3g} rad/s: this looks like deg/s; convert with "
                             f"numpy.deg2rad (in {source})")
    if "v_cmd" in df:
        a = np.abs(df["v_cmd"].to_numpy(dtype=float))
        if np.any(a > max_speed):
            i = int(np.argmax(a))
            raise ValueError(f"column 'v_cmd' reaches {a[i]:.4g} at row {i}, more than "
                             f"{max_speed:g} m/s: this looks like mm/s or cm/s (in {source})")


def write_log(df: pd.DataFrame, path: str | Path, *,
              metadata: Mapping[str, Any] | None = None, float_format: str = "%.10g") -> Path:
    """Write a log as CSV with a commented header of units and metadata.

    The header lines are ``# magnav-lab-log/1``, one ``# <column> [<unit>]: <meaning>`` line
    per documented column present, and one ``# meta <key>: <json>`` line per metadata entry
    (``df.attrs`` entries that are JSON-serialisable, updated with ``metadata``). Then the
    CSV itself (header row + data, no index). Columns are written in the order of ``df``.

    Parameters
    ----------
    df : pandas.DataFrame
        The log; validated with :func:`load_log` first (so an invalid log is not written).
    path : str or pathlib.Path
        Output file (parent folders created).
    metadata : mapping, optional
        Extra metadata (e.g. ``{"emulated": True, "seed": 0}``).
    float_format : str
        printf format of floats (10 significant digits: round trips to about 1e-10).

    Returns
    -------
    pathlib.Path
    """
    load_log(df)  # validate
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta: dict[str, Any] = {}
    for k, v in {**df.attrs, **(metadata or {})}.items():
        if k in ("source", "units"):
            continue
        try:
            meta[str(k)] = json.dumps(_jsonable(v))
        except (TypeError, ValueError):
            continue
    lines = [f"# {SCHEMA_VERSION}"]
    for c in df.columns:
        if c in UNITS:
            lines.append(f"# {c} [{UNITS[c]}]: {DESCRIPTIONS[c]}")
    lines += [f"# meta {k}: {v}" for k, v in meta.items()]
    frame = df.copy()
    for c in frame.columns:
        if frame[c].dtype == bool:
            frame[c] = frame[c].astype(int)
    with open(path, "w", newline="") as fh:
        fh.write("\n".join(lines) + "\n")
        frame.to_csv(fh, index=False, float_format=float_format, lineterminator="\n")
    return path


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v
