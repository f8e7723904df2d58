r"""The Tolles-Lawson design matrix: term sets, direction cosines, derivatives.

The model and its corrections are in :mod:`magnav.calibration.tolles_lawson` and
``docs/corrections.md#tolles-lawson`` (paper eqs. 8-9); this module builds the columns
(checked against MagNav.jl's reference ``A_a`` in ``tests/calibration/test_design.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TERM_COLUMNS", "TERM_ORDER", "DEFAULT_TERMS", "TLConditioningWarning",
           "column_names", "fdm", "design_matrix"]

#: Column names of every term set, in MagNav.jl's order within the set.
TERM_COLUMNS: dict[str, tuple[str, ...]] = {
    "permanent": ("cx", "cy", "cz"),
    "induced": ("cx*Bx/s", "cx*By/s", "cx*Bz/s", "cy*By/s", "cy*Bz/s", "cz*Bz/s"),
    "induced5": ("cx*Bx/s", "cx*By/s", "cx*Bz/s", "cy*By/s", "cy*Bz/s"),
    "eddy": ("cx*dBx/s", "cx*dBy/s", "cx*dBz/s", "cy*dBx/s", "cy*dBy/s", "cy*dBz/s",
             "cz*dBx/s", "cz*dBy/s", "cz*dBz/s"),
    "eddy8": ("cx*dBx/s", "cx*dBy/s", "cx*dBz/s", "cy*dBx/s", "cy*dBy/s", "cy*dBz/s",
              "cz*dBx/s", "cz*dBy/s"),
    "bias": ("bias",),
    "velocity": ("V",),
}

#: Order in which term sets are stacked (MagNav.jl's: permanent, induced, eddy, bias; then V).
TERM_ORDER: tuple[str, ...] = ("permanent", "induced", "induced5", "eddy", "eddy8", "bias",
                               "velocity")

DEFAULT_TERMS: tuple[str, ...] = ("permanent", "induced", "eddy")


class TLConditioningWarning(UserWarning):
    """The TL design matrix is ill-conditioned (near-collinear columns); the fit still runs."""


def _check_terms(terms: Sequence[str] | str) -> tuple[str, ...]:
    if isinstance(terms, str):
        terms = (terms,)
    terms = tuple(terms)
    if not terms:
        raise ValueError("terms must name at least one term set")
    unknown = [t for t in terms if t not in TERM_COLUMNS]
    if unknown:
        raise ValueError(f"unknown Tolles-Lawson term(s) {unknown}; known: {list(TERM_ORDER)}")
    if len(set(terms)) != len(terms):
        raise ValueError(f"duplicate term set in {terms}")
    for a, b in (("induced", "induced5"), ("eddy", "eddy8")):
        if a in terms and b in terms:
            raise ValueError(f"terms '{a}' and '{b}' overlap (duplicate columns); pick one")
    return tuple(t for t in TERM_ORDER if t in terms)


def column_names(terms: Sequence[str] | str = DEFAULT_TERMS) -> list[str]:
    """Names of the design-matrix columns for ``terms``, in the order :func:`design_matrix` uses.

    Term sets are stacked in :data:`TERM_ORDER` (MagNav.jl's order) whatever their order in
    ``terms``.
    """
    return [name for t in _check_terms(terms) for name in TERM_COLUMNS[t]]


def fdm(x: ArrayLike) -> NDArray[np.float64]:
    """Per-sample finite difference of ``x`` (MagNav.jl's ``fdm``, central).

    ``(x[i+1] - x[i-1]) / 2`` inside, one-sided first differences at both ends; not divided
    by the sample interval. Length-1 input gives zero.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 2:
        return np.zeros_like(x)
    d = np.empty_like(x)
    d[0] = x[1] - x[0]
    d[-1] = x[-1] - x[-2]
    if n > 2:
        d[1:-1] = (x[2:] - x[:-2]) / 2.0
    return d


def _as_1d(name: str, x: ArrayLike, n: int | None = None) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"{name} is empty")
    if n is not None and a.size != n:
        raise ValueError(f"{name} has length {a.size}, expected {n} (all inputs must have "
                         "equal lengths)")
    if not np.all(np.isfinite(a)):
        bad = int(np.count_nonzero(~np.isfinite(a)))
        raise ValueError(f"{name} contains {bad} non-finite value(s) (NaN or inf)")
    return a


def design_matrix(bx: ArrayLike, by: ArrayLike, bz: ArrayLike, *, bt: ArrayLike | None = None,
                  terms: Sequence[str] | str = DEFAULT_TERMS, bt_scale: float = 50000.0,
                  velocity: ArrayLike | None = None) -> NDArray[np.float64]:
    """Tolles-Lawson design matrix ``A`` (one row per sample), as MagNav.jl's ``create_TL_A``.

    Parameters
    ----------
    bx, by, bz : array_like, shape (n,)
        Vector magnetometer components [nT].
    bt : array_like, shape (n,), optional
        Total field [nT] used for the direction cosines ``c = B / bt`` (and hence the induced
        and eddy terms ``c_i B_j / s``, ``c_i dB_j / s``). Defaults to the vector magnitude
        ``sqrt(bx**2 + by**2 + bz**2)``; pass the scalar magnetometer for the modified TL.
    terms : sequence of str
        Any of ``"permanent"`` (3), ``"induced"`` (6), ``"induced5"`` (5, no ``cz*Bz``),
        ``"eddy"`` (9), ``"eddy8"`` (8, no ``cz*dBz``), ``"bias"`` (1, ones) and
        ``"velocity"`` (1, ``velocity`` in m/s). Stacked in :data:`TERM_ORDER`.
    bt_scale : float
        Scale ``s`` [nT] of the induced and eddy terms.
    velocity : array_like, shape (n,), optional
        Platform speed [m/s]; required by the ``"velocity"`` term.

    Returns
    -------
    ndarray, shape (n, p)
        Columns named by :func:`column_names` ``(terms)``; dimensionless except ``V`` [m/s].

    Raises
    ------
    ValueError
        Unknown or overlapping terms, inputs not 1-D, of unequal lengths, non-finite, a zero
        vector or ``bt`` sample, a non-positive ``bt_scale``, or ``"velocity"`` without
        ``velocity``.
    """
    terms = _check_terms(terms)
    bx = _as_1d("bx", bx)
    n = bx.size
    by = _as_1d("by", by, n)
    bz = _as_1d("bz", bz, n)
    if not (np.isfinite(bt_scale) and bt_scale > 0):
        raise ValueError(f"bt_scale must be a positive finite number, got {bt_scale}")
    mag = np.sqrt(bx * bx + by * by + bz * bz)
    zero = np.flatnonzero(mag == 0)
    if zero.size:
        raise ValueError(f"vector magnetometer has zero magnitude at {zero.size} sample(s) "
                         f"(first index {zero[0]}); direction cosines are undefined")
    if bt is None:
        bt_arr = mag
    else:
        bt_arr = _as_1d("bt", bt, n)
        zero = np.flatnonzero(bt_arr == 0)
        if zero.size:
            raise ValueError(f"bt is zero at {zero.size} sample(s) (first index {zero[0]})")
    v = None
    if "velocity" in terms:
        if velocity is None:
            raise ValueError("the 'velocity' term needs velocity= (platform speed in m/s)")
        v = _as_1d("velocity", velocity, n)

    b = (bx, by, bz)
    c = tuple(comp / bt_arr for comp in b)
    cols: list[NDArray[np.float64]] = []
    if "permanent" in terms:
        cols.extend(c)
    if "induced" in terms or "induced5" in terms:
        pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
        if "induced5" in terms:
            pairs = pairs[:5]
        cols.extend(c[i] * b[j] / bt_scale for i, j in pairs)
    if "eddy" in terms or "eddy8" in terms:
        db = tuple(fdm(comp) for comp in b)
        pairs = [(i, j) for i in range(3) for j in range(3)]
        if "eddy8" in terms:
            pairs = pairs[:8]
        cols.extend(c[i] * db[j] / bt_scale for i, j in pairs)
    if "bias" in terms:
        cols.append(np.ones(n))
    if v is not None:
        cols.append(v)
    return np.column_stack(cols)


