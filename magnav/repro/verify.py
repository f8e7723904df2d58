"""``make verify``: compare regenerated tables with the committed ones, within a tolerance.

Every CSV of ``results/tables/`` (what ``make figures`` writes) is compared with the committed
version (``git show HEAD:<path>``, or the files of ``--reference DIR``): the same columns in the
same order, the same number of rows, text and integer cells equal, float cells equal within a
relative tolerance (:data:`DEFAULT_RTOL`, 1e-9, unless :data:`COLUMN_RTOL` states another for a
column) plus an absolute floor (:data:`ATOL` for values that are zero up to rounding, or the
column's resolution in :data:`COLUMN_ATOL` when the table rounds it to fixed decimals); NaN
equals NaN only. Each difference found is printed, one line per table and column with the worst
cell; the exit status is 1 when any table differs, 0 otherwise.

    python -m magnav.repro.verify [--tables results/tables] [--reference DIR] [--rtol 1e-9]
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["DEFAULT_RTOL", "ATOL", "COLUMN_RTOL", "COLUMN_ATOL", "compare_tables",
           "committed_table", "verify", "main"]

#: Relative tolerance of a float cell.
DEFAULT_RTOL = 1e-9
#: Absolute tolerance of a float cell (values that are zero up to rounding).
ATOL = 1e-12
#: ``{table file name: {column: relative tolerance}}`` where a column needs another one.
COLUMN_RTOL: Mapping[str, Mapping[str, float]] = {}
#: ``{table file name: {column: absolute tolerance}}`` for columns rounded to fixed decimals
#: (one unit of the last decimal, so that a value on a rounding boundary still agrees).
COLUMN_ATOL: Mapping[str, Mapping[str, float]] = {
    "tl_residuals.csv": {c: 1e-6 for c in ("raw_std_nT", "residual_std_nT",
                                           "residual_mean_nT", "injected_noise_nT",
                                           "std_vs_magnav_nT")},
}


def _is_numeric(s: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s)


def compare_tables(new: pd.DataFrame, old: pd.DataFrame, *, rtol: float = DEFAULT_RTOL,
                   atol: float = ATOL, column_rtol: Mapping[str, float] | None = None,
                   column_atol: Mapping[str, float] | None = None) -> list[str]:
    """The differences between two tables, one sentence each (empty when they agree)."""
    column_rtol = {} if column_rtol is None else column_rtol
    column_atol = {} if column_atol is None else column_atol
    if list(new.columns) != list(old.columns):
        return [f"columns differ: {list(new.columns)} vs committed {list(old.columns)}"]
    if len(new) != len(old):
        return [f"{len(new)} rows vs {len(old)} committed"]
    out = []
    for col in new.columns:
        a, b = new[col], old[col]
        if _is_numeric(a) and _is_numeric(b):
            x, y = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
            both_nan = np.isnan(x) & np.isnan(y)
            tol = column_rtol.get(col, rtol)
            floor = column_atol.get(col, atol)
            with np.errstate(invalid="ignore"):
                err = np.abs(x - y)
                bad = ~both_nan & ~(err <= floor + tol * np.abs(y))
            if bad.any():
                i = int(np.flatnonzero(bad)[np.argmax(np.where(np.isnan(err[bad]), np.inf,
                                                               err[bad]))])
                rel = err[i] / abs(y[i]) if y[i] else np.inf
                out.append(f"column {col!r}: {int(bad.sum())} cell(s) beyond rtol {tol:g} "
                           f"+ atol {floor:g}; worst row {i}: {x[i]!r} vs committed "
                           f"{y[i]!r} (relative {rel:.3g})")
        else:
            na, nb = a.isna().to_numpy(), b.isna().to_numpy()
            sa = np.where(na, "", a.astype(object).astype(str).to_numpy())
            sb = np.where(nb, "", b.astype(object).astype(str).to_numpy())
            bad = (na != nb) | (sa != sb)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                out.append(f"column {col!r}: {int(bad.sum())} cell(s) differ; first row {i}: "
                           f"{sa[i]!r} vs committed {sb[i]!r}")
    return out


def committed_table(path: Path, repo: Path) -> pd.DataFrame | None:
    """The version of ``path`` at ``HEAD`` (None when git does not track it)."""
    rel = path.resolve().relative_to(repo.resolve())
    res = subprocess.run(["git", "show", f"HEAD:{rel.as_posix()}"], cwd=repo,
                         capture_output=True)
    if res.returncode != 0:
        return None
    return pd.read_csv(io.BytesIO(res.stdout))


def verify(tables: Path, *, reference: Path | None = None, rtol: float = DEFAULT_RTOL,
           repo: Path | None = None) -> dict[str, list[str]]:
    """``{table file name: [differences]}`` for every CSV in ``tables`` (an empty list: it
    agrees), against ``reference`` (a folder) or the committed versions."""
    repo = Path.cwd() if repo is None else repo
    files = sorted(Path(tables).glob("*.csv"))
    if not files:
        raise FileNotFoundError(f"no CSV table in {tables}: run `make figures` first")
    report = {}
    for f in files:
        old = (pd.read_csv(reference / f.name) if reference is not None
               and (reference / f.name).exists() else
               None if reference is not None else committed_table(f, repo))
        if old is None:
            report[f.name] = ["not committed (a new table?)"]
            continue
        report[f.name] = compare_tables(pd.read_csv(f), old, rtol=rtol,
                                        column_rtol=COLUMN_RTOL.get(f.name),
                                        column_atol=COLUMN_ATOL.get(f.name))
    return report


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m magnav.repro.verify``; returns the exit status."""
    ap = argparse.ArgumentParser(prog="python -m magnav.repro.verify", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tables", type=Path, default=Path("results/tables"))
    ap.add_argument("--reference", type=Path, default=None,
                    help="a folder of reference tables (default: the committed ones)")
    ap.add_argument("--rtol", type=float, default=DEFAULT_RTOL)
    args = ap.parse_args(argv)
    report = verify(args.tables, reference=args.reference, rtol=args.rtol)
    n_bad = 0
    for name, diffs in report.items():
        for d in diffs:
            print(f"{name}: {d}")
        n_bad += bool(diffs)
    print(f"verify: {len(report) - n_bad} of {len(report)} tables agree within rtol "
          f"{args.rtol:g}" + (f"; {n_bad} differ" if n_bad else ""))
    return 1 if n_bad else 0


if __name__ == "__main__":
    sys.exit(main())
