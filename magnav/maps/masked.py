"""Masked cells of a :class:`~magnav.maps.grid.GridMap`: nodes that no survey data support.

:class:`MaskedMixin` holds the behaviour; :class:`magnav.maps.grid.MaskedGridMap` is
``MaskedMixin`` on :class:`~magnav.maps.grid.GridMap` (defined in :mod:`magnav.maps.grid`,
which this module does not import, so that ``GridMap.from_scattered`` can build one).

:meth:`GridMap.from_scattered <magnav.maps.grid.GridMap.from_scattered>` masks the nodes
farther than ``max_distance`` [m] from every survey point (between distant flight lines, beyond
the ends of the lines) instead of inventing values there. The masked nodes are NaN in
:attr:`MaskedGridMap.values`; :attr:`MaskedGridMap.mask` and :attr:`MaskedGridMap.distance`
record which nodes and why.

A query in a masked cell (whose value depends on a masked node: a corner of its cell with a
nonzero bilinear weight; for the gradient any corner of its cell) is treated like a query
outside the map, by the map's ``outside`` mode: ``"raise"`` raises a :class:`ValueError` naming
the point, ``"nan"`` returns NaN, ``"nearest"`` returns the value of the nearest unmasked node
(the fill of the masked nodes, :attr:`MaskedGridMap.filled_values`).
:meth:`~MaskedGridMap.evaluate_clamped` (the particle filter's path) reports such points as not
inside the map, so ``off_map="reject"`` rejects them.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

__all__ = ["MaskedMixin", "deprecated_cubic"]


def deprecated_cubic(method: str, interpolation: str) -> tuple[str, str]:
    """``(method, interpolation)`` of ``GridMap.from_scattered``: ``method="cubic"`` (which
    meant the map's interpolation before ``method`` became the gridder) still works, as
    ``method="linear", interpolation="cubic"``, with a DeprecationWarning."""
    if method == "cubic":
        warnings.warn("GridMap.from_scattered(method='cubic') is deprecated: method is now the "
                      "gridder ('linear' | 'spline'); use interpolation='cubic'",
                      DeprecationWarning, stacklevel=3)
        if interpolation not in ("linear", "cubic"):
            raise ValueError(f"interpolation must be 'linear' or 'cubic'; got {interpolation!r}")
        return "linear", "cubic"
    return method, interpolation


def _fmt(v: float) -> str:
    return f"{float(v):g}"


class MaskedMixin:
    """A :class:`~magnav.maps.grid.GridMap` whose ``mask`` nodes [True = no data] are NaN
    (mixed into :class:`magnav.maps.grid.MaskedGridMap`).

    Parameters
    ----------
    x, y
        Node coordinates [m], as for :class:`~magnav.maps.grid.GridMap`.
    values : array_like, shape (ny, nx)
        Field [nT]; finite at every unmasked node (masked nodes may hold anything, NaN included).
    mask : array_like of bool, shape (ny, nx)
        True at the masked nodes; at least one node must be unmasked.
    distance : array_like, shape (ny, nx), optional
        Distance [m] from each node to the nearest survey point (recorded, not used).
    max_distance : float, optional
        The distance [m] beyond which the nodes were masked (recorded, not used).
    method, outside, **kwargs
        As for :class:`~magnav.maps.grid.GridMap` (``outside`` also governs masked cells, see
        the module docstring).

    Raises
    ------
    ValueError
        ``mask`` or ``distance`` of the wrong shape, every node masked, or a NaN/inf value at
        an unmasked node.
    """

    def __init__(self, x: ArrayLike, y: ArrayLike, values: ArrayLike, mask: ArrayLike, *,
                 distance: ArrayLike | None = None, max_distance: float | None = None,
                 method: str = "linear", outside: str = "raise", **kwargs: Any) -> None:
        v = np.array(values, dtype=float)
        m = np.asarray(mask)
        if m.dtype != bool:
            raise TypeError(f"mask must be a boolean array; got dtype {m.dtype}")
        if m.shape != v.shape:
            raise ValueError(f"mask has shape {m.shape} but values has shape {v.shape}")
        if m.all():
            raise ValueError("mask masks every node: no survey data support the grid")
        bad = ~np.isfinite(v) & ~m
        if bad.any():
            raise ValueError(f"values contains {int(bad.sum())} NaN/inf entries at unmasked "
                             "nodes; only masked nodes may be NaN")
        if m.any():  # masked nodes take the value of the nearest unmasked node
            _, (jj, ii) = distance_transform_edt(m, return_distances=True, return_indices=True)
            v = v[jj, ii]
        super().__init__(x, y, v, method=method, outside=outside, **kwargs)
        self._mask = m.copy()
        self._mask.flags.writeable = False
        if distance is not None:
            d = np.array(distance, dtype=float)
            if d.shape != v.shape:
                raise ValueError(f"distance has shape {d.shape} but values has shape {v.shape}")
            d.flags.writeable = False
        else:
            d = None
        self._distance = d
        self.max_distance = None if max_distance is None else float(max_distance)
        self._any = bool(m.any())
        # a cell is masked when one of its corner nodes is
        self._cell_mask = m[:-1, :-1] | m[1:, :-1] | m[:-1, 1:] | m[1:, 1:]
        masked = np.where(m, np.nan, self._v)
        masked.flags.writeable = False
        self._masked_values = masked

    @property
    def values(self) -> NDArray[np.float64]:
        """Node values [nT], shape (ny, nx), NaN at the masked nodes (read-only)."""
        return self._masked_values

    @property
    def filled_values(self) -> NDArray[np.float64]:
        """Node values [nT] with each masked node set to its nearest unmasked node's value."""
        return self._v

    @property
    def mask(self) -> NDArray[np.bool_]:
        """True at the masked nodes, shape (ny, nx) (read-only)."""
        return self._mask

    @property
    def distance(self) -> NDArray[np.float64] | None:
        """Distance [m] from each node to the nearest survey point, or None if not recorded."""
        return self._distance

    def __repr__(self) -> str:
        return ("Masked" + super().__repr__()[:-1] + f", masked={int(self._mask.sum())} of "
                f"{self._mask.size} nodes, max_distance={self.max_distance})")

    def in_masked_cell(self, px: ArrayLike, py: ArrayLike, *, whole_cell: bool = False
                       ) -> NDArray[np.bool_]:
        """Whether each point (clamped onto the map) depends on a masked node: a corner of its
        cell with a nonzero bilinear weight, or (``whole_cell``, the gradient's rule) any
        corner of its cell."""
        px, py = np.broadcast_arrays(np.asarray(px, dtype=float), np.asarray(py, dtype=float))
        if not self._any:
            return np.zeros(px.shape, dtype=bool)
        cx = np.clip(px, self._x0, self._x1)
        cy = np.clip(py, self._y0, self._y1)
        i, fx = self._cell(cx, self._x0, self._dx, self._nx)
        j, fy = self._cell(cy, self._y0, self._dy, self._ny)
        if whole_cell:
            return self._cell_mask[j, i]
        m = self._mask
        return ((m[j, i] & (fx < 1) & (fy < 1)) | (m[j, i + 1] & (fx > 0) & (fy < 1))
                | (m[j + 1, i] & (fx < 1) & (fy > 0)) | (m[j + 1, i + 1] & (fx > 0) & (fy > 0)))

    def _apply_mask(self, px: ArrayLike, py: ArrayLike, *outs: NDArray,
                    whole_cell: bool = False) -> None:
        if not self._any:
            return
        bad = self.in_masked_cell(px, py, whole_cell=whole_cell) & self.contains(px, py)
        if not bad.any() or self.outside == "nearest":
            return
        if self.outside == "raise":
            k = int(np.argmax(bad.ravel()))
            qx, qy = np.broadcast_arrays(np.asarray(px, dtype=float),
                                         np.asarray(py, dtype=float))
            raise ValueError(
                f"query point ({_fmt(qx.ravel()[k])}, {_fmt(qy.ravel()[k])}) [index {k}] is in "
                f"a masked cell (no survey data within max_distance={self.max_distance} m; "
                f"{int(bad.sum())} point(s) masked; use outside='nan' to get NaN there)")
        for o in outs:
            o[bad] = np.nan

    # the methods below call GridMap's through super() (MaskedGridMap's MRO)

    def __call__(self, px: ArrayLike, py: ArrayLike) -> NDArray[np.float64]:
        """Field [nT] at the query points; masked cells as the module docstring says."""
        b = np.array(super().__call__(px, py), dtype=float)
        self._apply_mask(px, py, b)
        return b

    def gradient(self, px: ArrayLike, py: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Gradient [nT/m] as ``GridMap.gradient``; masked cells as for :meth:`__call__`."""
        gx, gy = super().gradient(px, py)
        gx, gy = np.array(gx, dtype=float), np.array(gy, dtype=float)
        self._apply_mask(px, py, gx, gy, whole_cell=True)
        return gx, gy

    def evaluate_clamped(self, px: ArrayLike, py: ArrayLike
                         ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """As ``GridMap.evaluate_clamped``, with points in masked cells not inside."""
        values, inside = super().evaluate_clamped(px, py)
        if self._any:
            inside = inside & ~self.in_masked_cell(px, py)
        return values, inside

    def gradient_magnitude(self):
        """:math:`|\\nabla B|` [nT/m] at the nodes, masked where this map is."""
        xx, yy = np.meshgrid(self._x, self._y)
        gx, gy = super().gradient(xx, yy)
        return type(self)(self._x, self._y, np.hypot(gx, gy), self._mask,
                          distance=self._distance, max_distance=self.max_distance)
