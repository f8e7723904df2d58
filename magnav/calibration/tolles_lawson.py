r"""Tolles-Lawson (TL) calibration of a scalar magnetometer against the platform's own field.

Model
-----
The scalar magnetometer reading is the magnitude of the earth field plus the platform's
interference, projected on the earth-field direction (all fields in nT):

.. math::

    B_t = B_e + B_p + B_i + B_{ed} \; [+ \epsilon_{19} + \epsilon_{20} V] + \text{noise}

with direction cosines :math:`c = (c_X, c_Y, c_Z) = \mathbf{B} / B_t^{\ast}` of the vector
magnetometer reading :math:`\mathbf{B} = (B_X, B_Y, B_Z)` and

* permanent (3):  :math:`B_p = \epsilon_1 c_X + \epsilon_2 c_Y + \epsilon_3 c_Z`;
* induced (6):    :math:`B_i = \sum_{i \le j} \epsilon_{ij}\, c_i B_j / s` with
  :math:`c_i B_j = c_i c_j B_t^{\ast}`, i.e. :math:`c_X B_X, c_X B_Y, c_X B_Z, c_Y B_Y, c_Y B_Z,
  c_Z B_Z` (``induced5`` drops :math:`c_Z B_Z`, MagNav.jl's ``:induced5``);
* eddy (9):       :math:`B_{ed} = \sum_{i, j} \epsilon_{ij}\, c_i \dot B_j / s`, nine products
  in the order :math:`c_X \dot B_X, c_X \dot B_Y, c_X \dot B_Z, c_Y \dot B_X, \dots, c_Z \dot B_Z`
  (``eddy8`` drops :math:`c_Z \dot B_Z`, MagNav.jl's ``:eddy8``);
* bias (1):       a column of ones, :math:`\epsilon_{19}` [nT];
* velocity (1):   the platform speed :math:`V` [m/s], :math:`\epsilon_{20}` [nT s/m].

:math:`s` is ``bt_scale`` (50,000 nT by default) so that every column is of order one,
:math:`\dot B_j` is the central difference per sample of the raw vector component (not divided
by the sample interval) and :math:`B_t^{\ast}` is ``bt``: by default the vector magnitude
:math:`|\mathbf{B}|`, or the scalar magnetometer for the "modified" TL. As in MagNav.jl's
``create_TL_A``, the same ``bt`` is used for the cosines and (through
:math:`c_i B_j = c_i c_j B_t^{\ast}`) for the induced terms.

Paper typos corrected
---------------------
The seed paper's augmented TL equation (eq. aug_TL) misprints three eddy terms; the
standard forms are implemented: :math:`\epsilon_{14}` multiplies :math:`c_Y \dot c_Y`
(here :math:`c_Y \dot B_Y / s`; the print lacks the derivative), :math:`\epsilon_{15}`
multiplies :math:`c_Y \dot B_Z / s` with no stray factor, and :math:`\epsilon_{18}`
multiplies :math:`c_Z \dot c_Z` (here :math:`c_Z \dot B_Z / s`; printed as a repeat of
:math:`\epsilon_{16}`).

Conditioning
------------
For a ground robot (roll and pitch near zero, uniform field) the full matrix is nearly
singular: :math:`c_X^2 + c_Y^2 + c_Z^2 = 1` makes the diagonal induced terms collinear with the
bias when :math:`B_t` is nearly constant, :math:`\sum_i c_i \dot B_i = \dot{|B|} \approx 0`,
:math:`c_Z` hardly moves and a constant speed makes :math:`V` collinear with the bias. The fit
therefore never forms :math:`(A^T A)^{-1}`: it uses a rank-revealing SVD least squares
(LAPACK ``gelsd``), optionally with ridge regularisation, reports the condition number and
warns (:class:`TLConditioningWarning`) naming the near-collinear columns.

Two fitting modes
-----------------
* classic: target :math:`B_t`, with the design matrix and target band-passed (0.1-0.9 Hz by
  default) so that the slowly varying earth field drops out;
* reference: target :math:`B_t - B_e` with :math:`B_e` a known reference field (the paper's
  eq. 9 with the reference field), no band-pass.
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

from magnav.calibration.design import (
    DEFAULT_TERMS,
    TERM_COLUMNS,
    TERM_ORDER,
    TLConditioningWarning,
    _as_1d,
    _check_terms,
    column_names,
    design_matrix,
    fdm,
)

__all__ = [
    "TERM_COLUMNS",
    "TERM_ORDER",
    "TLConditioningWarning",
    "TLFit",
    "TollesLawson",
    "column_names",
    "design_matrix",
    "fdm",
    "fit",
    "fit_details",
]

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
    m = A.shape[0]

    if m < p:
        raise ValueError(f"{m} usable samples (of {n}, after trim={trim} at each end) for {p} "
                         "terms: a fit needs at least as many samples as terms (a longer "
                         "calibration run, a smaller trim, or fewer terms)")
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
    else:  # the rank reported above: singular values <= tol are zero (minimum-norm solution)
        coef = scipy.linalg.lstsq(A, y, cond=tol / smax if smax > 0 else None,
                                  lapack_driver="gelsd")[0]

    collinear: list[str] = []
    cond_scaled = float("nan")
    if not cond < cond_warn:
        collinear, cond_scaled = _collinear(A, s, names, cond_warn)
        if warn:
            warnings.warn(
                f"Tolles-Lawson design matrix is ill-conditioned (condition number {cond:.3g} "
                f"> {cond_warn:.3g}, rank {rank} of {p}; with ridge {ridge:g}: "
                f"{cond_ridge:.3g}; with unit-norm columns: {cond_scaled:.3g}); "
                f"near-collinear columns: {', '.join(collinear)}. "
                "Individual coefficients are not identifiable; consider fewer terms "
                "(induced5/eddy8, no bias) or a larger ridge.",
                TLConditioningWarning, stacklevel=2)
    resid = y - A @ coef
    return TLFit(coef=coef, cond=cond, cond_ridge=cond_ridge, singular_values=s,
                 collinear_columns=collinear, residual_std=float(np.std(resid)) if m else
                 float("nan"), n_used=m, rank=rank)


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


class TollesLawson:
    """Scikit-learn-like TL compensator.

    Parameters
    ----------
    terms : sequence of str
        Term sets (see :func:`design_matrix`).
    bt_scale : float
        Scale of induced and eddy terms [nT].
    ridge, fs, band, order, trim
        See :func:`fit`. ``band`` and ``order`` only act in classic mode.
    modified : bool
        If True, use the scalar magnetometer ``bt`` (instead of the vector magnitude) for the
        direction cosines ("modified" TL). Default False, as MagNav.jl's ``create_TL_coef``.
    padlen : int or None
        Pad length of the zero-phase filter.
    cond_warn : float
        Condition-number threshold of :class:`TLConditioningWarning`.

    Attributes
    ----------
    coef_ : ndarray
        Fitted coefficients.
    cond_ : float
        Condition number of the fitted (filtered, trimmed) design matrix.
    collinear_ : list of str
        Near-collinear columns (empty when well conditioned).
    summary_ : dict
        ``residual_std_nT``, ``cond``, ``cond_ridge``, ``rank``, ``terms``, ``columns``,
        ``n_samples``, ``n_used``, ``mode`` ("classic" or "reference"), ``collinear``.
    """

    def __init__(self, terms: Sequence[str] = DEFAULT_TERMS, *, bt_scale: float = 50000.0,
                 ridge: float = 0.0, fs: float = 10.0,
                 band: tuple[float | None, float | None] | None = (0.1, 0.9), order: int = 4,
                 trim: int = 20, modified: bool = False, padlen: int | None = 24,
                 cond_warn: float = 1e8) -> None:
        self.terms = _check_terms(terms)
        self.bt_scale = bt_scale
        self.ridge = ridge
        self.fs = fs
        self.band = band
        self.order = order
        self.trim = trim
        self.modified = modified
        self.padlen = padlen
        self.cond_warn = cond_warn

    @property
    def columns(self) -> list[str]:
        """Design-matrix column names."""
        return column_names(self.terms)

    def _A(self, bx: ArrayLike, by: ArrayLike, bz: ArrayLike, bt: ArrayLike | None,
           velocity: ArrayLike | None) -> NDArray[np.float64]:
        if self.modified and bt is None:
            raise ValueError("modified=True needs the scalar magnetometer bt")
        return design_matrix(bx, by, bz, bt=bt if self.modified else None, terms=self.terms,
                             bt_scale=self.bt_scale, velocity=velocity)

    def fit(self, bx: ArrayLike, by: ArrayLike, bz: ArrayLike, bt: ArrayLike, *,
            reference: ArrayLike | None = None,
            velocity: ArrayLike | None = None) -> TollesLawson:
        """Fit the coefficients.

        Parameters
        ----------
        bx, by, bz : array_like
            Vector magnetometer [nT].
        bt : array_like
            Scalar magnetometer [nT].
        reference : array_like, optional
            Known earth field ``B_e`` [nT]. If given, the target is ``bt - reference`` and no
            band-pass is applied (reference mode); otherwise the target is ``bt`` band-passed
            (classic mode).
        velocity : array_like, optional
            Speed [m/s], required by the ``"velocity"`` term.
        """
        A = self._A(bx, by, bz, bt, velocity)
        y = _as_1d("bt", bt, A.shape[0])
        if reference is not None:
            y = y - _as_1d("reference", reference, A.shape[0])
            band, mode = None, "reference"
        else:
            band, mode = self.band, "classic"
        res = fit_details(A, y, ridge=self.ridge, fs=self.fs, band=band, order=self.order,
                          trim=self.trim, padlen=self.padlen, column_names=self.columns,
                          cond_warn=self.cond_warn)
        self.coef_ = res.coef
        self.cond_ = res.cond
        self.collinear_ = res.collinear_columns
        self.fit_ = res
        self.summary_ = {
            "mode": mode,
            "residual_std_nT": res.residual_std,
            "cond": res.cond,
            "cond_ridge": res.cond_ridge,
            "rank": res.rank,
            "terms": self.terms,
            "columns": self.columns,
            "n_samples": int(A.shape[0]),
            "n_used": res.n_used,
            "collinear": res.collinear_columns,
        }
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "coef_"):
            raise RuntimeError("TollesLawson is not fitted yet; call fit() first")

    def interference(self, bx: ArrayLike, by: ArrayLike, bz: ArrayLike,
                     bt: ArrayLike | None = None,
                     velocity: ArrayLike | None = None) -> NDArray[np.float64]:
        """Platform interference ``A @ coef_`` [nT]."""
        self._check_fitted()
        return self._A(bx, by, bz, bt, velocity) @ self.coef_

    def transform(self, bx: ArrayLike, by: ArrayLike, bz: ArrayLike, bt: ArrayLike,
                  velocity: ArrayLike | None = None,
                  detrend: str | None = "mean") -> NDArray[np.float64]:
        """Compensated scalar field [nT].

        ``detrend="mean"``: ``bt - (A c - mean(A c))`` (keeps the mean level of ``bt``, the
        natural choice after a classic fit, whose bias-like part is not identifiable).
        ``detrend="linear"``: ``bt - detrend(A c)`` with mean and slope removed over the
        sample index, which is what MagNav.jl's ``detrend`` does for its ``mag_1_c_d``
        reference output. ``detrend=None``: ``bt - A c`` (the natural choice after a
        reference fit; estimates ``B_e``).
        """
        self._check_fitted()
        if detrend not in ("mean", "linear", None):
            raise ValueError(f"detrend must be 'mean', 'linear' or None, got {detrend!r}")
        bt_arr = _as_1d("bt", bt)
        interf = self.interference(bx, by, bz, bt_arr, velocity)
        if detrend == "mean":
            interf = interf - interf.mean()
        elif detrend == "linear":
            interf = scipy.signal.detrend(interf, type="linear")
        return bt_arr - interf

    def fit_transform(self, bx: ArrayLike, by: ArrayLike, bz: ArrayLike, bt: ArrayLike, *,
                      reference: ArrayLike | None = None, velocity: ArrayLike | None = None,
                      detrend: str | None = "mean") -> NDArray[np.float64]:
        """:meth:`fit` then :meth:`transform` on the same data."""
        return self.fit(bx, by, bz, bt, reference=reference, velocity=velocity).transform(
            bx, by, bz, bt, velocity=velocity, detrend=detrend)
