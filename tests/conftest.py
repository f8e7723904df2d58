"""Shared pytest configuration.

* BLAS/OpenMP pools are pinned to one thread, as ``make test`` does, so that plain ``pytest``
  is as fast (the heading model's dense least squares runs ~50x slower on two BLAS threads
  of this 2-core machine) and timings do not depend on the caller's environment. The
  environment variables reach the notebook kernels and other subprocesses; threadpoolctl
  limits the pools already loaded in this process.
* External data: the shared read-only folder beside the project when it exists (as in CI)
  and the caller has not pointed MAGNAV_DATA_DIR elsewhere; otherwise pooch fetches into a
  cache.
"""

import os
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(1)

_shared = Path(__file__).resolve().parents[2] / "shared" / "data"
if _shared.is_dir():
    os.environ.setdefault("MAGNAV_DATA_DIR", str(_shared))
