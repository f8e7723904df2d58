"""Maps: :class:`~magnav.maps.grid.GridMap` (bilinear and bicubic evaluation,
:mod:`~magnav.maps.grid`, :mod:`~magnav.maps.bilinear`), survey rows to grids
(:mod:`~magnav.maps.gridding`), the paper's synthetic map (:mod:`~magnav.maps.synthetic`) and
seeded random anomaly maps (:mod:`~magnav.maps.random_maps`).

``magnav.maps`` was a module before the subpackages: its old names still resolve here for one
release, with a DeprecationWarning (:mod:`magnav._compat`).
"""

from magnav._compat import package_getattr

__getattr__ = package_getattr(__name__)
