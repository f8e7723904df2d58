"""Survey rows to a regular grid: the nodes of a survey taken on a grid, in any order.

:func:`grid_from_points` is what :meth:`magnav.maps.GridMap.from_points` uses; it matches
rows to nodes by rounding and refuses duplicates and gaps instead of filling them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["grid_from_points"]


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
