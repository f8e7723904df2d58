r"""Figures of runs at several entropy weights: the weight sweep (Figs. 5-7) and the lab runs
(Figs. 8-9).

``runs`` is always a mapping ``{w_h: episode frame}`` (the frames of
:func:`magnav.sim.episode.run_episode`, or lab logs read back with
:func:`magnav.io.logs.load_log`), drawn in its order; ``colors`` maps the same keys to colours
(:func:`magnav.viz.plotting.wh_colors`).

* :func:`plot_runs_on_map`: the map and every run's path (Figs. 5 and 7);
* :func:`plot_det_cov`: det(position covariance) of every run over time or distance travelled,
  log scale (Figs. 6 and 9b);
* :func:`plot_lab_run`: one lab run of :class:`magnav.analysis.lab_runs.LabRuns` on the lab map
  with its covariance ellipses, titled (Fig. 8);
* :func:`plot_entropy_iqr`: the entropy of two runs before resampling, raw and after the IQR
  outlier removal, one panel per run and estimator (Fig. 9a).

The axis labels, titles and saving stay with the caller (the notebook), except where stated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from magnav.analysis.lab_runs import LabRuns
from magnav.analysis.outliers import ENTROPY_ESTIMATORS
from magnav.maps.grid import GridMap
from magnav.sim.metrics import cumulative_path_length
from magnav.viz.plotting import plot_iqr_panel, plot_map, plot_trajectory

__all__ = ["ESTIMATOR_TITLES", "plot_runs_on_map", "plot_det_cov", "plot_lab_run",
           "plot_entropy_iqr"]

#: Panel titles of the entropy estimators of :data:`magnav.analysis.outliers.ENTROPY_ESTIMATORS`.
ESTIMATOR_TITLES = {"corrected": "corrected Boers estimate",
                    "printed": "paper's printed estimator"}


def _wh(w: float) -> str:
    return f"$w_h$ = {w:g}"


def plot_runs_on_map(ax: Axes, field: GridMap, runs: Mapping[float, pd.DataFrame],
                     colors: Mapping[float, Any], *, cmap: str = "Greys",
                     **trajectory_kw: Any) -> None:
    """The map (:func:`~magnav.viz.plotting.plot_map`, colour bar "B [nT]") and every run's
    path (:func:`~magnav.viz.plotting.plot_trajectory` with ``trajectory_kw``), each labelled
    with its weight."""
    plot_map(ax, field, cmap=cmap, label="B [nT]")
    for w, df in runs.items():
        plot_trajectory(ax, df, label=_wh(w), color=colors[w], **trajectory_kw)


def plot_det_cov(ax: Axes, runs: Mapping[float, pd.DataFrame], colors: Mapping[float, Any], *,
                 x: str = "t", **line_kw: Any) -> None:
    """det(position covariance) [m^4] of every run on a log scale, over time ``x="t"`` [s] or
    over the distance the true robot travelled ``x="distance"`` [m]
    (:func:`magnav.sim.metrics.cumulative_path_length`); each line labelled with its weight."""
    if x not in ("t", "distance"):
        raise ValueError(f"x must be 't' or 'distance'; got {x!r}")
    for w, df in runs.items():
        xs = df.t if x == "t" else cumulative_path_length(df)
        ax.semilogy(xs, df["det_cov"], color=colors[w], label=_wh(w), **line_kw)


def plot_lab_run(lab: LabRuns, w_h: float, *, letter: str, color: Any,
                 ellipses_every: int = 20, figsize: tuple[float, float] = (7.6, 4.4)) -> Figure:
    """Fig. 8 ``letter``: the lab run of weight ``w_h`` (a key of ``lab.runs``) on the lab map
    in grey, the true path and the estimate with its 2-sigma ellipses every ``ellipses_every``
    steps, titled with the data (emulated or real), the weight, its w_d, the steps and how the
    run ended. Returns the new figure."""
    df = lab.runs[w_h]
    fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    plot_map(ax, lab.field, cmap="Greys", label="B [nT]", alpha=0.8)
    plot_trajectory(ax, df, label="truth (mocap)" if lab.emulated else "mocap", color=color,
                    ellipses_every=ellipses_every)
    ax.legend(["truth", "estimate"], fontsize=8, loc="lower right")
    status = df.attrs.get("termination", "")
    ax.set_title(f"Fig. 8{letter} ({lab.tag}): lab run, {_wh(w_h)}, {lab.w_d_title([df])}\n"
                 f"{len(df)} steps, {status}; 2$\\sigma$ ellipses every {ellipses_every} steps",
                 fontsize=9)
    return fig


def plot_entropy_iqr(runs: Mapping[float, pd.DataFrame], marks: Mapping[tuple[str, float], Any],
                     compare: Sequence[float], colors: Mapping[float, Any], *, k: float = 1.5,
                     title: str = "") -> tuple[Figure, list[str]]:
    """Fig. 9a: one row per weight of ``compare``, one column per entropy estimator.

    Each panel is :func:`~magnav.viz.plotting.plot_iqr_panel` of ``marks[(estimator, w)]``
    (the marks of :func:`magnav.analysis.outliers.iqr_outlier_table`) over the distance
    travelled, titled with its outlier counts (all / at / after a resampling step); one legend
    for all panels above them, titled ``title``. The estimators drawn are those of
    :data:`~magnav.analysis.outliers.ENTROPY_ESTIMATORS` that have marks for every compared
    weight.

    Returns
    -------
    (Figure, list of str)
        The figure and the estimators drawn.
    """
    names = [e for e in ENTROPY_ESTIMATORS if all((e, float(w)) in marks for w in compare)]
    fig, axs = plt.subplots(len(compare), len(names),
                            figsize=(5.6 * len(names) + 0.6, 2.6 * len(compare) + 1.0),
                            layout="constrained", sharex=True, squeeze=False)
    legend: dict[str, Any] = {}
    for i, w in enumerate(compare):
        for j, name in enumerate(names):
            ax, m = axs[i, j], marks[(name, float(w))]
            plot_iqr_panel(ax, cumulative_path_length(runs[float(w)]), m,
                           color=colors[float(w)], k=k)
            o, at, after = (m[c].to_numpy() for c in ("outlier", "at_resampling",
                                                      "after_resampling"))
            ax.set_title(f"{_wh(w)}, {ESTIMATOR_TITLES[name]}: {int(o.sum())} outliers, "
                         f"{int((o & at).sum())} at / {int((o & after).sum())} after "
                         "resampling", fontsize=9)
            for h, text in zip(*ax.get_legend_handles_labels(), strict=True):
                legend.setdefault(text, h)
    for ax in axs[-1]:
        ax.set_xlabel("distance travelled [m]")
    fig.legend(legend.values(), legend.keys(), fontsize=8, ncols=4, loc="outside upper center",
               title=title, title_fontsize=10)
    return fig, names
