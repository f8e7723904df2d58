r"""Bilinear interpolation on a regular grid: the hot path of :class:`magnav.maps.grid.GridMap`.

For a point with fractional grid coordinates :math:`t_x = (x - x_0)/\Delta x`,
:math:`t_y = (y - y_0)/\Delta y`, cell :math:`(i, j) = (\lfloor t_x\rfloor, \lfloor t_y\rfloor)`
(the last cell on the far edges) and :math:`f = t - (i, j)`,

.. math::
    B = (1 - f_y)\,[(1 - f_x) B_{j,i} + f_x B_{j,i+1}] + f_y\,[(1 - f_x) B_{j+1,i}
        + f_x B_{j+1,i+1}]  \quad [\mathrm{nT}],

written in the weighted form (node values come back exactly, also on the last node).
:func:`bilinear_points` is the array form, :func:`bilinear_point` the same operations in the
same order on Python floats (one reading per step of a simulation: about 1 us instead of
the array form's tens of us; bit-for-bit the same value, tested). Both take points known to
be inside the map; ``snap`` moves grid coordinates within :data:`SNAP` (relative) of a node
onto it, so a query on a node returns the node value bit for bit despite rounding in
:math:`(x - x_0)/\Delta x`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["SNAP", "bilinear_points", "bilinear_point"]

#: relative distance of a grid coordinate to an integer below which it is snapped onto it
SNAP = 1e-12


def bilinear_points(px: NDArray, py: NDArray, x0: float, y0: float, dx: float, dy: float,
                    nx: int, ny: int, vflat: NDArray, snap: bool = True) -> NDArray:
    """Bilinear values [nT] at points (arrays, same shape) inside the map; ``vflat`` is the
    row-major (ny, nx) node array raveled."""
    tx = (px - x0) / dx
    ty = (py - y0) / dy
    for t in (tx, ty) if snap else ():
        r = np.rint(t)
        np.copyto(t, r, where=np.abs(t - r) <= SNAP * np.maximum(1.0, r))
    i = tx.astype(np.intp)
    np.minimum(i, nx - 2, out=i)
    j = ty.astype(np.intp)
    np.minimum(j, ny - 2, out=j)
    tx -= i
    ty -= j
    k = j * nx + i
    gx = 1.0 - tx
    a = gx * vflat[k]
    a += tx * vflat[k + 1]
    k += nx
    b = gx * vflat[k]
    b += tx * vflat[k + 1]
    b *= ty
    ty -= 1.0
    ty *= -1.0
    a *= ty
    a += b
    return a


def _snapped(t: float) -> float:
    r = float(round(t))  # round half to even, as numpy.rint
    return r if abs(t - r) <= SNAP * max(1.0, r) else t


def bilinear_point(px: float, py: float, x0: float, y0: float, dx: float, dy: float,
                   nx: int, ny: int, vflat: NDArray) -> float:
    """:func:`bilinear_points` (with ``snap``) of one point inside the map, on floats."""
    tx = _snapped((px - x0) / dx)
    ty = _snapped((py - y0) / dy)
    i = min(int(tx), nx - 2)
    j = min(int(ty), ny - 2)
    tx -= i
    ty -= j
    k = j * nx + i
    v00, v10 = float(vflat[k]), float(vflat[k + 1])
    v01, v11 = float(vflat[k + nx]), float(vflat[k + nx + 1])
    gx = 1.0 - tx
    a = gx * v00
    a += tx * v10
    b = gx * v01
    b += tx * v11
    b *= ty
    ty = (ty - 1.0) * -1.0
    return a * ty + b
