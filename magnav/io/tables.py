"""The committed tables: CSV written at a stated precision that survives another CPU or BLAS.

Floating-point sums come out of another processor's BLAS or compiled kernels different in
the last one or two of their 17 significant digits. Every table under ``results/tables/`` is
therefore written with :data:`TABLE_DIGITS` significant digits (``%.10g``), far below the
Monte Carlo error of any number in it and far above that noise, so that ``make figures`` on
another machine gives the same bytes; ``make verify`` (:mod:`magnav.repro.verify`) compares
regenerated tables with the committed ones within a relative 1e-9.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

__all__ = ["TABLE_DIGITS", "write_table"]

#: Significant digits of every float in a committed table.
TABLE_DIGITS = 10


def write_table(table: pd.DataFrame, path: str | Path, *, digits: int = TABLE_DIGITS) -> Path:
    """Write ``table`` to the CSV file ``path`` (no index, ``\\n`` line ends, floats with
    ``digits`` significant digits); return the path (its folder is created)."""
    if isinstance(digits, bool) or not isinstance(digits, int) or not 1 <= digits <= 17:
        raise ValueError(f"digits must be an int in [1, 17]; got {digits!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(path, index=False, float_format=f"%.{digits}g", lineterminator="\n")
    return path
