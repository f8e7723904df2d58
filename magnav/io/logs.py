"""Lab logs: validated loading and writing of robot logs against :mod:`magnav.io.log_schema`.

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

from magnav.io.log_schema import (
    DESCRIPTIONS,
    FIELD_RANGE_NT,
    OPTIONAL_COLUMNS,
    REQUIRED_COLUMNS,
    SCHEMA_VERSION,
    UNITS,
)

__all__ = ["load_log", "write_log", "read_log_metadata"]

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
    df, meta, source = _read(path_or_df)
    df = _renamed(df, column_map, required, source)
    documented = [c for c in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS) if c in df.columns]
    t_int = None  # integer nanosecond stamps: subtract in int64 before going to float
    if time_unit == "ns" and "t" in df and pd.api.types.is_integer_dtype(df["t"]):
        t_int = df["t"].to_numpy(dtype=np.int64)
    _numeric(df, documented, required, source)
    if "t" in df:
        df["t"] = _seconds(df["t"].to_numpy(dtype=float), t_int, time_unit, zero_time,
                           check_units, source)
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


def _read(path_or_df) -> tuple[pd.DataFrame, dict[str, Any], str]:
    """``(frame, metadata, source)`` of a CSV path (comment lines read as metadata) or a copy
    of a frame."""
    meta: dict[str, Any] = {}
    if isinstance(path_or_df, pd.DataFrame):
        meta.update(path_or_df.attrs)
        return path_or_df.copy(), meta, "DataFrame"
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
    return df, meta, str(path)


def _renamed(df: pd.DataFrame, column_map: Mapping[str, str] | None, required: Sequence[str],
             source: str) -> pd.DataFrame:
    """Columns stripped and renamed by ``column_map``; no duplicates, every required one
    present, at least one row; index 0..n-1."""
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
    return df.reset_index(drop=True)


def _numeric(df: pd.DataFrame, documented: Sequence[str], required: Sequence[str],
             source: str) -> None:
    """The documented columns as floats (in place; booleans as 0/1), a non-numeric value
    refused (column and row); the required ones finite."""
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
        bad = ~np.isfinite(df[c].to_numpy(dtype=float))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"column '{c}' has {int(bad.sum())} NaN/inf value(s), first at "
                             f"row {i} (0-based data row) in {source}; readings are not "
                             "dropped or interpolated silently: clean the log first")


def _seconds(t, t_int, time_unit: str, zero_time: bool, check_units: bool,
             source: str) -> np.ndarray:
    """Time stamps [s] (from ns, zeroed on request), checked strictly increasing and, with
    ``check_units``, not in ns or ms by mistake."""
    if check_units and time_unit == "s" and np.nanmedian(np.abs(t)) > 1e15:
        raise ValueError(f"column 't' has magnitude {np.nanmedian(np.abs(t)):.3g}: this "
                         "looks like nanosecond (ROS) stamps; pass time_unit='ns'")
    if time_unit == "ns":
        rel = (t_int - t_int[0]).astype(float) if t_int is not None else t - t[0]
        t = rel * 1e-9 + (0.0 if zero_time else float(t[0]) * 1e-9)
    elif zero_time:
        t = t - t[0]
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
                         f"{source} ({bad.size} such row(s)); sort or de-duplicate the log")
    return t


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
