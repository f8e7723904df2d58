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

from collections.abc import Sequence

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from magnav.calibration.design import (
    DEFAULT_TERMS,
    _as_1d,
    _check_terms,
    column_names,
    design_matrix,
)
from magnav.calibration.tl_fit import fit_details

__all__ = ["TollesLawson"]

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
