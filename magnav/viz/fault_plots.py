"""The fault notebook's figures: error traces per fault and filter (Fig. 12), the bias-aware
filter under offsets and drift, and the KLD particle count after a kidnap (Fig. 12b)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

__all__ = ["FILTER_COLORS", "fault_traces_figure", "bias_kld_figure"]

#: Line colour of each filter of :data:`magnav.analysis.fault_table.FILTERS`.
FILTER_COLORS = {"paper": "tab:red", "robust": "tab:blue", "fogm": "tab:green"}


def fault_traces_figure(cases: Mapping[str, tuple[str, list]], filters: Sequence[str],
                        run: Callable[[str, list, str], pd.DataFrame | None],
                        fault_step: int) -> Figure:
    """One panel per fault case: the position error [m] of each filter (``run(scene, faults,
    filter)`` gives its frame, None when the run raised), ticks where ``filter_status`` is not
    "ok", the fault's steps shaded."""
    fig, axes = plt.subplots(1, len(cases), figsize=(4.0 * len(cases), 3.2), sharey=False)
    for ax, (name, (scene, faults)) in zip(np.atleast_1d(axes), cases.items(), strict=True):
        for filt in filters:
            color = FILTER_COLORS.get(filt, "0.4")
            df = run(scene, faults, filt)
            if df is None:
                ax.plot([], [], color=color, label=f"{filt}: raised")
                continue
            ax.plot(df.step, df.err, color=color, label=filt)
            bad = df[df.filter_status != "ok"]
            ax.plot(bad.step, [0.0] * len(bad), "|", color=color, ms=8)
        f = faults[0]
        lo = getattr(f, "start", getattr(f, "step", fault_step))
        ax.axvspan(lo, lo + getattr(f, "steps", 1), color="0.85")
        ax.set_title(name)
        ax.set_xlabel("step")
        ax.set_yscale("symlog", linthresh=0.1)
    first = np.atleast_1d(axes)[0]
    first.set_ylabel("position error [m]")
    first.legend(loc="upper left")
    fig.tight_layout()
    return fig


def bias_kld_figure(table: pd.DataFrame, trace: pd.DataFrame, kidnap_step: int,
                    title: str, limit: float = 1.2) -> Figure:
    """Left: RMSE over the fault-free RMSE per offset/drift case, the paper's filter against
    the bias-aware one (``table``: :func:`magnav.analysis.bias_faults.bias_table`; log scale,
    ``limit`` dotted). Right: ``n_particles`` and the position error of ``trace`` (a KLD run)
    around the kidnap at ``kidnap_step``."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.0, 3.6), width_ratios=[1.3, 1.0])
    cases = table[table.fault != "none"]
    paper = cases[cases["filter"] == "paper"]
    labels = [f if f.endswith("(lab)") else f"{f} (synthetic)" for f in paper.fault]
    for j, filt in enumerate(("paper", "fogm")):
        vals = cases[cases["filter"] == filt].rmse_ratio.to_numpy()
        ax.bar(np.arange(len(vals)) + 0.4 * (j - 0.5), vals, width=0.4,
               color=FILTER_COLORS[filt], label=filt)
    ax.axhline(limit, color="k", ls=":", lw=1)
    ax.set_xticks(range(len(labels)), labels, rotation=20, ha="right", fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("RMSE / fault-free RMSE")
    ax.legend()
    bx.plot(trace.step, trace.n_particles, color="tab:purple", label="particle count (KLD)")
    bx.axvline(kidnap_step, color="0.6", ls="--", lw=1)
    bx.set_xlabel("step")
    bx.set_ylabel("particles")
    bx2 = bx.twinx()
    bx2.plot(trace.step, trace.err, color="0.3", lw=0.8)
    bx2.set_ylabel("position error [m] (grey)")
    bx.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
