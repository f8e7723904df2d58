"""Maps: :class:`~magnav.maps.grid.GridMap` (bilinear and bicubic evaluation,
:mod:`~magnav.maps.grid`, :mod:`~magnav.maps.bilinear`), survey rows to grids
(:mod:`~magnav.maps.gridding`), the paper's synthetic map (:mod:`~magnav.maps.synthetic`) and
seeded random anomaly maps (:mod:`~magnav.maps.random_maps`); survey processing: upward
continuation (:func:`~magnav.maps.continuation.upward_continue`), IGRF core-field removal
(:func:`~magnav.maps.core_field.remove_core_field`) and masked grids of flight lines
(:class:`~magnav.maps.masked.MaskedGridMap`).

``magnav.maps`` was a module before the subpackages: its old names still resolve here for one
release, with a DeprecationWarning (:mod:`magnav._compat`).
"""

import importlib

from magnav._compat import package_getattr

#: Names of this package's modules served at ``magnav.maps.<name>``.
_PUBLIC = {"upward_continue": "magnav.maps.continuation",
           "remove_core_field": "magnav.maps.core_field",
           "igrf_total_field": "magnav.maps.core_field",
           "MaskedGridMap": "magnav.maps.grid"}
_old_getattr = package_getattr(__name__)


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    return _old_getattr(name)
