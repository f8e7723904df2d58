"""The compiled (numba) twins of the numpy reference: private, imported only by the backend
seam (:mod:`magnav.estimation.backend`). The JIT cache folder and the vectorisable exponential
are :mod:`magnav._numba.base`, which every kernel module imports first."""
