"""Interquartile-range (Tukey) outlier marking, global or causal (rolling), for logged series.

The paper removes entropy spikes (which come from resampling resetting the weights) with a
1.5 IQR rule before plotting Fig. 9a. :func:`iqr_filter` marks, never drops: the returned
series has the same length, with outliers replaced by NaN, and a boolean mask says which.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from numpy.typing import NDArray

__all__ = ["iqr_filter", "iqr_bounds"]


def iqr_bounds(values, k: float = 1.5) -> tuple[float, float]:
    """Tukey fences ``(Q1 - k IQR, Q3 + k IQR)`` of finite ``values`` (numpy's linear quantiles)."""
    a = np.asarray(values, dtype=float)
    q1, q3 = np.percentile(a, [25.0, 75.0])
    iqr = q3 - q1
    return float(q1 - k * iqr), float(q3 + k * iqr)


def iqr_filter(series, k: float = 1.5, *, rolling: int | None = None,
               min_periods: int | None = None, nan_policy: str = "raise"):
    """Mark the points outside ``[Q1 - k IQR, Q3 + k IQR]`` and set them to NaN.

    Parameters
    ----------
    series : pandas.Series or array_like (1-D)
        The values (e.g. the entropy over a run).
    k : float
        Fence multiplier (Tukey's 1.5).
    rolling : int, optional
        ``None``: quartiles of the whole series (offline use). An integer ``w``: causal
        (trailing) window; point ``i`` is judged by the quartiles of points
        ``max(0, i - w + 1) .. i`` (itself included, nothing after it), so a later value never
        changes an earlier decision (online use).
    min_periods : int, optional
        Rolling only: points with fewer than this many values in their window are never marked
        (default ``min(w, 4)``; with fewer than 4 values quartiles mean little).
    nan_policy : {"raise", "omit"}
        NaN in the input: ``"raise"`` raises :class:`ValueError` naming the first position;
        ``"omit"`` leaves NaN where they are (NaN in ``filtered``, ``False`` in ``mask``) and
        computes the quartiles from the other values.

    Returns
    -------
    (filtered, mask)
        Same kind as the input: two Series with the input's index (and name) for a Series,
        two numpy arrays otherwise. ``filtered`` is a float copy with outliers set to NaN;
        ``mask`` is boolean, ``True`` at outliers.

    Raises
    ------
    ValueError
        Not 1-D, ``k < 0``, a bad ``rolling``/``min_periods``/``nan_policy``, NaN input with
        ``nan_policy="raise"``, or infinite values.
    """
    if not (np.isfinite(k) and k >= 0):
        raise ValueError(f"k must be a finite number >= 0, got {k}")
    if nan_policy not in ("raise", "omit"):
        raise ValueError(f"nan_policy must be 'raise' or 'omit', got {nan_policy!r}")
    is_series = isinstance(series, pd.Series)
    a = np.array(series.to_numpy(dtype=float) if is_series else series, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"iqr_filter needs a 1-D series, got shape {a.shape}")
    if np.isinf(a).any():
        i = int(np.flatnonzero(np.isinf(a))[0])
        raise ValueError(f"infinite value at position {i}; iqr_filter needs finite values")
    nan = np.isnan(a)
    if nan.any() and nan_policy == "raise":
        i = int(np.flatnonzero(nan)[0])
        raise ValueError(f"{int(nan.sum())} NaN value(s) in the series, first at position {i}; "
                         "pass nan_policy='omit' to leave them as NaN (not outliers)")
    mask = np.zeros(a.size, dtype=bool)
    if rolling is None:
        finite = a[~nan]
        if finite.size:
            lo, hi = iqr_bounds(finite, k)
            mask = ~nan & ((a < lo) | (a > hi))
    else:
        w = int(rolling)
        if w != rolling or w < 2:
            raise ValueError(f"rolling must be an integer window >= 2, got {rolling}")
        mp = min(w, 4) if min_periods is None else int(min_periods)
        if not 1 <= mp <= w:
            raise ValueError(f"min_periods must be in [1, {w}], got {min_periods}")
        s = pd.Series(a)
        roll = s.rolling(w, min_periods=mp)
        q1 = roll.quantile(0.25, interpolation="linear").to_numpy()
        q3 = roll.quantile(0.75, interpolation="linear").to_numpy()
        iqr = q3 - q1
        with np.errstate(invalid="ignore"):
            mask = ~nan & np.isfinite(iqr) & ((a < q1 - k * iqr) | (a > q3 + k * iqr))
    filtered = a.copy()
    filtered[mask] = np.nan
    if is_series:
        return (pd.Series(filtered, index=series.index, name=series.name),
                pd.Series(mask, index=series.index, name=series.name))
    return filtered, _as_bool(mask)


def _as_bool(mask: NDArray) -> NDArray[np.bool_]:
    return np.asarray(mask, dtype=bool)
