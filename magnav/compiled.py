r"""Compiled (numba) kernels of the filter step and the Boers entropy; ``backend="numba"``.

The numpy implementations (:mod:`magnav.filter`, :mod:`magnav.kernels`,
:mod:`magnav.planner`) stay the readable reference; these kernels compute the same numbers
(tested to 1e-12 / 1e-9 nats in ``tests/test_compiled.py``). Random numbers never come from
numba: the callers draw them from their :class:`numpy.random.Generator` with the same calls,
in the same order and the same shapes as the numpy path, and pass them in.

JIT cache. Every kernel is ``@njit(cache=True)``; the cache folder is ``NUMBA_CACHE_DIR`` if
it is set before :mod:`numba` is first imported, else ``$MAGNAV_CACHE_DIR/numba``, else the
user cache folder ``platformdirs.user_cache_dir("magnav")/numba`` (``~/.cache/magnav/numba``
on Linux); :func:`cache_dir` tells which. The first call of a fresh cache compiles (a few
seconds, :func:`warmup` returns the wall time); later processes load the machine code.

Exponential. ``exp`` of a loop is a call to libm that LLVM cannot vectorise; :func:`_exp` is an
inlined Cody-Waite reduction :math:`x = -n\ln2 + r`, :math:`|r| \le \ln2/2`, a degree-13 Taylor
polynomial (truncation < 6e-18 relative) and an exact :math:`2^{-n}` (built from its bits), valid on
[-700, 0] (callers clip there, as the numpy kernels do): relative error a few ulp (tested
against :func:`numpy.exp`), and the loops vectorise.

Cell list (:func:`log_predictive_cells`). The predicted means :math:`\mu_j = f(x_{k-1}^j, u)`
are binned in noise-scaled coordinates :math:`(x/\sigma_x, y/\sigma_y, \theta/\sigma_\theta)`
into cells of side at least r (``cutoff_sigma``; the heading axis is periodic with period
:math:`P = 2\pi/\sigma_\theta` and split into :math:`\lfloor P/r \rfloor` equal cells). Every
mean within r of a particle lies in one of the 27 cells around the particle's cell, so the sum
over those cells misses only terms with :math:`d_{ij} > r`, and the per-row bound of
:mod:`magnav.kernels`, :math:`\delta_i = \log(1 + e^{-r^2/2} W_{out,i} / s_i)`, holds with
:math:`W_{out,i}` the weight not summed (visited pairs beyond r are skipped and counted out).
Rows whose bound exceeds ``row_tol`` or whose sum underflows are recomputed over every mean.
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
from numpy.typing import NDArray  # noqa: E402

from magnav.params import DENSE_MAX_N  # noqa: E402

__all__ = ["cache_dir", "propagate", "update_terms",
           "log_predictive_cells", "log_predictive_all", "log_predictive", "BACKENDS",
           "check_backend", "fast_exp"]

BACKENDS = ("numpy", "numba")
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


def check_backend(backend: str) -> str:
    """Return ``backend`` if it is one of :data:`BACKENDS`, else raise ValueError."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}; got {backend!r}")
    return backend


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


@njit(cache=True)
def _propagate(p, noise, v, omega, dt, std, out):
    """out = unicycle mean of p under (v, omega) + noise * std, heading wrapped."""
    for i in range(p.shape[0]):
        th = p[i, 2]
        out[i, 0] = (p[i, 0] + v * math.cos(th) * dt) + noise[i, 0] * std[0]
        out[i, 1] = (p[i, 1] + v * math.sin(th) * dt) + noise[i, 1] * std[1]
        out[i, 2] = _wrap(_wrap(th + omega * dt) + noise[i, 2] * std[2])


def propagate(particles: NDArray, noise: NDArray, v: float, omega: float, motion) -> NDArray:
    r""":math:`x' = f(x, u) + \sigma\odot\epsilon` [m, m, rad] with standard-normal ``noise``
    (N, 3) drawn by the caller, as :meth:`magnav.models.MotionModel.sample`."""
    out = np.empty(particles.shape)
    _propagate(particles, noise, float(v), float(omega), motion.dt, motion.std, out)
    return out


@njit(cache=True, inline="always")
def _bilinear(px, py, x0, x1, y0, y1, dx, dy, nx, ny, vflat):
    """(value [nT] at the point clamped onto the map, inside) as ``GridMap.evaluate_clamped``
    (bilinear, no snapping)."""
    cx = min(max(px, x0), x1)
    cy = min(max(py, y0), y1)
    inside = (cx == px) and (cy == py)
    tx = (cx - x0) / dx
    ty = (cy - y0) / dy
    i = min(int(tx), nx - 2)
    j = min(int(ty), ny - 2)
    tx -= i
    ty -= j
    k = j * nx + i
    gx = 1.0 - tx
    a = gx * vflat[k] + tx * vflat[k + 1]
    k += nx
    b = (gx * vflat[k] + tx * vflat[k + 1]) * ty
    return a * (-(ty - 1.0)) + b, inside


@njit(cache=True)
def _update_terms(p, lw, z, x0, x1, y0, y1, dx, dy, nx, ny, vflat, sigma, reject, ll, a):
    """ll = log N(z; m(x_i), sigma^2) (-inf off the map if ``reject``), a = lw + ll; returns
    log-sum-exp of a."""
    amax = -np.inf
    for i in range(p.shape[0]):
        val, inside = _bilinear(p[i, 0], p[i, 1], x0, x1, y0, y1, dx, dy, nx, ny, vflat)
        r = (z - val) / sigma
        li = -0.5 * r * r - math.log(sigma) - 0.5 * math.log(TWO_PI)
        if reject and not inside:
            li = -np.inf
        ll[i] = li
        a[i] = lw[i] + li
        amax = max(amax, a[i])
    if not math.isfinite(amax):
        return amax if amax == np.inf else -np.inf
    s = 0.0
    for i in range(p.shape[0]):
        s += math.exp(a[i] - amax)
    return math.log(s) + amax


def map_args(field) -> tuple:
    """The bilinear map as plain numbers and the flat node values (for the kernels)."""
    x0, x1, y0, y1 = field.extent
    return (x0, x1, y0, y1, field.dx, field.dy, field.shape[1], field.shape[0],
            np.ascontiguousarray(field.values).ravel())


def supports_map(field) -> bool:
    """Whether the kernels can evaluate ``field`` (a bilinear :class:`~magnav.maps.GridMap`)."""
    return getattr(field, "method", None) == "linear" and hasattr(field, "dx")


def update_terms(particles: NDArray, log_weights: NDArray, z: float, field, measurement
                 ) -> tuple[NDArray, NDArray, float]:
    r"""``(ll, a, total)``: :math:`\ell_i = \log\mathcal N(z; m(x_i), \sigma^2)` [log 1/nT]
    (``-inf`` off the map with ``off_map="reject"``), :math:`a = \log w + \ell` and
    :math:`\log\sum_i e^{a_i}`, as in :meth:`magnav.filter.ParticleFilter.update`."""
    z = float(z)
    if not math.isfinite(z):
        raise ValueError(f"measurement z must be a finite number of nT; got {z}")
    n = particles.shape[0]
    ll, a = np.empty(n), np.empty(n)
    total = _update_terms(particles, log_weights, z, *map_args(field), measurement.sigma,
                          measurement.off_map == "reject", ll, a)
    return ll, a, float(total)


@njit(cache=True)
def _means_scaled(x_old, v, omega, dt, std):
    m = x_old.shape[0]
    mu = np.empty((m, 3))
    for j in range(m):
        th = x_old[j, 2]
        mu[j, 0] = (x_old[j, 0] + v * math.cos(th) * dt) / std[0]
        mu[j, 1] = (x_old[j, 1] + v * math.sin(th) * dt) / std[1]
        mu[j, 2] = _wrap(th + omega * dt) / std[2]
    return mu


@njit(cache=True, inline="always")
def _d2(yi0, yi1, yi2, m0, m1, m2, period):
    """Squared noise-scaled distance, heading difference wrapped by the scaled period."""
    dt = yi2 - m2
    dt -= period * np.rint(dt / period)
    d0 = yi0 - m0
    d1 = yi1 - m1
    return d0 * d0 + d1 * d1 + dt * dt


@njit(cache=True)
def _row_lse(y, mu, lw, i, period):
    """Exact log sum_j exp(lw_j - d_ij^2 / 2) (two passes, max-shifted)."""
    best = -np.inf
    for j in range(mu.shape[0]):
        t = lw[j] - 0.5 * _d2(y[i, 0], y[i, 1], y[i, 2], mu[j, 0], mu[j, 1], mu[j, 2], period)
        best = max(best, t)
    if best == -np.inf:
        return -np.inf
    s = 0.0
    for j in range(mu.shape[0]):
        t = lw[j] - 0.5 * _d2(y[i, 0], y[i, 1], y[i, 2], mu[j, 0], mu[j, 1], mu[j, 2], period)
        s += math.exp(t - best)
    return math.log(s) + best


@njit(cache=True)
def _soa_sorted(mu, wt, r, period, lo0, lo1, nc1, nct):
    """Cell keys of the means, the order that sorts them, and the sorted columns."""
    m = mu.shape[0]
    side_t = period / nct
    key = np.empty(m, np.int64)
    for j in range(m):
        cx = int((mu[j, 0] - lo0) / r)
        cy = int((mu[j, 1] - lo1) / r)
        ct = min(max(int((mu[j, 2] + 0.5 * period) / side_t), 0), nct - 1)
        key[j] = (cx * nc1 + cy) * nct + ct
    order = np.argsort(key, kind="mergesort")
    ks = key[order]
    m0, m1, m2, ws = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for q in range(m):
        j = order[q]
        m0[q], m1[q], m2[q], ws[q] = mu[j, 0], mu[j, 1], mu[j, 2], wt[j]
    return ks, m0, m1, m2, ws


@njit(cache=True, fastmath=FASTMATH)
def _cell_sums(y, mu, wt, r, period):
    """Truncated s_i = sum_{j: d_ij <= r} wt_j exp(-d_ij^2/2) over the 27 neighbouring cells,
    the summed weight W_in,i and the number of pairs visited."""
    n = y.shape[0]
    lo0 = min(y[:, 0].min(), mu[:, 0].min())
    lo1 = min(y[:, 1].min(), mu[:, 1].min())
    hi0 = max(y[:, 0].max(), mu[:, 0].max())
    hi1 = max(y[:, 1].max(), mu[:, 1].max())
    nc0 = int((hi0 - lo0) / r) + 1
    nc1 = int((hi1 - lo1) / r) + 1
    nct = max(1, int(period / r))
    side_t = period / nct
    general = nct < 5  # few heading cells: wrap every difference
    ks, m0, m1, m2, ws = _soa_sorted(mu, wt, r, period, lo0, lo1, nc1, nct)
    qc = np.empty((n, 3), np.int64)
    kq = np.empty(n, np.int64)
    for i in range(n):
        qc[i, 0] = int((y[i, 0] - lo0) / r)
        qc[i, 1] = int((y[i, 1] - lo1) / r)
        qc[i, 2] = min(max(int((y[i, 2] + 0.5 * period) / side_t), 0), nct - 1)
        kq[i] = (qc[i, 0] * nc1 + qc[i, 1]) * nct + qc[i, 2]
    oq = np.argsort(kq, kind="mergesort")
    r2 = r * r
    s = np.zeros(n)
    w_in = np.zeros(n)
    lo_r = np.empty(27, np.int64)
    hi_r = np.empty(27, np.int64)
    sh_r = np.empty(27)
    seen = np.empty(3, np.int64)
    pairs = 0
    q0 = 0
    while q0 < n:
        i0 = oq[q0]
        q1 = q0 + 1
        while q1 < n and kq[oq[q1]] == kq[i0]:
            q1 += 1
        nr = 0
        for a in range(-1, 2):
            cx = qc[i0, 0] + a
            if cx < 0 or cx >= nc0:
                continue
            for b in range(-1, 2):
                cy = qc[i0, 1] + b
                if cy < 0 or cy >= nc1:
                    continue
                ns = 0
                for c in range(-1, 2):
                    ct = qc[i0, 2] + c
                    shift = 0.0
                    if ct < 0:
                        ct += nct
                        shift = period
                    elif ct >= nct:
                        ct -= nct
                        shift = -period
                    dup = False
                    for u in range(ns):
                        dup = dup or seen[u] == ct
                    if dup:
                        continue
                    seen[ns] = ct
                    ns += 1
                    k = (cx * nc1 + cy) * nct + ct
                    lo = np.searchsorted(ks, k, side="left")
                    hi = np.searchsorted(ks, k, side="right")
                    if hi > lo:
                        lo_r[nr], hi_r[nr], sh_r[nr] = lo, hi, shift
                        nr += 1
        for q in range(q0, q1):
            i = oq[q]
            a0, a1, a2 = y[i, 0], y[i, 1], y[i, 2]
            acc = 0.0
            wacc = 0.0
            for rr in range(nr):
                b2 = a2 + sh_r[rr]
                for j in range(lo_r[rr], hi_r[rr]):
                    d0 = a0 - m0[j]
                    d1 = a1 - m1[j]
                    dt = b2 - m2[j]
                    if general:
                        dt = a2 - m2[j]
                        dt -= period * np.rint(dt / period)
                    d2 = d0 * d0 + d1 * d1 + dt * dt
                    e = _exp(max(-0.5 * d2, -700.0))
                    inr = d2 <= r2
                    acc += ws[j] * e if inr else 0.0
                    wacc += ws[j] if inr else 0.0
                pairs += hi_r[rr] - lo_r[rr]
            s[i] = acc
            w_in[i] = wacc
        q0 = q1
    return s, w_in, pairs


@njit(cache=True, fastmath=FASTMATH)
def _all_sums_soa(y, mu, wt, period):
    """s_i = sum_j wt_j exp(-d_ij^2/2) over every j, heading differences wrapped."""
    n, m = y.shape[0], mu.shape[0]
    m0, m1, m2 = mu[:, 0].copy(), mu[:, 1].copy(), mu[:, 2].copy()
    inv = 1.0 / period
    s = np.empty(n)
    for i in range(n):
        a0, a1, a2 = y[i, 0], y[i, 1], y[i, 2]
        acc = 0.0
        for j in range(m):
            d0 = a0 - m0[j]
            d1 = a1 - m1[j]
            dt = a2 - m2[j]
            dt -= period * np.rint(dt * inv)
            acc += wt[j] * _exp(max(-0.5 * (d0 * d0 + d1 * d1 + dt * dt), -700.0))
        s[i] = acc
    return s


@njit(cache=True)
def _log_pred(x_new, x_old, lw, v, omega, dt, std, log_norm, cutoff, row_tol, truncate):
    """log_pred (N,), per-row bound delta (N,), pairs visited, rows recomputed exactly."""
    n = x_new.shape[0]
    mu = _means_scaled(x_old, v, omega, dt, std)
    y = np.empty((n, 3))
    for i in range(n):
        for d in range(3):
            y[i, d] = x_new[i, d] / std[d]
    period = TWO_PI / std[2]
    lmax = lw.max()
    wt = np.exp(lw - lmax)
    delta = np.zeros(n)
    if truncate:
        s, w_in, pairs = _cell_sums(y, mu, wt, cutoff, period)
        total = wt.sum()
        f = math.exp(-0.5 * cutoff * cutoff)
        for i in range(n):
            if s[i] > _TINY:
                delta[i] = math.log1p(f * max(total - w_in[i], 0.0) / s[i])
    else:
        s = _all_sums_soa(y, mu, wt, period)
        pairs = n * x_old.shape[0]
    out = np.empty(n)
    redo = 0
    for i in range(n):
        if not (s[i] > _TINY) or not (delta[i] <= row_tol):
            out[i] = _row_lse(y, mu, lw, i, period) + log_norm
            delta[i] = 0.0
            redo += 1
        else:
            out[i] = math.log(s[i]) + lmax + log_norm
    return out, delta, pairs, redo


def log_predictive_cells(x_new: NDArray, x_old: NDArray, log_w_prev: NDArray, *, motion,
                         v: float, omega: float, cutoff_sigma: float = 7.0,
                         row_tol: float = 1e-3) -> tuple[NDArray, NDArray, dict]:
    r"""Truncated :math:`\ell_i` [nats] with the cell list; ``(log_pred, delta, info)`` as
    :func:`magnav.kernels.log_predictive_kdtree` (``info``: ``pairs`` visited,
    ``exact_rows``, ``cutoff``)."""
    x_new, x_old, lw, r = _checked(x_new, x_old, log_w_prev, cutoff_sigma)
    if 2.0 * r >= 0.5 * TWO_PI / motion.std[2]:
        raise ValueError("cutoff_sigma must be below a quarter of the heading period "
                         f"2 pi / sigma_theta = {TWO_PI / motion.std[2]:.4g}; got {r!r}")
    out, delta, pairs, redo = _log_pred(x_new, x_old, lw, float(v), float(omega), motion.dt,
                                        motion.std, motion.log_norm, r, float(row_tol), True)
    return out, delta, {"pairs": int(pairs), "exact_rows": int(redo), "cutoff": r}


def log_predictive_all(x_new: NDArray, x_old: NDArray, log_w_prev: NDArray, *, motion,
                       v: float, omega: float) -> NDArray:
    r"""Exact :math:`\ell_i` [nats] summed over every pair (wrapped heading differences)."""
    x_new, x_old, lw, _ = _checked(x_new, x_old, log_w_prev, 1.0)
    return _log_pred(x_new, x_old, lw, float(v), float(omega), motion.dt, motion.std,
                     motion.log_norm, 1.0, 1.0, False)[0]


def _checked(x_new, x_old, log_w_prev, cutoff_sigma):
    r = float(cutoff_sigma)
    if not r > 0:
        raise ValueError(f"cutoff_sigma must be positive; got {cutoff_sigma!r}")
    x_new = np.ascontiguousarray(x_new, dtype=float)
    x_old = np.ascontiguousarray(x_old, dtype=float)
    lw = np.ascontiguousarray(log_w_prev, dtype=float)
    if x_new.ndim != 2 or x_new.shape[1] != 3 or x_old.ndim != 2 or x_old.shape[1] != 3 \
            or lw.shape != (x_old.shape[0],):
        raise ValueError(f"x_new, x_old must be (N, 3) and log_w_prev (M,); got {x_new.shape}, "
                         f"{x_old.shape}, {lw.shape}")
    return x_new, x_old, lw, r


def log_predictive(x_new: NDArray, x_old: NDArray, log_w_prev: NDArray, *, motion, v: float,
                   omega: float, method: str = "auto", cutoff_sigma: float = 7.0) -> NDArray:
    """:math:`\\ell_i` as :func:`magnav.kernels.log_predictive`: "exact"/"dense" sum every
    pair, "sweep"/"kdtree" use the cell list, "auto" the first up to
    :data:`magnav.kernels.DENSE_MAX_N` particles and the cell list above."""
    if method == "auto":
        method = "dense" if np.shape(x_new)[0] <= DENSE_MAX_N else "sweep"
    if method in ("exact", "dense"):
        return log_predictive_all(x_new, x_old, log_w_prev, motion=motion, v=v, omega=omega)
    return log_predictive_cells(x_new, x_old, log_w_prev, motion=motion, v=v, omega=omega,
                                cutoff_sigma=cutoff_sigma)[0]


NUMBA_VERSION = numba.__version__
