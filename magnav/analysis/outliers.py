"""Interquartile-range (Tukey) outlier marking, global or causal (rolling), for logged series.

The paper removes entropy spikes (which come from resampling resetting the weights) with a
1.5 IQR rule before plotting Fig. 9a. :func:`iqr_filter` marks, never drops: the returned
series has the same length, with outliers replaced by NaN, and a boolean mask says which.
:func:`iqr_outliers` and :func:`iqr_outlier_table` mark the entropy estimators of closed-loop
logs and say where the outliers sit relative to the filter's resampling steps (Fig. 9a).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from numpy.typing import NDArray

__all__ = ["iqr_filter", "iqr_bounds", "iqr_outliers", "iqr_outlier_table", "ENTROPY_ESTIMATORS"]


def iqr_bounds(values, k: float = 1.5) -> tuple[float, float]:
    """Tukey fences ``(Q1 - k IQR, Q3 + k IQR)`` of finite ``values`` (numpy's linear quantiles).

    Raises
    ------
    ValueError
        ``values`` is empty, not 1-D, or holds NaN/inf (drop them first: ``iqr_filter``
        has a ``nan_policy``).
    """
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"iqr_bounds needs a non-empty 1-D array of values; got shape "
                         f"{a.shape}")
    n_bad = int(np.count_nonzero(~np.isfinite(a)))
    if n_bad:
        raise ValueError(f"iqr_bounds: values hold {n_bad} NaN/inf of {a.size}; drop them first")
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


#: Entropy estimators of a closed-loop log for :func:`iqr_outlier_table`: name -> column.
ENTROPY_ESTIMATORS: dict[str, str] = {"corrected": "entropy", "printed": "entropy_printed"}


def iqr_outliers(df: pd.DataFrame, column: str = "entropy", *, k: float = 1.5) -> pd.DataFrame:
    r"""Per-step 1.5 IQR (Tukey) outlier marks of one entropy column of a closed-loop log.

    The fences are those of :func:`iqr_filter` over the whole run (offline),
    computed from the finite values; NaN values are left out (never outliers), and an
    infinite value (the printed estimator is ``+inf`` when a particle has zero weight) counts
    as an outlier beyond the fence on its side.

    Timing, with the filter's cycle at step k (predict from the set :math:`\{x_{k-1}, w_{k-1}\}`,
    update, entropy, then resample if ESS < N/2):

    * ``at_resampling``: ``resampled[k] = 1``; the filter resampled at the end of step k,
      *after* this entropy value was computed from the same (uneven) posterior weights
      :math:`w_k` whose ESS triggered the resampling;
    * ``after_resampling``: ``resampled[k-1] = 1``; the set propagated into step k carried
      the uniform weights 1/N that the resampling of step k-1 left.

    Both can hold (two resamplings in a row).

    Returns
    -------
    pandas.DataFrame
        Index of ``df``; ``value`` (the column), ``filtered`` (NaN at outliers), ``outlier``,
        ``high`` (above the upper fence), ``at_resampling``, ``after_resampling`` (bool);
        ``attrs["fences"] = (lo, hi)``.
    """
    v = df[column].to_numpy(dtype=float)
    inf = np.isinf(v)
    finite = np.where(inf, np.nan, v)
    filtered, mask = iqr_filter(finite, k=k, nan_policy="omit")
    mask = mask | inf
    filtered[inf] = np.nan
    ok = np.isfinite(finite)
    lo, hi = iqr_bounds(finite[ok], k) if ok.any() else (np.nan, np.nan)
    res = df["resampled"].to_numpy() > 0
    out = pd.DataFrame({"value": v, "filtered": filtered, "outlier": mask,
                        "high": mask & ((v > hi) | (v == np.inf)),
                        "at_resampling": res, "after_resampling": np.r_[False, res[:-1]]},
                       index=df.index)
    out.attrs["fences"] = (lo, hi)
    return out


def iqr_outlier_table(runs: Mapping[float, pd.DataFrame], *, k: float = 1.5,
                      estimators: Mapping[str, str] | None = None
                      ) -> tuple[pd.DataFrame, dict[tuple[str, float], pd.DataFrame]]:
    """1.5 IQR outliers of the entropy estimators of every run, and where they sit.

    Parameters
    ----------
    runs : mapping {w_h: closed-loop log}
        Frames with ``resampled`` and the estimator columns (:func:`run_lab_episode` or a
        loaded log).
    k : float
        Fence multiplier.
    estimators : mapping {name: column}, optional
        Default :data:`ENTROPY_ESTIMATORS` (the corrected Boers entropy and the paper's printed
        estimator); an estimator whose column a log lacks is skipped for that log.

    Returns
    -------
    (table, marks)
        ``table``: one row per estimator and run, columns ``estimator, w_h, n_points,
        n_outliers, n_outliers_at_resampling, n_outliers_after_resampling, n_resampled,
        column, n_outliers_high, n_outliers_at_or_after_resampling, n_outliers_elsewhere,
        fence_lo, fence_hi`` (the timing of "at" and "after" as in :func:`iqr_outliers`:
        at = the filter resampled at the end of that step, after computing the value; after =
        it resampled at the previous step). ``marks``: ``{(estimator, w_h): frame of
        iqr_outliers}``.
    """
    estimators = ENTROPY_ESTIMATORS if estimators is None else estimators
    rows, marks = [], {}
    for name, col in estimators.items():
        for w, df in runs.items():
            if col not in df:
                continue
            m = iqr_outliers(df, col, k=k)
            marks[(name, float(w))] = m
            o = m.outlier.to_numpy()
            at, after = m.at_resampling.to_numpy(), m.after_resampling.to_numpy()
            rows.append({
                "estimator": name, "w_h": float(w), "n_points": int(df[col].notna().sum()),
                "n_outliers": int(o.sum()), "n_outliers_at_resampling": int((o & at).sum()),
                "n_outliers_after_resampling": int((o & after).sum()),
                "n_resampled": int(at.sum()), "column": col,
                "n_outliers_high": int(m.high.sum()),
                "n_outliers_at_or_after_resampling": int((o & (at | after)).sum()),
                "n_outliers_elsewhere": int((o & ~at & ~after).sum()),
                "fence_lo": m.attrs["fences"][0], "fence_hi": m.attrs["fences"][1]})
    return pd.DataFrame(rows), marks
