r"""Numba foundations shared by the compiled kernels: the JIT cache folder and a vectorisable exp.

JIT cache. Every kernel is ``@njit(cache=True)``; the cache folder is ``NUMBA_CACHE_DIR`` if
it is set before :mod:`numba` is first imported (the Makefile exports
``NUMBA_CACHE_DIR=$(CURDIR)/.venv/numba-cache``: the cache lives and dies with the virtual
environment and is shared by the tests, ``make bench`` and the notebooks' kernels, which
inherit the variable), else ``$MAGNAV_CACHE_DIR/numba``, else the user cache folder
``platformdirs.user_cache_dir("magnav")/numba`` (``~/.cache/magnav/numba`` on Linux);
:func:`cache_dir` tells which. Every magnav module that uses numba imports this one first.

Exponential. ``exp`` of a loop is a call to libm that LLVM cannot vectorise; :func:`_exp` is an
inlined Cody-Waite reduction :math:`x = -n\ln2 + r`, :math:`|r| \le \ln2/2`, a degree-13 Taylor
polynomial (truncation < 6e-18 relative) and an exact :math:`2^{-n}` (built from its bits), valid
on [-700, 0] (callers clip there, as the numpy kernels do): relative error a few ulp (tested
against :func:`numpy.exp`), and the loops vectorise.
"""

from __future__ import annotations

import math
import os
from pathlib import Path


def cache_dir() -> str:
    """The folder of numba's on-disk cache (see the module docstring)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    if os.environ.get("MAGNAV_CACHE_DIR"):
        return str(Path(os.environ["MAGNAV_CACHE_DIR"]) / "numba")
    import platformdirs

    return str(Path(platformdirs.user_cache_dir("magnav")) / "numba")


os.environ.setdefault("NUMBA_CACHE_DIR", cache_dir())

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, types  # noqa: E402
from numba.extending import intrinsic  # noqa: E402

__all__ = ["cache_dir", "fast_exp", "FASTMATH", "TWO_PI", "NUMBA_VERSION"]

NUMBA_VERSION = numba.__version__
TWO_PI = 2.0 * math.pi
_TINY = 1e-280
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_LOG2E = 1.4426950408889634
#: fast-math flags of the summing kernels: reassociation only (vectorised sums); no
#: assumption about NaN/inf, which the kernels see (-inf log-weights, off-map particles)
FASTMATH = {"reassoc", "nsz"}
_INV_FACT = np.array([1.0 / math.factorial(k) for k in range(14)])
_C = tuple(float(c) for c in _INV_FACT)

@intrinsic
def _f64_from_bits(typingctx, x):
    """Reinterpret an int64 as the float64 with the same bits (an LLVM bitcast)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return sig, codegen


@njit(cache=True, inline="always")
def _exp(x):
    """exp(x) for x in [-700, 0] (see the module docstring); vectorisable."""
    n = int(x * -_LOG2E + 0.5)
    r = x + n * _LN2_HI + n * _LN2_LO
    p = _C[13]
    p = p * r + _C[12]
    p = p * r + _C[11]
    p = p * r + _C[10]
    p = p * r + _C[9]
    p = p * r + _C[8]
    p = p * r + _C[7]
    p = p * r + _C[6]
    p = p * r + _C[5]
    p = p * r + _C[4]
    p = p * r + _C[3]
    p = p * r + _C[2]
    p = p * r + _C[1]
    p = p * r + _C[0]
    return p * _f64_from_bits((1023 - n) << 52)  # 2^-n, exact


@njit(cache=True)
def fast_exp(x):
    """:func:`_exp` elementwise over a 1-D array clipped to [-700, 0] (for the tests)."""
    out = np.empty(x.size)
    for k in range(x.size):
        out[k] = _exp(min(max(x[k], -700.0), 0.0))
    return out


@njit(cache=True, inline="always")
def _wrap(a):
    """Wrap to (-pi, pi] as :func:`magnav.angles.wrap_angle`: pi - ((pi - a) mod 2 pi)."""
    return math.pi - (math.pi - a) % TWO_PI  # Python's float % has numpy.mod's convention


