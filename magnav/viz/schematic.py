"""The paper's Fig. 2: the workspace, the inertial frame and the robot's body frame.

Matplotlib only (safe under the Agg backend).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Arc, FancyArrowPatch, Polygon, Rectangle

from magnav.maps.grid import GridMap
from magnav.viz.plotting import plot_map

__all__ = ["plot_frames_schematic"]


def _arrow(ax: Axes, p0: Sequence[float], p1: Sequence[float], color: str, lw: float = 1.8,
           zorder: int = 4) -> FancyArrowPatch:
    a = FancyArrowPatch(tuple(p0), tuple(p1), arrowstyle="-|>", mutation_scale=14, lw=lw,
                        color=color, zorder=zorder, shrinkA=0, shrinkB=0)
    ax.add_patch(a)
    return a


def plot_frames_schematic(ax: Axes, *, pose: Sequence[float] = (2.0, 1.5, 0.6),
                          field: GridMap | None = None,
                          workspace: Sequence[float] = (0.0, 6.0, 0.0, 4.5)) -> dict[str, Any]:
    r"""The paper's Fig. 2: workspace :math:`W`, inertial frame, robot body frame, heading.

    Draws the workspace rectangle, the inertial frame :math:`F_W` (axes :math:`x_I, y_I`) at
    the origin, a robot body at ``pose`` with its body frame (:math:`x_B, y_B`) rotated by the
    heading :math:`\theta`, and an arc from the :math:`x_I` direction to :math:`x_B` labelled
    :math:`\theta`. Labels use mathtext (no LaTeX needed).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    pose : (float, float, float)
        Robot ``(x [m], y [m], theta [rad])``.
    field : GridMap, optional
        Map drawn faintly underneath (no colour bar); its extent replaces ``workspace``.
    workspace : (xmin, xmax, ymin, ymax)
        Workspace rectangle [m] when no ``field`` is given.

    Returns
    -------
    dict
        The main artists: ``"workspace"``, ``"robot"``, ``"arc"``.
    """
    px, py, th = (float(v) for v in pose)
    if field is not None:
        plot_map(ax, field, colorbar=False, alpha=0.45)
        x0, x1, y0, y1 = field.extent
    else:
        x0, x1, y0, y1 = (float(v) for v in workspace)
    w, h = x1 - x0, y1 - y0
    s = 0.12 * min(w, h)  # a length scale for arrows and the robot

    ws = Rectangle((x0, y0), w, h, fill=False, lw=1.5, ec="0.2", zorder=3)
    ax.add_patch(ws)
    ax.text(x1 - 0.03 * w, y1 - 0.04 * h, r"$W$", ha="right", va="top", fontsize=15,
            color="0.2")

    # inertial frame F_W at the origin
    o = (0.0, 0.0)
    L = 2.2 * s
    _arrow(ax, o, (L, 0.0), "tab:blue")
    _arrow(ax, o, (0.0, L), "tab:blue")
    ax.plot([0.0], [0.0], "o", color="tab:blue", ms=4, zorder=5)
    ax.text(L + 0.06 * s, -0.05 * s, r"$x_I$", color="tab:blue", fontsize=13, ha="left",
            va="top")
    ax.text(-0.12 * s, L, r"$y_I$", color="tab:blue", fontsize=13, ha="right", va="top")
    ax.text(-0.12 * s, -0.12 * s, r"$F_W$", color="tab:blue", fontsize=13, ha="right",
            va="top")

    # robot body: a rounded-off rectangle rotated by theta, with a wedge at its front
    c, sn = math.cos(th), math.sin(th)
    R = np.array([[c, -sn], [sn, c]])
    hl, hw = 0.75 * s, 0.5 * s
    body = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]]) @ R.T + (px, py)
    robot = Polygon(body, closed=True, fc="0.85", ec="0.15", lw=1.3, zorder=4)
    ax.add_patch(robot)
    nose = np.array([[0.35 * hl, -0.45 * hw], [0.9 * hl, 0.0], [0.35 * hl, 0.45 * hw]])
    ax.add_patch(Polygon(nose @ R.T + (px, py), closed=True, fc="0.4", ec="none", zorder=5))

    # body frame
    Lb = 1.9 * s
    xb = (px + Lb * c, py + Lb * sn)
    yb = (px - Lb * sn, py + Lb * c)
    _arrow(ax, (px, py), xb, "tab:red", zorder=6)
    _arrow(ax, (px, py), yb, "tab:red", zorder=6)
    ax.text(xb[0] + 0.15 * s * c, xb[1] + 0.15 * s * sn, r"$x_B$", color="tab:red",
            fontsize=13, ha="left", va="bottom")
    ax.text(yb[0] - 0.15 * s * sn, yb[1] + 0.15 * s * c, r"$y_B$", color="tab:red",
            fontsize=13, ha="right", va="bottom")

    # heading: reference line parallel to x_I and arc from it to x_B
    ax.plot([px, px + 2.3 * s], [py, py], ls=":", color="0.3", lw=1.0, zorder=4)
    r_arc = 1.45 * s
    arc = Arc((px, py), 2 * r_arc, 2 * r_arc, angle=0.0, theta1=min(0.0, math.degrees(th)),
              theta2=max(0.0, math.degrees(th)), color="0.15", lw=1.2, zorder=6)
    ax.add_patch(arc)
    mid = 0.5 * th
    ax.text(px + 1.12 * r_arc * math.cos(mid) + 0.08 * s, py + 1.12 * r_arc * math.sin(mid),
            r"$\theta$", fontsize=14, ha="left", va="center", zorder=6)
    ax.plot([px], [py], "o", color="tab:red", ms=3.5, zorder=7)
    ax.annotate(r"$(x, y)$", (px, py), xytext=(px + 0.2 * s, py - 0.9 * s), fontsize=11,
                ha="left", va="top", color="0.15", zorder=7)

    pad = 0.08 * max(w, h)
    ax.set_xlim(min(x0, -0.6 * s) - pad, x1 + pad)
    ax.set_ylim(min(y0, -0.6 * s) - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return {"workspace": ws, "robot": robot, "arc": arc}
