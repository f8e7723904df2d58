"""A resumable on-disk store of sweep results: one Parquet file per run, written atomically.

Layout of a store folder ``DIR``::

    DIR/sweep.toml                      the configuration that made the store
    DIR/runs/<run key>.parquet          one row: grid values, seed, summary, status, error
    DIR/steps/run_key=<run key>/steps.parquet   the run's per-step frame (hive partition)

``pandas.read_parquet(DIR / "runs")`` reads every run as one table and
``pandas.read_parquet(DIR / "steps")`` every step (with a categorical ``run_key`` column).

Every file is first written under a hidden temporary name (``.<name>.<pid>.tmp``, which
pyarrow's dataset reader skips) in the same folder, flushed to disk, then renamed with
:func:`os.replace`, which is atomic on POSIX: a sweep killed at any moment (even by SIGKILL)
leaves whole files only. A run counts as stored once its ``runs/`` file exists; its steps file
is written before it, so a stored run always has its steps (when steps are kept).

The run key is a readable prefix of the run's parameters plus the first 12 hex digits of the
SHA-256 of their canonical JSON (sorted keys, integral floats written as integers), so it
depends on the parameter values only, never on the order in which runs complete.

This module does not import :mod:`magnav.sim.episode` (which imports it).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["SweepStore", "run_key", "canonical", "canonical_json", "config_hash", "to_toml",
           "normalize_values", "STATUS_OK", "STATUS_FAILED"]

STATUS_OK = "ok"
STATUS_FAILED = "failed"
_RUNS, _STEPS, _CONFIG = "runs", "steps", "sweep.toml"


def canonical(value):
    """``value`` as plain JSON-able Python: numpy scalars and arrays, tuples and ranges become
    int / float / list; a float with an integral value becomes an int (so ``1.0`` and ``1``
    name the same run); mappings get string keys.

    Raises
    ------
    ValueError
        A non-finite float (NaN or inf has no canonical JSON form).
    TypeError
        A value of another type (e.g. an object).
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"cannot key a non-finite value {v!r}")
        return int(v) if v.is_integer() else v
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, range, np.ndarray)):
        return [canonical(v) for v in value]
    if value is None:
        return None
    raise TypeError(f"cannot store a value of type {type(value).__name__}: {value!r}")


def canonical_json(value) -> str:
    """Canonical JSON text of ``value`` (:func:`canonical`, sorted keys, no spaces)."""
    return json.dumps(canonical(value), sort_keys=True, separators=(",", ":"))


def config_hash(value) -> str:
    """SHA-256 (hex) of :func:`canonical_json` of ``value``."""
    return hashlib.sha256(canonical_json(value).encode()).hexdigest()


def run_key(params: Mapping) -> str:
    """The key of one run from its parameter values (grid values and seed).

    ``"<prefix>-<hash>"``: the prefix joins ``name`` + value of each scalar parameter in sorted
    order (characters other than ``[A-Za-z0-9.-]`` replaced by ``_``, at most 60 characters);
    the hash is the first 12 hex digits of :func:`config_hash` of ``params``, which alone
    identifies the run. Example: ``{"w_h": 0.5, "seed": 3}`` -> ``"seed3_w_h0.5-<hash>"``.
    """
    if not params:
        raise ValueError("params must name at least one parameter; got an empty mapping")
    flat = canonical(params)
    parts = [f"{k}{v}" for k, v in sorted(flat.items()) if not isinstance(v, (list, dict))]
    prefix = re.sub(r"[^A-Za-z0-9.\-]", "_", "_".join(parts) or "run")[:60]
    if not prefix[0].isalnum():  # pyarrow skips files whose name starts with '.' or '_'
        prefix = "r" + prefix
    return f"{prefix}-{config_hash(flat)[:12]}"


def normalize_values(values: Iterable) -> list:
    """The values of one grid parameter with one Parquet type: a mix of ints and floats (not
    bools) becomes all floats, so that every run file of a store has the same column types."""
    vals = list(values)
    nums = [v for v in vals if isinstance(v, (int, float, np.integer, np.floating))
            and not isinstance(v, (bool, np.bool_))]
    if nums and len(nums) == len(vals) and any(isinstance(v, (float, np.floating))
                                               for v in nums):
        return [float(v) for v in vals]
    return vals


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def to_toml(config: Mapping) -> str:
    """TOML text of a two-level mapping ``{table: {key: value}}`` (values: bool, int, float,
    str and nested lists of them; None values are left out, as TOML has no null)."""
    lines = []
    for table, body in canonical(config).items():
        if not isinstance(body, dict):
            raise TypeError(f"config entry {table!r} must be a table; got {body!r}")
        lines.append(f"[{table}]")
        lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in body.items() if v is not None]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _drop_none(value):
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    return value


def _atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename the file to ``path`` (same folder, atomic)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


class SweepStore:
    """A folder of sweep results (module docstring: layout, atomic writes, run keys).

    Parameters
    ----------
    root : path
        The store folder; created on :meth:`open_config`.
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.runs_dir = self.root / _RUNS
        self.steps_dir = self.root / _STEPS
        self.config_path = self.root / _CONFIG

    def __repr__(self) -> str:
        return f"SweepStore({str(self.root)!r})"

    # -- configuration ------------------------------------------------------------------------
    def read_config(self) -> dict | None:
        """The parsed ``sweep.toml``, or None when the store has none yet."""
        if not self.config_path.is_file():
            return None
        with open(self.config_path, "rb") as fh:
            return tomllib.load(fh)

    def open_config(self, config: Mapping) -> bool:
        """Write ``config`` to ``sweep.toml`` in a new store, or check it against the stored one.

        The comparison is canonical (parsed TOML against :func:`canonical` of ``config``,
        None values left out): key order, formatting and ``1`` vs ``1.0`` do not matter.
        Leftover temporary files of a killed sweep are removed. Returns True when the store
        was new.

        Raises
        ------
        ValueError
            The store was made by a different configuration (the message names the first
            differing entry).
        """
        mine = _drop_none(canonical(config))
        stored = self.read_config()
        if stored is None:
            text = to_toml(mine)
            _atomic_write(self.config_path, lambda p: p.write_text(text))
            self.runs_dir.mkdir(parents=True, exist_ok=True)
            return True
        stored = canonical(stored)
        if stored != mine:
            raise ValueError(f"store {str(self.root)!r} was made by a different configuration "
                             f"({_first_difference(stored, mine)}); use a new --store folder")
        for tmp in self.root.rglob(".*.tmp"):
            tmp.unlink()
        return False

    # -- keys ---------------------------------------------------------------------------------
    def run_path(self, key: str) -> Path:
        return self.runs_dir / f"{key}.parquet"

    def steps_path(self, key: str) -> Path:
        return self.steps_dir / f"run_key={key}" / "steps.parquet"

    def stored_keys(self) -> set[str]:
        """Keys of every run with a ``runs/`` file (ok or failed)."""
        if not self.runs_dir.is_dir():
            return set()
        return {p.stem for p in self.runs_dir.glob("*.parquet") if not p.name.startswith(".")}

    def failed_keys(self) -> set[str]:
        """Keys of the stored runs whose status is ``"failed"``."""
        if not self.stored_keys():
            return set()
        t = pd.read_parquet(self.runs_dir, columns=["run_key", "status"])
        return set(t.run_key[t.status == STATUS_FAILED])

    # -- writing ------------------------------------------------------------------------------
    def write_run(self, key: str, row: Mapping, steps: pd.DataFrame | None = None) -> None:
        """Store one run: ``steps`` (if given) then its one-row ``runs/`` file, each atomically.

        ``row`` must hold ``status`` (``"ok"`` or ``"failed"``) and ``error`` (``""`` when
        ok); a ``run_key`` column is added. A run already stored is replaced (retry).
        """
        if row.get("status") not in (STATUS_OK, STATUS_FAILED):
            raise ValueError(f"row status must be {STATUS_OK!r} or {STATUS_FAILED!r}; got "
                             f"{row.get('status')!r}")
        if not isinstance(row.get("error"), str):
            raise ValueError(f"row error must be a str ('' when ok); got {row.get('error')!r}")
        if steps is not None:
            path = self.steps_path(key)
            _atomic_write(path, lambda p: steps.to_parquet(p, engine="pyarrow", index=False))
        elif self.steps_path(key).exists():  # a failed retry must not keep stale steps
            self.steps_path(key).unlink()
        frame = pd.DataFrame([{**row, "run_key": key}])
        _atomic_write(self.run_path(key),
                      lambda p: frame.to_parquet(p, engine="pyarrow", index=False))

    # -- reading ------------------------------------------------------------------------------
    def read_runs(self, keys: Iterable[str] | None = None) -> pd.DataFrame:
        """The runs table; with ``keys``, those runs in that order (each must be stored)."""
        if keys is None:
            return pd.read_parquet(self.runs_dir)
        keys = list(keys)
        missing = [k for k in keys if not self.run_path(k).is_file()]
        if missing:
            raise KeyError(f"{len(missing)} run(s) not stored, e.g. {missing[0]!r}")
        if not keys:
            return pd.DataFrame()
        return pd.concat([pd.read_parquet(self.run_path(k)) for k in keys], ignore_index=True)

    def read_steps(self, keys: Iterable[str]) -> pd.DataFrame:
        """The per-step frames of ``keys``, concatenated in that order (without ``run_key``)."""
        frames = [pd.read_parquet(self.steps_path(k)) for k in keys]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _first_difference(a: dict, b: dict, where: str = "") -> str:
    for k in sorted(set(a) | set(b)):
        name = f"{where}.{k}" if where else k
        if k not in a:
            return f"{name} is new"
        if k not in b:
            return f"{name} is missing"
        if isinstance(a[k], dict) and isinstance(b[k], dict):
            if a[k] != b[k]:
                return _first_difference(a[k], b[k], name)
        elif a[k] != b[k]:
            return f"{name}: stored {a[k]!r}, now {b[k]!r}"
    return "no difference"
