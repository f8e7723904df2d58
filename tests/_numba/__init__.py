"""Tests of the compiled kernels (magnav._numba)."""
