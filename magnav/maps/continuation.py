r"""Upward continuation of a map: the field a higher flight sees.

Above the sources the anomaly is harmonic, and in the wavenumber domain continuing it upward by
:math:`\Delta z` multiplies each wavenumber :math:`k = |\mathbf k|` [rad/m] by
:math:`e^{-k \Delta z}` (Blakely 1995, eq. 12.8):

.. math::

    \hat B(\mathbf k, z + \Delta z) = e^{-|\mathbf k| \Delta z}\, \hat B(\mathbf k, z).

:func:`upward_continue` applies this through :func:`harmonica.upward_continuation` on an
:class:`xarray.DataArray` of the grid, padded first (:func:`xrft.pad`, a third of the grid on
each side, as harmonica's documentation recommends) and unpadded after, so that the FFT's
periodic wrap-around does not leak the opposite edge into the map. The mean is taken out before
padding and put back after (the :math:`k = 0` term, which continuation keeps).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from magnav.maps.grid import GridMap, MaskedGridMap

__all__ = ["upward_continue", "PAD_FRACTION", "with_values"]

#: Padding on each side of the grid, as a fraction of its size along that axis.
PAD_FRACTION = 1.0 / 3.0
#: The GridMap attributes (crs, altitude, units, attrs) carried over to a derived map when the
#: map has them.
_META = ("crs", "altitude", "units", "attrs")


def with_values(field: GridMap, values: np.ndarray, **meta) -> GridMap:
    """A map like ``field`` (same grid, interpolation, ``outside``, and crs/altitude/units/attrs
    where the map has them, ``meta`` overriding them) with new node ``values`` [nT]; a
    :class:`~magnav.maps.masked.MaskedGridMap` keeps its mask."""
    kw = {k: getattr(field, k) for k in _META if hasattr(field, k)}
    kw.update({k: v for k, v in meta.items() if k in kw})
    mask = getattr(field, "mask", None)
    if mask is not None:
        return MaskedGridMap(field.x, field.y, values, mask, distance=field.distance,
                             max_distance=field.max_distance, method=field.method,
                             outside=field.outside, **kw)
    return type(field)(field.x, field.y, values, method=field.method, outside=field.outside,
                       **kw)


def _check_dz(dz) -> float:
    if isinstance(dz, (str, bytes, bool)) or not np.isscalar(dz) or not np.isreal(dz):
        raise TypeError(f"dz must be a real number of metres; got {dz!r}")
    dz = float(dz)
    if not math.isfinite(dz):
        raise ValueError(f"dz must be finite; got {dz}")
    if dz < 0:
        raise ValueError(f"dz must be >= 0 (upward); got {dz} m: downward continuation "
                         "amplifies noise without bound and is not supported")
    return dz


def upward_continue(field: GridMap, dz: float) -> GridMap:
    r"""The map continued upward by ``dz`` [m]: the field at its altitude + ``dz``.

    Parameters
    ----------
    field : GridMap
        A total-field anomaly (or any harmonic field) [nT] on a uniform grid [m], every node
        finite (a masked map is refused: the FFT needs the whole grid).
    dz : float
        Height gain [m], finite and >= 0 (0 returns a copy).

    Returns
    -------
    GridMap
        On the same grid, with the same interpolation and ``outside``; with the ``altitude``
        attribute raised by ``dz`` when the map has one.

    Raises
    ------
    TypeError
        ``dz`` not a real number, or ``field`` not a GridMap.
    ValueError
        ``dz`` negative or not finite, or ``field`` with masked cells.

    Notes
    -----
    :math:`\hat B(\mathbf k, z + \Delta z) = e^{-|\mathbf k|\Delta z}\hat B(\mathbf k, z)`
    (module docstring). Near the edges the result is less accurate than inside (the padding
    is a guess of the field beyond the map): trust it from about ``dz`` in from the edges.
    """
    if not isinstance(field, GridMap):
        raise TypeError(f"field must be a GridMap; got {type(field).__name__}")
    dz = _check_dz(dz)
    mask = getattr(field, "mask", None)
    if mask is not None and mask.any():
        raise ValueError(f"field has {int(mask.sum())} masked node(s): upward continuation "
                         "needs every node (grid the survey with a larger max_distance)")
    altitude = getattr(field, "altitude", None)
    meta = {} if altitude is None else {"altitude": float(altitude) + dz}
    values = np.asarray(field.values, dtype=float)
    if dz == 0.0:
        return with_values(field, values.copy(), **meta)
    import harmonica as hm
    import xarray as xr
    import xrft

    mean = float(values.mean())
    grid = xr.DataArray(values - mean, coords={"northing": field.y, "easting": field.x},
                        dims=("northing", "easting"))
    pad = {"easting": max(1, round(PAD_FRACTION * field.x.size)),
           "northing": max(1, round(PAD_FRACTION * field.y.size))}
    with warnings.catch_warnings():  # xrft's and harmonica's notes about their own defaults
        warnings.simplefilter("ignore", FutureWarning)
        padded = xrft.pad(grid, pad)
        up = xrft.unpad(hm.upward_continuation(padded, height_displacement=dz), pad)
    out = np.asarray(up.values, dtype=float) + mean
    if out.shape != values.shape or not np.all(np.isfinite(out)):
        raise RuntimeError("upward continuation produced a grid of the wrong shape or with "
                           "NaN/inf values")
    return with_values(field, out, **meta)
