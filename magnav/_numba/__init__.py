"""magnav._numba."""
