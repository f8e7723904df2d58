r"""The Tolles-Lawson least-squares fit: band-pass, trim, ridge least squares by SVD.

The model and its design matrix are :mod:`magnav.calibration.tolles_lawson` and
:mod:`magnav.calibration.design`. As in MagNav.jl's ``create_TL_coef``: zero-phase Butterworth
filtering of every column of the design matrix A and of the target (columns of near-zero
spread, such as the bias, unfiltered), ``trim`` samples dropped at each end, then

.. math:: \min_c \|A c - y\|^2 + r \|c\|^2

as the augmented system ``[A; sqrt(r) I] c = [y; 0]`` with SVD-based least squares (LAPACK
``gelsd``; :math:`(A^\top A)^{-1}` is never formed). Ill-conditioned designs warn
(:class:`~magnav.calibration.design.TLConditioningWarning`) naming the near-collinear columns.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from magnav.calibration.design import TLConditioningWarning

__all__ = ["TLFit", "fit", "fit_details"]


@dataclass
class TLFit:
    """Result of :func:`fit_details`.

    Attributes
    ----------
    coef : ndarray, shape (p,)
        TL coefficients [nT per unit column].
    cond : float
        2-norm condition number of the (filtered, trimmed) design matrix, ``s_max / s_min``
        (``inf`` if rank deficient), before regularisation.
    cond_ridge : float
        Condition number of the ridge-augmented system, ``sqrt((s_max^2 + r) / (s_min^2 + r))``.
    singular_values : ndarray
        Singular values of the (filtered, trimmed) design matrix, descending.
    collinear_columns : list of str
        Columns carrying the near-null right-singular vectors (empty if well conditioned).
    residual_std : float
        Standard deviation [nT] of ``target - A @ coef`` over the samples used.
    n_used : int
        Number of samples used after trimming.
    rank : int
        Numerical rank of the design matrix.
    """

    coef: NDArray[np.float64]
    cond: float
    cond_ridge: float
    singular_values: NDArray[np.float64]
    collinear_columns: list[str] = field(default_factory=list)
    residual_std: float = float("nan")
    n_used: int = 0
    rank: int = 0


def _make_sos(fs: float, band: tuple[float | None, float | None], order: int) -> Any:
    lo, hi = band
    nyq = fs / 2.0
    has_lo = lo is not None and 0 < lo < nyq
    has_hi = hi is not None and 0 < hi < nyq
    if has_lo and has_hi:
        if not lo < hi:
            raise ValueError(f"band must satisfy low < high, got {band}")
        return scipy.signal.butter(order, (lo, hi), btype="bandpass", fs=fs, output="sos")
    if has_lo:
        return scipy.signal.butter(order, lo, btype="highpass", fs=fs, output="sos")
    if has_hi:
        return scipy.signal.butter(order, hi, btype="lowpass", fs=fs, output="sos")
    raise ValueError(f"band {band} has no edge inside (0, fs/2 = {nyq}); use band=None to "
                     "skip filtering")


def _bandpass(x: NDArray[np.float64], sos: Any, padlen: int | None) -> NDArray[np.float64]:
    """Zero-phase filter each column; columns of near-zero spread (e.g. the bias) unfiltered."""
    out = np.array(x, dtype=float, copy=True)
    two_d = out.ndim == 2
    cols = out if two_d else out[:, None]
    n = cols.shape[0]
    pad = padlen if padlen is None else min(padlen, n - 1)
    for j in range(cols.shape[1]):
        col = cols[:, j]
        scale = max(float(np.max(np.abs(col))), np.finfo(float).tiny)
        if np.std(col) <= 1e-10 * scale:
            continue
        cols[:, j] = scipy.signal.sosfiltfilt(sos, col, padlen=pad)
    return out


def _collinear(A: NDArray[np.float64], s: NDArray[np.float64], names: Sequence[str],
               threshold: float) -> tuple[list[str], float]:
    """Columns dominating the near-null space, and the condition number with unit columns.

    The number ``k`` of near-null directions is the count of singular values of ``A`` below
    ``s_max / threshold`` (at least 1; all missing ones if ``A`` has fewer rows than columns).
    The columns are read off the ``k`` smallest right-singular vectors of ``A`` with its
    columns scaled to unit norm, so that a small column scale (e.g. ``V`` in m/s) does not
    hide its partner: an entry counts when its magnitude is at least a quarter of the
    vector's largest.
    """
    m, p = A.shape
    norms = np.linalg.norm(A, axis=0)
    An = A / np.where(norms > 0, norms, 1.0)
    _, sn, vt = scipy.linalg.svd(An, full_matrices=True)
    k = int(np.count_nonzero(s * threshold < s[0])) + max(p - s.size, 0)
    k = min(max(k, 1), p)
    picked: set[int] = set(int(j) for j in np.flatnonzero(norms == 0))
    for row in vt[p - k:]:
        v = np.abs(row)
        picked.update(int(j) for j in np.flatnonzero(v >= 0.25 * v.max()))
    cond_scaled = float(sn[0] / sn[-1]) if sn.size == p and sn[-1] > 0 else float("inf")
    return [names[j] for j in sorted(picked)], cond_scaled


def _checked(A: ArrayLike, target: ArrayLike, ridge: float, trim: int,
             column_names: Sequence[str] | None) -> tuple[NDArray, NDArray, int, list[str]]:
    """``(A, y, trim, names)`` checked: A (n, p) and y (n,) finite, ridge >= 0, trim >= 0,
    one name per column."""
    A = np.asarray(A, dtype=float)
    y = np.asarray(target, dtype=float)
    if A.ndim != 2:
        raise ValueError(f"A must be 2-D (n, p), got shape {A.shape}")
    if y.ndim != 1:
        raise ValueError(f"target must be 1-D, got shape {y.shape}")
    n, p = A.shape
    if y.size != n:
        raise ValueError(f"target has length {y.size} but A has {n} rows")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(y))):
        raise ValueError("A and target must be finite (no NaN or inf)")
    if not (np.isfinite(ridge) and ridge >= 0):
        raise ValueError(f"ridge must be a finite number >= 0, got {ridge}")
    trim = int(trim)
    if trim < 0:
        raise ValueError(f"trim must be >= 0, got {trim}")
    names = list(column_names) if column_names is not None else [f"col{j}" for j in range(p)]
    if len(names) != p:
        raise ValueError(f"{len(names)} column names for {p} columns")
    return A, y, trim, names


def _filter_and_trim(A: NDArray, y: NDArray, fs: float, band, order: int, padlen: int | None,
                     trim: int) -> tuple[NDArray, NDArray]:
    """Band-pass every column and the target (when ``band``), then drop ``trim`` samples at
    each end; at least as many samples as columns must remain."""
    n, p = A.shape
    if band is not None:
        if n < 2:
            raise ValueError("need at least 2 samples to filter")
        sos = _make_sos(fs, band, order)
        A = _bandpass(A, sos, padlen)
        y = _bandpass(y, sos, padlen)
    if trim:
        if 2 * trim >= n:
            raise ValueError(f"trim={trim} at each end leaves no samples out of {n}")
        A = A[trim:n - trim]
        y = y[trim:n - trim]
    if A.shape[0] < p:
        raise ValueError(f"{A.shape[0]} usable samples (of {n}, after trim={trim} at each end) "
                         f"for {p} terms: a fit needs at least as many samples as terms (a "
                         "longer calibration run, a smaller trim, or fewer terms)")
    return A, y


def _solve(A: NDArray, y: NDArray, ridge: float) -> tuple[NDArray, NDArray, float, float, int]:
    """``(coef, singular values, cond, cond_ridge, rank)`` of the ridge least squares by SVD
    (``gelsd``); without ridge, singular values below the rank tolerance count as zero (the
    minimum-norm solution)."""
    m, p = A.shape
    s = scipy.linalg.svdvals(A)
    smax = float(s[0]) if s.size else 0.0
    smin = float(s[-1]) if s.size == p else 0.0
    cond = smax / smin if smin > 0 else float("inf")
    cond_ridge = (float(np.sqrt((smax ** 2 + ridge) / (smin ** 2 + ridge)))
                  if (smin > 0 or ridge > 0) else float("inf"))
    tol = max(m, p) * np.finfo(float).eps * smax
    rank = int(np.count_nonzero(s > tol))
    if ridge > 0:
        A_aug = np.vstack([A, np.sqrt(ridge) * np.eye(p)])
        y_aug = np.concatenate([y, np.zeros(p)])
        coef = scipy.linalg.lstsq(A_aug, y_aug, lapack_driver="gelsd")[0]
    else:
        coef = scipy.linalg.lstsq(A, y, cond=tol / smax if smax > 0 else None,
                                  lapack_driver="gelsd")[0]
    return coef, s, cond, cond_ridge, rank


def fit_details(A: ArrayLike, target: ArrayLike, *, ridge: float = 0.0, fs: float = 10.0,
                band: tuple[float | None, float | None] | None = (0.1, 0.9), order: int = 4,
                trim: int = 20, padlen: int | None = 24,
                column_names: Sequence[str] | None = None, cond_warn: float = 1e8,
                warn: bool = True) -> TLFit:
    """Fit TL coefficients and return diagnostics; see :func:`fit` for the parameters.

    Additional parameters
    ---------------------
    padlen : int or None
        Pad length of :func:`scipy.signal.sosfiltfilt` (24 matches MagNav.jl's reference data
        best; None uses scipy's default).
    column_names : sequence of str, optional
        Names used when reporting collinear columns (default ``col0``, ``col1``, ...).
    cond_warn : float
        Emit :class:`TLConditioningWarning` when the condition number exceeds this.
    warn : bool
        Set False to suppress the warning (the diagnostics are still returned).
    """
    A, y, trim, names = _checked(A, target, ridge, trim, column_names)
    A, y = _filter_and_trim(A, y, fs, band, order, padlen, trim)
    coef, s, cond, cond_ridge, rank = _solve(A, y, ridge)
    collinear: list[str] = []
    if not cond < cond_warn:
        collinear, cond_scaled = _collinear(A, s, names, cond_warn)
        if warn:
            warnings.warn(
                f"Tolles-Lawson design matrix is ill-conditioned (condition number {cond:.3g} "
                f"> {cond_warn:.3g}, rank {rank} of {A.shape[1]}; with ridge {ridge:g}: "
                f"{cond_ridge:.3g}; with unit-norm columns: {cond_scaled:.3g}); "
                f"near-collinear columns: {', '.join(collinear)}. "
                "Individual coefficients are not identifiable; consider fewer terms "
                "(induced5/eddy8, no bias) or a larger ridge.",
                TLConditioningWarning, stacklevel=2)
    resid = y - A @ coef
    return TLFit(coef=coef, cond=cond, cond_ridge=cond_ridge, singular_values=s,
                 collinear_columns=collinear, residual_std=float(np.std(resid)),
                 n_used=A.shape[0], rank=rank)


def fit(A: ArrayLike, target: ArrayLike, *, ridge: float = 0.0, fs: float = 10.0,
        band: tuple[float | None, float | None] | None = (0.1, 0.9), order: int = 4,
        trim: int = 20, **kwargs: Any) -> NDArray[np.float64]:
    """Least-squares TL coefficients ``c`` with ``target ~= A @ c``.

    Steps (MagNav.jl's ``create_TL_coef``): zero-phase Butterworth filtering of every column
    of ``A`` and of ``target`` (columns of near-zero spread, such as the bias, are left
    unfiltered), dropping ``trim`` samples at each end, then ridge least squares

    .. math:: \\min_c \\|A c - y\\|^2 + r \\|c\\|^2,

    solved as the augmented system ``[A; sqrt(r) I] c = [y; 0]`` with SVD-based
    :func:`scipy.linalg.lstsq` (``gelsd``); ``(A^T A)^{-1}`` is never formed.

    Parameters
    ----------
    A : array_like, shape (n, p)
        Design matrix (:func:`design_matrix`).
    target : array_like, shape (n,)
        Classic mode: the scalar magnetometer ``B_t`` [nT] (band-passed here). Reference
        mode: ``B_t - B_e`` [nT] with ``band=None``.
    ridge : float
        Ridge parameter ``r`` (>= 0) [nT^2 scale of ``A``'s columns]; MagNav uses 1e-3.
    fs : float
        Sample rate [Hz].
    band : (low, high) or None
        Pass band [Hz]; ``None`` skips filtering. A ``None``/0 low edge gives a low-pass, a
        ``None``/>= fs/2 high edge a high-pass.
    order : int
        Butterworth order (before the forward-backward doubling).
    trim : int
        Samples dropped at each end (after filtering; applied also when ``band`` is None).
    **kwargs
        Passed to :func:`fit_details` (``padlen``, ``column_names``, ``cond_warn``, ``warn``).

    Returns
    -------
    ndarray, shape (p,)
        Coefficients [nT per unit of each column].

    Warns
    -----
    TLConditioningWarning
        When the condition number of the filtered, trimmed ``A`` exceeds ``cond_warn``
        (1e8), naming the near-collinear columns.
    """
    return fit_details(A, target, ridge=ridge, fs=fs, band=band, order=order, trim=trim,
                       **kwargs).coef
