r"""The planar heading model of a survey taken at several headings, and the compensated map.

Per node :math:`n` and survey heading :math:`h`,
:math:`b(n, h) = B_e(n) + c_0 + c_1\cos h + c_2\sin h + c_3\cos 2h + c_4\sin 2h` with shared
heading coefficients. :math:`c_0` is not separable from the mean of :math:`B_e`: it is fixed by
requiring the heading terms to average to zero over the surveyed headings, i.e. the features
are centred over all survey rows and :math:`B_e(n)` is the heading-averaged field.
The robot's own field rotates with it, so surveys of one floor at different headings differ
by a heading-dependent offset (hundreds of nT on the UF lab floor); removing it gives a map of
the floor's field alone. The data side (the four UF surveys, the fitted lab map) is in
:mod:`magnav.io.datasets` (:func:`~magnav.io.datasets.lab_heading_fit`,
``load_field("lab_heading_compensated")``); this module is the maths only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from magnav.maps.grid import GridMap

__all__ = ["heading_features", "HeadingFit", "fit_heading_model"]


def heading_features(h: ArrayLike) -> NDArray[np.float64]:
    """``[cos h, sin h, cos 2h, sin 2h]`` per heading ``h`` [rad], shape (n, 4)."""
    h = np.asarray(h, dtype=float).reshape(-1)
    return np.column_stack([np.cos(h), np.sin(h), np.cos(2 * h), np.sin(2 * h)])


@dataclass
class HeadingFit:
    """Result of :func:`fit_heading_model`.

    Attributes
    ----------
    map : GridMap
        Heading-compensated field :math:`B_e(n)` [nT] (the heading-averaged field).
    coef : dict
        ``c0`` .. ``c4`` [nT] of :math:`c_0 + c_1\\cos h + c_2\\sin h + c_3\\cos 2h +
        c_4\\sin 2h`; ``c0`` is the value implied by the zero-mean constraint.
    residual_std : float
        Standard deviation [nT] of the survey readings minus the model.
    raw_spread_std : float
        The same for the model without heading terms (per-node mean only): the pooled
        heading-to-heading spread of the raw surveys [nT].
    residual_dof_std : float
        ``sqrt(SSR / (n_rows - n_unknowns))`` [nT].
    feature_means : ndarray (4,)
        Means of the four heading features over the survey rows (what is subtracted).
    residuals : pandas.DataFrame
        One row per survey reading: ``x, y, heading_deg, h`` (heading used, rad), ``b``,
        ``fitted``, ``residual``, ``raw_residual`` (minus the per-node mean).
    heading : str
        ``"measured"`` or ``"nominal"``.
    """

    map: GridMap
    coef: dict[str, float]
    residual_std: float
    raw_spread_std: float
    residual_dof_std: float
    feature_means: NDArray[np.float64]
    residuals: pd.DataFrame
    heading: str

    def heading_effect(self, h: ArrayLike) -> NDArray[np.float64]:
        """:math:`c_0 + c_1\\cos h + \\dots` [nT] at headings ``h`` [rad]."""
        c = np.array([self.coef[f"c{i}"] for i in range(1, 5)])
        return self.coef["c0"] + heading_features(h) @ c


def fit_heading_model(surveys: Mapping[int, pd.DataFrame], *, heading: str = "measured",
                      method: str = "linear", outside: str = "raise",
                      decimals: int = 6) -> HeadingFit:
    r"""Fit the planar TL heading model to surveys of one grid taken at several headings.

    Solves, by least squares (:func:`scipy.linalg.lstsq`, SVD driver), for the per-node field
    :math:`B_e(n)` and shared :math:`c_1..c_4` in

    .. math:: b(n, h) = B_e(n) + \sum_k c_k\,(f_k(h) - \bar f_k),
              \quad f = (\cos h, \sin h, \cos 2h, \sin 2h),

    where :math:`\bar f_k` is the mean of feature k over all survey rows (so the heading terms
    average to zero and :math:`c_0 = -\sum_k c_k \bar f_k` in the uncentred form).

    Parameters
    ----------
    surveys : mapping {heading_deg: DataFrame}
        Frames with columns ``x, y, theta, scalar_mag`` (as :func:`magnav.io.datasets.lab_survey`);
        the four UF lab surveys are :func:`magnav.io.datasets.lab_surveys` (and
        :func:`magnav.io.datasets.lab_heading_fit` fits them). Every survey must cover the same
        grid.
    heading : {"measured", "nominal"}
        Use each row's measured heading ``theta`` [rad], or the survey's nominal heading.
    method, outside
        Passed to :meth:`GridMap.from_points` for the returned map.
    decimals : int
        Rounding of the coordinates when matching nodes across surveys.

    Returns
    -------
    HeadingFit
    """
    if heading not in ("measured", "nominal"):
        raise ValueError(f"heading must be 'measured' or 'nominal', got {heading!r}")
    if surveys is None:
        raise TypeError("surveys is required: the UF lab's four surveys are "
                        "magnav.io.datasets.lab_surveys() "
                        "(magnav.io.datasets.lab_heading_fit() fits "
                        "them)")
    if len(surveys) < 2:
        raise ValueError("need surveys at two or more headings")
    frames = []
    for hdeg, df in surveys.items():
        missing = [c for c in ("x", "y", "theta", "scalar_mag") if c not in df]
        if missing:
            raise ValueError(f"survey at heading {hdeg} lacks column(s) {missing}")
        f = df[["x", "y", "theta", "scalar_mag"]].astype(float).copy()
        f["heading_deg"] = float(hdeg)
        frames.append(f)
    rows = pd.concat(frames, ignore_index=True)
    if not np.all(np.isfinite(rows[["x", "y", "theta", "scalar_mag"]].to_numpy())):
        raise ValueError("surveys contain NaN/inf values")
    key = list(zip(np.round(rows.x, decimals), np.round(rows.y, decimals), strict=True))
    nodes = sorted(set(key))
    index = {k: i for i, k in enumerate(nodes)}
    node = np.array([index[k] for k in key])
    counts = np.bincount(node, minlength=len(nodes))
    if np.any(counts != len(surveys)):
        bad = nodes[int(np.flatnonzero(counts != len(surveys))[0])]
        raise ValueError(f"node {bad} is not surveyed exactly once at every heading")
    h = (rows.theta.to_numpy() if heading == "measured"
         else np.deg2rad(rows.heading_deg.to_numpy()))
    F = heading_features(h)
    fbar = F.mean(axis=0)
    n, p_nodes = len(rows), len(nodes)
    A = np.zeros((n, p_nodes + 4))
    A[np.arange(n), node] = 1.0
    A[:, p_nodes:] = F - fbar
    b = rows.scalar_mag.to_numpy()
    sol = scipy.linalg.lstsq(A, b, lapack_driver="gelsd")[0]
    be, c = sol[:p_nodes], sol[p_nodes:]
    fitted = A @ sol
    resid = b - fitted
    node_mean = np.bincount(node, weights=b) / counts
    raw_resid = b - node_mean[node]
    xy = np.array(nodes)
    grid = GridMap.from_points(xy[:, 0], xy[:, 1], be, method=method, outside=outside,
                               decimals=decimals)
    coef = {"c0": float(-c @ fbar), **{f"c{i + 1}": float(c[i]) for i in range(4)}}
    table = pd.DataFrame({"x": rows.x, "y": rows.y, "heading_deg": rows.heading_deg, "h": h,
                          "b": b, "fitted": fitted, "residual": resid,
                          "raw_residual": raw_resid})
    dof = n - p_nodes - 4
    return HeadingFit(map=grid, coef=coef, residual_std=float(np.std(resid)),
                      raw_spread_std=float(np.std(raw_resid)),
                      residual_dof_std=float(np.sqrt(np.sum(resid**2) / dof)),
                      feature_means=fbar, residuals=table, heading=heading)
