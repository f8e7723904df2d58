"""Survey rows to a regular grid: the nodes of a survey taken on a grid, in any order.

:func:`grid_from_points` is what :meth:`magnav.maps.grid.GridMap.from_points` uses; it matches
rows to nodes by rounding and refuses duplicates and gaps instead of filling them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

__all__ = ["grid_from_points", "grid_from_scattered", "SCATTER_FACTOR", "MAX_NODES"]

#: Survey points whose distinct x and y values span more than this many times as many nodes as
#: there are points are scattered, not a (gappy) grid.
SCATTER_FACTOR = 2
#: Largest grid :func:`grid_from_scattered` builds (nodes; 8 bytes each).
MAX_NODES = 25_000_000


def _fmt(v: float) -> str:
    return f"{float(v):g}"


def grid_from_points(x: ArrayLike, y: ArrayLike, b: ArrayLike, *, decimals: int = 6
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(xs, ys, grid)``: the unique rounded node coordinates [m] and values (ny, nx) [nT].

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Survey coordinates [m]; rounded to ``decimals`` decimals to identify grid nodes.
    b : array_like, shape (n,)
        Field [nT] at each survey point.
    decimals : int
        Rounding of the coordinates before matching nodes.

    Raises
    ------
    ValueError
        Inputs of different lengths or not 1-D, NaN in any input, a node surveyed more than
        once, or a node missing.
    """
    xa, ya, ba = (np.asarray(a, dtype=float) for a in (x, y, b))
    if not (xa.ndim == ya.ndim == ba.ndim == 1) or not (xa.size == ya.size == ba.size):
        raise ValueError(f"x, y, b must be 1-D of equal length, got shapes {xa.shape}, "
                         f"{ya.shape}, {ba.shape}")
    for name, a in (("x", xa), ("y", ya), ("b", ba)):
        n_bad = int(np.sum(~np.isfinite(a)))
        if n_bad:
            raise ValueError(f"{name} contains {n_bad} NaN/inf value(s)")
    xr, yr = np.round(xa, decimals), np.round(ya, decimals)
    xs, ix = np.unique(xr, return_inverse=True)
    ys, iy = np.unique(yr, return_inverse=True)
    if xs.size * ys.size > SCATTER_FACTOR * xa.size:
        raise ValueError(f"the {xa.size} survey points are scattered, not on a grid: they have "
                         f"{xs.size} distinct x and {ys.size} distinct y values (a grid of "
                         f"{xs.size * ys.size} nodes) after rounding to {decimals} decimals; "
                         "grid them with GridMap.from_scattered(x, y, b, resolution)")
    counts = np.zeros((ys.size, xs.size), dtype=np.intp)
    np.add.at(counts, (iy, ix), 1)
    if np.any(counts > 1):
        j, i = np.argwhere(counts > 1)[0]
        raise ValueError(f"duplicate node: ({_fmt(xs[i])}, {_fmt(ys[j])}) appears "
                         f"{counts[j, i]} times; {int(np.sum(counts > 1))} node(s) duplicated")
    if np.any(counts == 0):
        j, i = np.argwhere(counts == 0)[0]
        raise ValueError(f"{int(np.sum(counts == 0))} of {xs.size}*{ys.size} = {counts.size} "
                         f"grid nodes are missing, e.g. ({_fmt(xs[i])}, {_fmt(ys[j])}); "
                         f"the survey has {xs.size} distinct x and {ys.size} distinct y "
                         f"values after rounding to {decimals} decimals: a coordinate slightly "
                         "off the grid adds a value (round the survey, or lower decimals)")
    grid = np.empty((ys.size, xs.size), dtype=float)
    grid[iy, ix] = ba
    return xs, ys, grid


def grid_from_scattered(x: ArrayLike, y: ArrayLike, b: ArrayLike, resolution: float, *,
                        fill: str = "nearest"
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(xs, ys, grid)``: a scattered survey interpolated onto a regular grid.

    Piecewise-linear interpolation on the Delaunay triangulation of the points
    (:class:`scipy.interpolate.LinearNDInterpolator`, memory O(n) in the points plus the grid);
    nodes outside the points' convex hull take the nearest point's value (``fill="nearest"``)
    or make it an error (``fill="raise"``).

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Survey coordinates [m].
    b : array_like, shape (n,)
        Field [nT].
    resolution : float
        Grid spacing [m]; the grid spans the points' bounding box.
    fill : {"nearest", "raise"}
        What nodes outside the convex hull get.
    """
    xa, ya, ba = (np.asarray(a, dtype=float) for a in (x, y, b))
    if not (xa.ndim == ya.ndim == ba.ndim == 1) or not (xa.size == ya.size == ba.size):
        raise ValueError(f"x, y, b must be 1-D of equal length, got shapes {xa.shape}, "
                         f"{ya.shape}, {ba.shape}")
    if xa.size < 3:
        raise ValueError(f"need at least 3 survey points to grid; got {xa.size}")
    for name, a in (("x", xa), ("y", ya), ("b", ba)):
        n_bad = int(np.sum(~np.isfinite(a)))
        if n_bad:
            raise ValueError(f"{name} contains {n_bad} NaN/inf value(s)")
    if isinstance(resolution, (str, bytes, bool)) or not np.isscalar(resolution) or not (
            np.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number of metres; got {resolution!r}")
    if fill not in ("nearest", "raise"):
        raise ValueError(f"fill must be 'nearest' or 'raise'; got {fill!r}")
    nx = int(np.floor((xa.max() - xa.min()) / resolution)) + 1
    ny = int(np.floor((ya.max() - ya.min()) / resolution)) + 1
    if nx < 2 or ny < 2:
        raise ValueError(f"resolution={resolution!r} m leaves fewer than 2 nodes along x or y "
                         f"(the points span {xa.max() - xa.min():g} x {ya.max() - ya.min():g} m)")
    if nx * ny > MAX_NODES:
        raise ValueError(f"resolution={resolution!r} m gives a {nx} x {ny} grid "
                         f"({nx * ny} nodes > {MAX_NODES}): choose a coarser resolution")
    xs = xa.min() + resolution * np.arange(nx)
    ys = ya.min() + resolution * np.arange(ny)
    pts = np.column_stack([xa, ya])
    gx, gy = np.meshgrid(xs, ys)
    grid = LinearNDInterpolator(pts, ba)(gx, gy)
    out = np.isnan(grid)
    if out.any():
        if fill == "raise":
            raise ValueError(f"{int(out.sum())} grid nodes lie outside the survey's convex hull")
        grid[out] = NearestNDInterpolator(pts, ba)(gx[out], gy[out])
    return xs, ys, grid
