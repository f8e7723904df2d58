"""Plotting helpers shared by the notebooks (matplotlib only; safe under the Agg backend).

* :func:`plot_map`, :func:`covariance_ellipse`, :func:`plot_trajectory` draw maps, covariance
  ellipses and the data frames returned by ``magnav.sim.episode.run_episode``;
* :func:`wh_colors` gives fixed colours to the entropy weights of the sweep.

Saving (byte-identical PDF and PNG with the parameters stamped on) is
:func:`magnav.viz.figures.save_figure`; the paper's Fig. 2 schematic :mod:`magnav.viz.schematic`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import QuadMesh
from matplotlib.contour import QuadContourSet
from matplotlib.patches import Ellipse
from numpy.typing import ArrayLike

from magnav.estimation.information import SUMMARY_KEYS, information_summary
from magnav.maps.grid import GridMap

__all__ = ["plot_map", "covariance_ellipse", "plot_trajectory", "wh_colors", "WH_PALETTE",
           "plot_iqr_panel", "plot_information_map"]

# ---------------------------------------------------------------------------- maps
def plot_map(ax: Axes, field: GridMap, *, cmap: str = "viridis", colorbar: bool = True,
             label: str = "B [nT]", levels: int | Sequence[float] | None = None,
             **kw: Any) -> QuadMesh | QuadContourSet:
    """Draw a :class:`~magnav.maps.grid.GridMap` on ``ax`` (x, y in m, equal aspect).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    field : GridMap
        The map; ``values[j, i]`` is drawn as a cell centred on node ``(x[i], y[j])``.
    cmap : str
        Colour map.
    colorbar : bool
        Add a colour bar labelled ``label`` beside the axes.
    label : str
        Colour-bar label.
    levels : int or sequence of float, optional
        If given, filled contours (``contourf``) with these levels instead of cells.
    **kw
        Passed to ``pcolormesh`` / ``contourf`` (e.g. ``alpha``, ``vmin``, ``vmax``).

    Returns
    -------
    matplotlib.collections.QuadMesh or matplotlib.contour.QuadContourSet
        The mappable.
    """
    if levels is None:
        m = ax.pcolormesh(field.x, field.y, field.values, cmap=cmap, shading="nearest",
                          rasterized=True, **kw)
    else:
        m = ax.contourf(field.x, field.y, field.values, levels=levels, cmap=cmap, **kw)
    x0, x1, y0, y1 = field.extent
    hx, hy = 0.5 * field.dx, 0.5 * field.dy
    ax.set_xlim(x0 - hx, x1 + hx) if levels is None else ax.set_xlim(x0, x1)
    ax.set_ylim(y0 - hy, y1 + hy) if levels is None else ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if colorbar:
        # an inset colour bar follows the axes box after the equal-aspect adjustment, so it is
        # exactly as tall as the map (works with constrained layout and bbox_inches="tight")
        cax = ax.inset_axes((1.03, 0.0, 0.04, 1.0))
        ax.figure.colorbar(m, cax=cax, label=label)
    return m


def covariance_ellipse(ax: Axes, mean_xy: ArrayLike, cov_xy: ArrayLike, *,
                       nsigma: float = 2.0, **kw: Any) -> Ellipse:
    r"""Add the ``nsigma`` ellipse of a 2-D Gaussian to ``ax``.

    With :math:`\Sigma = V \operatorname{diag}(\lambda_1, \lambda_2) V^\top` the semi-axes are
    :math:`n_\sigma \sqrt{\lambda_i}` along the eigenvectors (tiny negative eigenvalues from
    rounding are clipped to zero).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    mean_xy : array_like, shape (2,)
        Centre [m].
    cov_xy : array_like, shape (2, 2)
        Covariance [m^2]; symmetrised before the decomposition.
    nsigma : float
        Number of standard deviations (2 by default).
    **kw
        Passed to :class:`matplotlib.patches.Ellipse` (default ``fill=False``).

    Returns
    -------
    matplotlib.patches.Ellipse
    """
    c = np.asarray(cov_xy, dtype=float)
    if c.shape != (2, 2):
        raise ValueError(f"cov_xy must be 2x2, got shape {c.shape}")
    mu = np.asarray(mean_xy, dtype=float).reshape(2)
    lam, vec = np.linalg.eigh(0.5 * (c + c.T))  # ascending
    lam = np.clip(lam, 0.0, None)
    major = vec[:, 1]
    angle = math.degrees(math.atan2(major[1], major[0]))
    kw.setdefault("fill", False)
    e = Ellipse(xy=(float(mu[0]), float(mu[1])), width=2.0 * nsigma * math.sqrt(lam[1]),
                height=2.0 * nsigma * math.sqrt(lam[0]), angle=angle, **kw)
    ax.add_patch(e)
    return e


def plot_trajectory(ax: Axes, df: Any, *, label: str | None = None, color: Any = None,
                    estimate: bool = True, ellipses_every: int | None = None,
                    nsigma: float = 2.0, lw: float = 1.5,
                    ellipse_kw: dict[str, Any] | None = None,
                    markers: bool = True) -> dict[str, Any]:
    """Draw one episode: truth solid, estimate dashed, optional covariance ellipses.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    df : pandas.DataFrame
        Output of ``magnav.sim.episode.run_episode``: columns ``x, y`` (truth), ``x_est, y_est``
        and, for ellipses, ``cov_xx, cov_xy, cov_yy``. If ``df.attrs`` has ``"start"`` /
        ``"goal"`` they are marked (circle / star).
    label : str, optional
        Legend label of the truth line (the estimate gets ``label + " (est.)"``).
    color : colour, optional
        Line colour (next in the cycle if omitted); estimate and ellipses share it.
    estimate : bool
        Draw the estimated path.
    ellipses_every : int, optional
        Draw an ``nsigma`` covariance ellipse every this many rows (and at the last row).
    nsigma : float
        Ellipse size in standard deviations.
    lw : float
        Width of the truth line.
    ellipse_kw : dict, optional
        Overrides of the ellipses' style (default ``edgecolor`` = the line colour, ``lw`` 0.8,
        ``alpha`` 0.8).
    markers : bool
        Mark ``attrs["start"]`` and ``attrs["goal"]``.

    Returns
    -------
    dict
        ``{"truth": Line2D, "estimate": Line2D or None, "ellipses": [Ellipse, ...],
        "markers": [Line2D, ...]}``.
    """
    (truth,) = ax.plot(df["x"], df["y"], "-", color=color, lw=lw, label=label)
    color = truth.get_color()
    est = None
    if estimate and "x_est" in df and "y_est" in df:
        est_label = None if label is None else f"{label} (est.)"
        (est,) = ax.plot(df["x_est"], df["y_est"], "--", color=color, lw=1.2, label=est_label)
    ellipses = []
    if ellipses_every:
        k = int(ellipses_every)
        if k < 1:
            raise ValueError(f"ellipses_every must be >= 1, got {ellipses_every}")
        n = len(df)
        rows = sorted(set(range(0, n, k)) | ({n - 1} if n else set()))
        mx = df["x_est"].to_numpy() if "x_est" in df else df["x"].to_numpy()
        my = df["y_est"].to_numpy() if "y_est" in df else df["y"].to_numpy()
        cxx, cxy, cyy = (df[c].to_numpy() for c in ("cov_xx", "cov_xy", "cov_yy"))
        for i in rows:
            cov = np.array([[cxx[i], cxy[i]], [cxy[i], cyy[i]]])
            if np.all(np.isfinite(cov)):
                style = {"edgecolor": color, "lw": 0.8, "alpha": 0.8, **(ellipse_kw or {})}
                ellipses.append(covariance_ellipse(ax, (mx[i], my[i]), cov, nsigma=nsigma,
                                                   **style))
    attrs = (getattr(df, "attrs", {}) or {}) if markers else {}
    marks = []
    if attrs.get("start") is not None:
        sx, sy = attrs["start"][:2]
        marks += ax.plot([sx], [sy], "o", ms=7, mfc="white", mec="black", zorder=5)
    if attrs.get("goal") is not None:
        gx, gy = attrs["goal"][:2]
        marks += ax.plot([gx], [gy], "*", ms=12, mfc="gold", mec="black", zorder=5)
    return {"truth": truth, "estimate": est, "ellipses": ellipses, "markers": marks}


# ---------------------------------------------------------------------------- colours
#: Fixed colours of the paper's entropy weights (Okabe-Ito palette, colour-blind safe). Paths
#: read best on a map drawn with a light/grey colour map (e.g. ``plot_map(..., cmap="Greys")``).
WH_PALETTE: dict[float, str] = {
    0.0: "#D55E00",   # vermillion: distance only
    0.5: "#E69F00",   # orange
    1.0: "#CC79A7",   # reddish purple
    5.0: "#56B4E9",   # sky blue
    10.0: "#009E73",  # bluish green
}
_EXTRA = ("#0072B2", "#F0E442", "#000000", "#999999", "#8C564B", "#17BECF")


def wh_colors(values: Iterable[float]) -> dict[float, str]:
    """Colour for each entropy weight ``w_h``, the same in every figure.

    The paper's weights (0, 0.5, 1, 5, 10) always get the colours of :data:`WH_PALETTE`;
    other values get further colours in increasing order of value.

    Parameters
    ----------
    values : iterable of float
        Entropy weights.

    Returns
    -------
    dict
        ``{value: hex colour}`` with the given values as keys.
    """
    vals = list(values)
    out: dict[float, str] = {}
    others = sorted({float(v) for v in vals if float(v) not in WH_PALETTE})
    extra = {v: _EXTRA[i % len(_EXTRA)] for i, v in enumerate(others)}
    for v in vals:
        fv = float(v)
        out[v] = WH_PALETTE.get(fv) or extra[fv]
    return out


def plot_iqr_panel(ax: Axes, s: ArrayLike, marks: Any, *, color: Any, k: float = 1.5) -> None:
    """One panel of Fig. 9a: an entropy series over distance ``s`` [m], raw and after the
    ``k`` IQR removal, the fences, and the outliers marked by where they sit relative to the
    filter's resampling steps.

    ``marks`` is one frame of :func:`magnav.analysis.outliers.iqr_outliers` (``value``,
    ``filtered``,
    ``outlier``, ``at_resampling``, ``after_resampling``, ``attrs["fences"]``).
    """
    s = np.asarray(s)
    o, at = marks.outlier.to_numpy(), marks.at_resampling.to_numpy()
    after = marks.after_resampling.to_numpy()
    lo, hi = marks.attrs["fences"]
    ax.plot(s, marks.value, lw=0.7, color="0.6", label="raw")
    ax.plot(s, marks.filtered, lw=1.2, color=color, label=f"after {k:g} IQR removal")
    ax.axhline(hi, ls=":", lw=0.8, color="0.3", label=f"{k:g} IQR fences")
    ax.axhline(lo, ls=":", lw=0.8, color="0.3")
    ax.plot(s[o & at], marks.value[o & at], "o", mfc="none", mec="C3", ms=7,
            label="outlier at a resampling step k (resampled after computing it)")
    ax.plot(s[o & after], marks.value[o & after], "s", mfc="none", mec="C0", ms=4,
            label="outlier after a resampling (resampled at step k-1)")
    ax.plot(s[o & ~at & ~after], marks.value[o & ~at & ~after], "x", color="k", ms=5,
            label="other outlier (no resampling at k or k-1)")
    ax.plot(s[at], np.full(at.sum(), 0.03), "|", color="C3", ms=6, alpha=0.6,
            transform=ax.get_xaxis_transform(), label="resampling step")
    ax.set_ylabel("entropy [bit]")


# ---------------------------------------------------------------------------- information
#: Colour-bar labels (with units) of :func:`plot_information_map`.
INFORMATION_LABELS = {
    "crlb_std_min": r"CRLB std, best direction $1/\sqrt{\lambda_{\max}}$ [m]",
    "trace": r"Fisher information trace $|\nabla m|^2/\sigma^2$ [1/m$^2$]",
    "max_eig": r"Fisher information $\lambda_{\max}$ [1/m$^2$]",
    "min_eig": r"Fisher information $\lambda_{\min}$ [1/m$^2$]",
    "det": r"Fisher information det [1/m$^4$]",
}


def plot_information_map(ax: Axes, field: GridMap, sigma: float, *,
                         quantity: str = "crlb_std_min", window: int = 1, log: bool = True,
                         cmap: str = "magma", colorbar: bool = True, label: str | None = None,
                         **kw: Any) -> QuadMesh:
    """Draw where the map localises well: a summary of one reading's Fisher information.

    The values are :func:`magnav.estimation.information.information_summary` ``(field, sigma,
    window=window)[quantity]`` drawn like :func:`plot_map` (cells centred on the nodes, x, y in
    m, equal aspect, inset colour bar). Nodes without information (+inf CRLB, or a zero
    information value on a log scale) are left blank.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    field : GridMap
        The map [nT].
    sigma : float
        Reading noise standard deviation [nT].
    quantity : str
        A key of :data:`magnav.estimation.information.SUMMARY_KEYS` (default
        ``"crlb_std_min"`` [m]).
    window : int
        Odd patch width in nodes (see ``information_summary``).
    log : bool
        Logarithmic colour scale (the CRLB spans orders of magnitude on a bump map).
    cmap : str
        Colour map.
    colorbar : bool
        Add a colour bar.
    label : str, optional
        Colour-bar label; default from :data:`INFORMATION_LABELS` (with units).
    **kw
        Passed to ``pcolormesh`` (e.g. ``vmin``, ``vmax``, ``alpha``).

    Returns
    -------
    matplotlib.collections.QuadMesh
    """

    if quantity not in SUMMARY_KEYS:
        raise ValueError(f"quantity must be one of {SUMMARY_KEYS}; got {quantity!r}")
    vals = information_summary(field, sigma, window=window)[quantity]
    good = np.isfinite(vals) & ((vals > 0) if log else True)
    data = np.ma.masked_array(vals, mask=~good)
    if log and good.any():
        vmin, vmax = kw.pop("vmin", None), kw.pop("vmax", None)
        kw["norm"] = mpl.colors.LogNorm(vmin=vmin if vmin is not None else vals[good].min(),
                                        vmax=vmax if vmax is not None else vals[good].max())
    m = ax.pcolormesh(field.x, field.y, data, cmap=cmap, shading="nearest", rasterized=True,
                      **kw)
    x0, x1, y0, y1 = field.extent
    ax.set_xlim(x0 - 0.5 * field.dx, x1 + 0.5 * field.dx)
    ax.set_ylim(y0 - 0.5 * field.dy, y1 + 0.5 * field.dy)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if colorbar:
        text = label if label is not None else INFORMATION_LABELS[quantity]
        if window > 1:
            text += f" ({window}x{window} nodes)"
        cax = ax.inset_axes((1.03, 0.0, 0.04, 1.0))
        ax.figure.colorbar(m, cax=cax, label=text)
    return m
