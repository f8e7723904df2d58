r"""Fast kernels for the filter's Boers entropy (and helpers shared by the fast paths).

Every Boers estimate (:mod:`magnav.estimation.entropy`) needs, for each propagated particle
:math:`x_k^i`, the predictive log-density

.. math::
    \ell_i = \log \sum_j p(x_k^i \mid x_{k-1}^j, u)\, w_{k-1}^j
           = \log C + \log \sum_j w_{k-1}^j \exp\!\big(-\tfrac12 d_{ij}^2\big),\qquad
    d_{ij}^2 = \sum_d \Big(\frac{x_{k,d}^i - f_d(x_{k-1}^j, u)}{\sigma_d}\Big)^2

(heading difference wrapped to (-pi, pi], :math:`C = ((2\pi)^3\det Q)^{-1/2}`). The reference
(:meth:`magnav.estimation.models.MotionModel.log_transition` +
:func:`magnav.estimation.entropy.boers_entropy_log`) builds the full N x N log-matrix with
about fifteen numpy passes. Two faster routes:

* :func:`log_predictive_dense` -- **exact** (no truncation): :math:`-\tfrac12 d^2` for a block of
  rows comes from one matrix product of augmented, noise-scaled coordinates (x, y centred)
  :math:`[y, -\tfrac12|y|^2, 1]\cdot[\mu, 1, -\tfrac12|\mu|^2]^T`, then one ``exp`` and one
  matrix-vector product with the weights (rescaled by their maximum). Rows whose sum
  underflows (a particle far from every predecessor, or tiny weights) are recomputed with
  log-sum-exp. Rounding: the product form loses about :math:`\epsilon\max(|y|^2, |\mu|^2)`
  (:math:`\epsilon \approx 2.2\times10^{-16}`) to cancellation in :math:`d^2/2`. Only x and
  y are centred (on the mean predicted position), so their share stays small for clouds within a
  few hundred sigma; the heading is *not* centred (it stays in (-pi, pi], or is rotated by the
  circular mean when the cloud straddles +-pi), so :math:`|y_\theta| \le \pi/\sigma_\theta`
  (1200 with the default noise) and the heading term dominates: the error is at most about
  :math:`\epsilon(\pi/\sigma_\theta)^2 \approx 3\times10^{-10}` nats per :math:`\ell_i`
  (measured: 1e-13 near heading 0, 2e-10 near +-3 rad), plus
  :math:`\epsilon\,(\Delta_{xy}/\sigma)^2` for an x-y spread :math:`\Delta_{xy}`.
  O(N^2) work but only three passes over memory (timings: ``docs/performance.md``).
* :func:`log_predictive_truncated` -- sums over a window: the predicted means and the particles
  are sorted along the axis (x, y or heading) on which the cloud is widest in noise-scaled
  units, and each block of consecutive particles is summed (product form) over the contiguous
  range of means within r (``cutoff_sigma``) of the block along that axis. Every omitted term
  has a separation above r on that axis, hence :math:`d_{ij} > r`.

Truncation bound. Let :math:`S_i` be the truncated sum, :math:`W_i` the weight of
the neighbours found and :math:`W` the total weight. Every omitted term has
:math:`d_{ij} > r`, so the omitted mass is at most :math:`e^{-r^2/2}(W - W_i)` and

.. math::
    0 \le \ell_i^{exact} - \ell_i^{trunc} \le \delta_i
      = \log\!\Big(1 + \frac{e^{-r^2/2}\,(W - W_i)}{S_i}\Big).

The entropy therefore satisfies :math:`0 \le H^{trunc} - H^{exact} \le \sum_i \omega_i \delta_i`
with :math:`\omega = w_{k-1}` (no measurement) or :math:`\omega = w_k` (posterior weights, with
a measurement). This bound is computed on every call (``return_bound=True`` returns it); it is
rigorous and pessimistic (it puts all the omitted weight at distance exactly r): with the own
predecessor at :math:`d_{ii}^2 \sim \chi^2_3` and uniform weights it is about
:math:`N e^{-(r^2 - 3)/2}`, e.g. 7e-5 nats at N = 1000 and r = 6, 1e-7 at r = 7. The measured
error is far smaller (below 1e-12 nats in the tests). A row with no neighbour, or whose bound
exceeds ``row_tol``, is recomputed exactly (its bound is then 0), so the result is never -inf
because of the truncation.

Cost: O(N log N) plus the pairs in the windows; small when the cloud is wide compared with the
motion noise (the first steps, a lost filter), but a converged cloud only a few sigma across has
every pair in the window and gives nothing over the dense kernel. :func:`log_predictive` (the
numpy backend of :mod:`magnav.estimation.backend`, which documents the methods) uses the
log-transition matrix for "exact", the dense kernel for "auto" up to ``dense_max_n`` particles,
and the window above and for "truncated" (a kd-tree over the same pairs: ``bench/kdtree.py``).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magnav.estimation.entropy import (
    _xlogy_sum,
    boers_entropy_log,
    boers_from_log_predictive,
    logsumexp,
)
from magnav.estimation.models import MotionModel

__all__ = ["log_predictive", "log_predictive_dense", "log_predictive_exact",
           "log_predictive_truncated", "boers_entropy_by_method", "boers_entropy_dense",
           "boers_entropy_truncated", "boers_entropy_exact", "ENTROPY_METHODS",
           "check_entropy_method"]

#: The entropy methods, the same computation on every backend (:mod:`magnav.estimation.backend`).
ENTROPY_METHODS = ("exact", "truncated", "auto")
_OLD_METHODS = {"dense": "exact", "sweep": "truncated", "kdtree": "truncated"}
_TINY = 1e-280  # a truncated/dense row sum below this is recomputed with log-sum-exp
_BLOCK_ELEMS = 1 << 15  # elements per block of the dense kernel (256 kB: stays in cache)


def check_entropy_method(method: str) -> str:
    """``method`` if it is one of :data:`ENTROPY_METHODS`; an old name ("dense", "sweep",
    "kdtree") mapped to its computation with a DeprecationWarning; else ValueError."""
    if method in _OLD_METHODS:
        warnings.warn(f"entropy method {method!r} is deprecated; use {_OLD_METHODS[method]!r} "
                      "(the same computation on every backend)", DeprecationWarning,
                      stacklevel=3)
        return _OLD_METHODS[method]
    if method not in ENTROPY_METHODS:
        raise ValueError(f"entropy_method must be one of {ENTROPY_METHODS}; got {method!r}")
    return method


def _row_exact(x_new: NDArray, x_old: NDArray, lw: NDArray, rows: NDArray, motion: MotionModel,
               v: float, omega: float) -> NDArray:
    """Exact log predictive (without log C) for a few rows (log-sum-exp over every j)."""
    lt = motion.log_transition(x_new[rows], x_old, v, omega) - motion.log_norm
    return logsumexp(lt + lw[None, :], axis=-1)


def log_predictive_exact(x_new: ArrayLike, x_old: ArrayLike, log_w_prev: ArrayLike, *,
                         motion: MotionModel, v: float, omega: float) -> NDArray:
    r"""Reference :math:`\ell_i` from the full log-transition matrix (O(N^2) memory)."""
    lt = motion.log_transition(np.asarray(x_new, float), np.asarray(x_old, float), v, omega)
    return logsumexp(lt + np.asarray(log_w_prev, float)[None, :], axis=-1)


def _prepare(x_new: NDArray, x_old: NDArray, lw: NDArray, motion: MotionModel, v: float,
             omega: float):
    r"""Augmented, noise-scaled coordinates for the product form of -d^2/2.

    x and y are centred on the mean predicted position; the heading is not centred (it is only
    rotated by the circular mean when the cloud straddles +-pi), so the scaled heading reaches
    :math:`\pi/\sigma_\theta` (1200 with the default noise) and dominates the rounding of the
    product form: about :math:`\epsilon\max(|y|^2, |\mu|^2) \le
    \epsilon((\pi/\sigma_\theta)^2 + (\Delta_{xy}/\sigma)^2)`, i.e. at most about 3e-10
    nats for clouds within a few hundred sigma in x-y (see the module docstring).

    Returns ``(Y (N, 5), Bt (5, M), wt (M,), lmax)`` with ``Y[i] @ Bt[:, j] = -d_ij^2 / 2`` and
    ``wt = exp(lw - lmax)``, or ``None`` when the headings do not fit in an arc shorter than pi
    (then some differences need wrapping and the product form does not apply).
    """
    std = motion.std
    mu = motion.mean(x_old, v, omega)
    th_new, th_mu = x_new[:, 2], mu[:, 2]
    if max(th_new.max(), th_mu.max()) - min(th_new.min(), th_mu.min()) >= np.pi:
        # rotate by the circular mean so that a cloud near +-pi becomes contiguous
        th_all = np.concatenate([th_new, th_mu])
        c = math.atan2(np.sin(th_all).sum(), np.cos(th_all).sum())
        th_new = np.remainder(th_new - c + np.pi, 2 * np.pi) - np.pi
        th_mu = np.remainder(th_mu - c + np.pi, 2 * np.pi) - np.pi
        if max(th_new.max(), th_mu.max()) - min(th_new.min(), th_mu.min()) >= np.pi:
            return None
    n, m = x_new.shape[0], x_old.shape[0]
    ctr = mu[:, :2].mean(axis=0)
    y = np.empty((n, 5))
    y[:, 0] = (x_new[:, 0] - ctr[0]) / std[0]
    y[:, 1] = (x_new[:, 1] - ctr[1]) / std[1]
    y[:, 2] = th_new / std[2]
    y[:, 3] = -0.5 * np.einsum("ij,ij->i", y[:, :3], y[:, :3])
    y[:, 4] = 1.0
    bt = np.empty((5, m))
    bt[0] = (mu[:, 0] - ctr[0]) / std[0]
    bt[1] = (mu[:, 1] - ctr[1]) / std[1]
    bt[2] = th_mu / std[2]
    bt[3] = 1.0
    bt[4] = -0.5 * np.einsum("ji,ji->i", bt[:3], bt[:3])
    lmax = float(lw.max())
    return y, bt, np.exp(lw - lmax), lmax


def _dense_sums(y: NDArray, bt: NDArray, wt: NDArray) -> NDArray:
    r""":math:`s_i = \sum_j \tilde w_j e^{-d_{ij}^2/2}` in cache-sized blocks of rows.

    The exponent is clipped at -700 before ``exp``: an underflowing ``exp`` takes numpy's
    slow path; the clipped terms add at most ``M e^{-700}`` to a sum that is either recomputed
    (below :data:`_TINY`) or larger than 1e-280 (relative change < 1e-20).
    """
    n, m = y.shape[0], bt.shape[1]
    s = np.empty(n)
    step = min(n, max(1, _BLOCK_ELEMS // max(m, 1)))
    buf = np.empty((step, m))
    for r0 in range(0, n, step):
        r1 = min(n, r0 + step)
        e = buf[:r1 - r0]
        np.matmul(y[r0:r1], bt, out=e)  # -0.5 d^2
        np.maximum(e, -700.0, out=e)
        np.exp(e, out=e)
        np.matmul(e, wt, out=s[r0:r1])
    return s


def _finish(s: NDArray, lmax: float, x_new, x_old, lw, motion, v, omega, prep=None):
    """log of the sums; rows whose sum is below :data:`_TINY` recomputed with log-sum-exp."""
    with np.errstate(divide="ignore"):
        out = np.log(s) + lmax
    bad = np.flatnonzero(~(s > _TINY))
    if bad.size:
        out[bad] = _row_exact(x_new, x_old, lw, bad, motion, v, omega)
    return out, bad


def log_predictive_dense(x_new: ArrayLike, x_old: ArrayLike, log_w_prev: ArrayLike, *,
                         motion: MotionModel, v: float, omega: float) -> NDArray:
    r"""Exact :math:`\ell_i` (shape (N,), nats) with one matrix product per block of rows.

    See the module docstring. Heading: if every heading (particles and predicted means) lies
    in an arc shorter than pi after rotating by their circular mean, no difference needs
    wrapping and the product form is exact; otherwise the reference
    :func:`log_predictive_exact` is used (slower, same result).
    """
    x_new = np.asarray(x_new, dtype=float)
    x_old = np.asarray(x_old, dtype=float)
    lw = np.asarray(log_w_prev, dtype=float)
    prep = _prepare(x_new, x_old, lw, motion, v, omega)
    if prep is None:
        return log_predictive_exact(x_new, x_old, lw, motion=motion, v=v, omega=omega)
    y, bt, wt, lmax = prep
    out, _ = _finish(_dense_sums(y, bt, wt), lmax, x_new, x_old, lw, motion, v, omega)
    return out + motion.log_norm


def _truncation_inputs(x_new, x_old, log_w_prev, cutoff_sigma):
    """Float arrays of the particle sets and log-weights, and the checked cutoff radius."""
    r = float(cutoff_sigma)
    if not r > 0:
        raise ValueError(f"cutoff_sigma must be positive; got {cutoff_sigma}")
    return (np.asarray(x_new, dtype=float), np.asarray(x_old, dtype=float),
            np.asarray(log_w_prev, dtype=float), r)


def log_predictive_truncated(x_new: ArrayLike, x_old: ArrayLike, log_w_prev: ArrayLike, *,
                         motion: MotionModel, v: float, omega: float,
                         cutoff_sigma: float = 7.0, row_tol: float = 1e-3, block: int = 64
                         ) -> tuple[NDArray, NDArray, dict]:
    r""":math:`\ell_i` over a window of +-r sigma along the widest noise-scaled axis.

    Sorts the predicted means and the particles along the axis (x, y or heading) on which the
    cloud is widest in noise-scaled units; each block of ``block`` consecutive particles is
    summed densely (product form of :func:`log_predictive_dense`) over the contiguous range of
    means within r of the block along that axis. Every omitted term has a separation above r
    on that axis, hence :math:`d_{ij} > r`, so the bound of the module docstring holds with
    :math:`W_i` the weight of the block's window. Rows whose bound exceeds
    ``row_tol`` are summed over every mean (exact). Never slower than the dense kernel by
    more than the sorting; headings that do not fit in an arc shorter than
    pi (a cloud spread round the circle) are summed exactly (every delta 0).

    Returns
    -------
    log_pred : ndarray (N,)
        Truncated :math:`\ell_i` [nats] (never above the exact value).
    delta : ndarray (N,)
        Per-row bound :math:`\delta_i \ge \ell_i^{exact} - \ell_i^{trunc} \ge 0` (module
        docstring); 0 for rows recomputed exactly.
    info : dict
        ``pairs`` (number of pairs summed), ``exact_rows`` (rows recomputed), ``cutoff``,
        ``axis``.
    """
    x_new, x_old, lw, r = _truncation_inputs(x_new, x_old, log_w_prev, cutoff_sigma)
    prep = _prepare(x_new, x_old, lw, motion, v, omega)
    if prep is None:
        n = x_new.shape[0]
        exact = log_predictive_exact(x_new, x_old, lw, motion=motion, v=v, omega=omega)
        return exact, np.zeros(n), {"pairs": n * x_old.shape[0], "exact_rows": n,
                                    "cutoff": r, "axis": "none"}
    y, bt, wt, lmax = prep
    n = y.shape[0]
    ax = int(np.argmax(np.ptp(bt[:3], axis=1)))
    om = np.argsort(bt[ax], kind="stable")
    bts = bt[:, om]
    wts = wt[om]
    keys = bts[ax]
    oq = np.argsort(y[:, ax], kind="stable")
    ys = y[oq]
    cw = np.concatenate([[0.0], np.cumsum(wts)])
    starts = np.arange(0, n, block)
    ends = np.minimum(starts + block, n)
    lo = np.searchsorted(keys, ys[starts, ax] - r, side="left")
    hi = np.searchsorted(keys, ys[ends - 1, ax] + r, side="right")
    buf = np.empty(int(block * max(1, (hi - lo).max())))
    s_sorted = np.zeros(n)
    w_out = np.empty(n)
    total = cw[-1]
    pairs = 0
    for b0, b1, j0, j1 in zip(starts.tolist(), ends.tolist(), lo.tolist(), hi.tolist(),
                              strict=True):
        w_out[b0:b1] = total - (cw[j1] - cw[j0])
        if j1 <= j0:
            continue
        e = buf[:(b1 - b0) * (j1 - j0)].reshape(b1 - b0, j1 - j0)
        np.matmul(ys[b0:b1], bts[:, j0:j1], out=e)
        np.maximum(e, -700.0, out=e)
        np.exp(e, out=e)
        np.matmul(e, wts[j0:j1], out=s_sorted[b0:b1])
        pairs += (b1 - b0) * (j1 - j0)
    s = np.empty(n)
    s[oq] = s_sorted
    wo = np.empty(n)
    wo[oq] = np.maximum(w_out, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.log1p(math.exp(-0.5 * r * r) * wo / s)
    redo = np.flatnonzero((s > _TINY) & ~(delta <= row_tol))
    if redo.size:
        s[redo] = _dense_sums(y[redo], bt, wt)
        delta[redo] = 0.0
    out, bad = _finish(s, lmax, x_new, x_old, lw, motion, v, omega)
    delta[bad] = 0.0
    info = {"pairs": int(pairs), "exact_rows": int(redo.size + bad.size), "cutoff": r,
            "axis": "xyt"[ax]}
    return out + motion.log_norm, delta, info


def log_predictive(x_new: ArrayLike, x_old: ArrayLike, log_w_prev: ArrayLike, *,
                   motion: MotionModel, v: float, omega: float, method: str = "auto",
                   cutoff_sigma: float = 7.0, dense_max_n: int = 500) -> NDArray:
    r""":math:`\ell_i` [nats] by ``method`` in :data:`ENTROPY_METHODS`: "exact" the
    log-transition matrix (:func:`log_predictive_exact`), "truncated" the sorted window
    (:func:`log_predictive_truncated`), "auto" the exact product form
    (:func:`log_predictive_dense`) up to ``dense_max_n`` particles and the window above."""
    method = check_entropy_method(method)
    kw = {"motion": motion, "v": v, "omega": omega}
    if method == "auto":
        if np.shape(x_new)[0] <= dense_max_n:
            return log_predictive_dense(x_new, x_old, log_w_prev, **kw)
        method = "truncated"
    if method == "exact":
        return log_predictive_exact(x_new, x_old, log_w_prev, **kw)
    return log_predictive_truncated(x_new, x_old, log_w_prev, cutoff_sigma=cutoff_sigma,
                                    **kw)[0]


def _omega_weights(log_w_prev: NDArray, log_likelihood: NDArray | None) -> NDArray:
    if log_likelihood is None:
        return np.exp(log_w_prev)
    a = log_likelihood + log_w_prev
    return np.exp(a - logsumexp(a))


def boers_entropy_exact(x_new, x_old, log_w_prev, log_likelihood=None, *, motion: MotionModel,
                        v: float, omega: float) -> float:
    """Reference: :func:`magnav.estimation.entropy.boers_entropy_log` of the full matrix."""
    lt = motion.log_transition(np.asarray(x_new, float), np.asarray(x_old, float), v, omega)
    return float(boers_entropy_log(log_w_prev, lt, log_likelihood))


def boers_entropy_dense(x_new, x_old, log_w_prev, log_likelihood=None, *, motion: MotionModel,
                        v: float, omega: float) -> float:
    """Boers entropy [nats] with the exact dense kernel :func:`log_predictive_dense`."""
    lp = log_predictive_dense(x_new, x_old, log_w_prev, motion=motion, v=v, omega=omega)
    return boers_from_log_predictive(lp, log_w_prev, log_likelihood)


def boers_entropy_truncated(x_new, x_old, log_w_prev, log_likelihood=None, *,
                            motion: MotionModel, v: float, omega: float,
                            cutoff_sigma: float = 7.0, row_tol: float = 1e-3,
                            return_bound: bool = False):
    r"""Boers entropy [nats] with the truncated sums of :func:`log_predictive_truncated`.

    Parameters
    ----------
    x_new, x_old : array_like (N, 3)
        Propagated particles and the set they came from.
    log_w_prev : array_like (N,)
        Normalised log-weights of ``x_old``.
    log_likelihood : array_like (N,), optional
        :math:`\log p(z \mid x_{new}^i)`; ``None`` for the no-measurement form.
    motion, v, omega
        Motion model and the control that propagated the set.
    cutoff_sigma : float
        r, the window radius in noise-scaled (Mahalanobis) units.
    row_tol : float
        Rows whose truncation bound exceeds this [nats] are recomputed exactly.
    return_bound : bool
        Also return ``(bound, info)``.

    Returns
    -------
    float, or (float, float, dict)
        H [nats]; with ``return_bound`` also the rigorous bound
        :math:`0 \le H^{trunc} - H^{exact} \le \sum_i \omega_i\delta_i` (module docstring) and
        the info dict of :func:`log_predictive_truncated`.
    """
    return _truncated_entropy(log_predictive_truncated, x_new, x_old, log_w_prev,
                              log_likelihood, motion=motion, v=v, omega=omega,
                              cutoff_sigma=cutoff_sigma, row_tol=row_tol,
                              return_bound=return_bound)


def _truncated_entropy(kernel, x_new, x_old, log_w_prev, log_likelihood, *, motion, v, omega,
                       cutoff_sigma, row_tol, return_bound):
    lw = np.asarray(log_w_prev, dtype=float)
    ll = None if log_likelihood is None else np.asarray(log_likelihood, dtype=float)
    lp, delta, info = kernel(x_new, x_old, lw, motion=motion, v=v, omega=omega,
                             cutoff_sigma=cutoff_sigma, row_tol=row_tol)
    h = boers_from_log_predictive(lp, lw, ll)
    if not return_bound:
        return h
    om = _omega_weights(lw, ll)
    bound = _xlogy_sum(om, delta)
    return h, bound, info


def boers_entropy_by_method(x_new, x_old, log_w_prev, log_likelihood=None, *,
                            motion: MotionModel, v: float, omega: float, method: str = "auto",
                            cutoff_sigma: float = 7.0) -> float:
    """Boers entropy [nats] with the predictive sums of :func:`log_predictive` (``method`` in
    :data:`ENTROPY_METHODS`)."""
    lp = log_predictive(x_new, x_old, log_w_prev, motion=motion, v=v, omega=omega,
                        method=method, cutoff_sigma=cutoff_sigma)
    return boers_from_log_predictive(lp, log_w_prev, log_likelihood)
