r"""Truncated Gaussian-kernel sums over x-y columns with heading-sorted windows (numba).

For noise-scaled particles :math:`y_i` and predicted means :math:`\mu_j` (both
:math:`(x/\sigma_x, y/\sigma_y, \theta/\sigma_\theta)`, heading periodic with period
:math:`P = 2\pi/\sigma_\theta`), :func:`column_sums` returns

.. math::
    s_i = \sum_{j \in V_i} w_j\, e^{-d_{ij}^2/2},\qquad W_{in,i} = \sum_{j \in V_i} w_j

over a visited set :math:`V_i` that contains every mean with :math:`d_{ij} \le r`; every
visited term is kept (also those slightly beyond r: they are true terms of the sum), so every
omitted term has :math:`d_{ij} > r` and :math:`e^{-r^2/2}(W - W_{in,i})` bounds the omitted
mass (the per-row bound of :mod:`magnav.estimation.predictive`).

Layout. The x-y plane is split into square columns of side :math:`s = r \cdot` ``side`` (a
fraction; :data:`DEFAULT_SIDE` = 1); means and particles are bucketed by column (counting
sort) and sorted by heading within each column. For a pair of columns whose x-y gap is
:math:`g` (0 for neighbours), only headings within :math:`h = \sqrt{r^2 - g^2}` of a
particle's can be within r, so each particle of the first column visits one contiguous
heading window of the second, found with two pointers that only move forward (the particles
are heading-sorted too); a particle whose own x-y distance to the column exceeds r skips it.
Windows that cross the heading seam :math:`\pm P/2` are completed by binary search on the other
side, shifted by :math:`\mp P`. The visited volume per particle is about
:math:`\sum_{cols} s^2\, 2h`: :math:`18\, r^3` at the default ``side = 1`` (nine columns),
about :math:`11\, r^3` at ``side = 1/2`` (sphere: :math:`4.19\, r^3`); ``side = 1`` visits
more volume but opens fewer windows (fewer, larger columns), the default for that reason
(timings: ``docs/performance.md``).

Groups. Within a column the particles are heading-sorted, so four consecutive ones share one
window, from the first's low end to the last's high end (a few percent more pairs): one pass
over those means computes the four sums with four independent accumulators, which hides the
latency of the exponential and spreads the window's set-up over four particles (its gain at
N = 10,000: ``docs/performance.md``). A group is skipped when none of its particles is within r
of the column, and groups whose window crosses the seam are done particle by particle.

Cost: O(N + M + columns) for the sorts plus one vectorised pass per visited pair. The
column count is capped at ``4 (N + M) + 64`` (the side grows when the cloud is wide), so a
scattered cloud does not allocate a huge grid.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from magnav._numba.base import FASTMATH, kernel_run, kernel_run4

__all__ = ["column_sums", "DEFAULT_SIDE"]

#: column side as a fraction of the cutoff radius r
DEFAULT_SIDE = 1.0
#: particles that share one window
GROUP = 4


@njit(cache=True)
def _bucket(col, th, ncol):
    """Counting sort by column, then insertion/argsort by heading within each column.

    Returns (order, start) with ``order`` the sorted positions and ``start`` (ncol + 1,) the
    first sorted position of every column."""
    n = th.size
    cnt = np.zeros(ncol + 1, np.int64)
    for i in range(n):
        cnt[col[i] + 1] += 1
    for k in range(ncol):
        cnt[k + 1] += cnt[k]
    pos = cnt[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[pos[col[i]]] = i
        pos[col[i]] += 1
    for k in range(ncol):
        a, b = cnt[k], cnt[k + 1]
        if b - a <= 1:
            continue
        if b - a <= 48:
            for q in range(a + 1, b):
                v = order[q]
                t = th[v]
                p = q - 1
                while p >= a and th[order[p]] > t:
                    order[p + 1] = order[p]
                    p -= 1
                order[p + 1] = v
        else:
            seg = order[a:b].copy()
            srt = np.argsort(th[seg])
            for q in range(b - a):
                order[a + q] = seg[srt[q]]
    return order, cnt


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _window(a0, a1, b2, m0, m1, m2, ws, cws, lo, hi):
    """(sum_j ws_j exp(-d^2/2), sum_j ws_j) over sorted positions lo..hi-1 (``cws``: the
    cumulative sums of ``ws`` with a leading 0)."""
    return kernel_run(a0, a1, b2, m0, m1, m2, ws, lo, hi, 1.0, False), cws[hi] - cws[lo]


@njit(cache=True, fastmath=FASTMATH)
def column_sums(y, mu, wt, r, period, side):
    """(s, W_in, pairs visited) for particles ``y`` (N, 3) and means ``mu`` (M, 3), both
    noise-scaled with headings in [-P/2, P/2]; weights ``wt`` (M,) >= 0; cutoff ``r`` (< P/4)."""
    n, m = y.shape[0], mu.shape[0]
    lo0 = min(y[:, 0].min(), mu[:, 0].min())
    lo1 = min(y[:, 1].min(), mu[:, 1].min())
    span0 = max(y[:, 0].max(), mu[:, 0].max()) - lo0
    span1 = max(y[:, 1].max(), mu[:, 1].max()) - lo1
    s = r * side
    cap = 4 * (n + m) + 64
    while (int(span0 / s) + 1) * (int(span1 / s) + 1) > cap:
        s *= 1.5
    nc0 = int(span0 / s) + 1
    nc1 = int(span1 / s) + 1
    ncol = nc0 * nc1
    kreach = int(math.ceil(r / s))
    # columns of the means, sorted copies (structure of arrays)
    cm0 = np.empty(m, np.int64)
    for j in range(m):
        cm0[j] = min(int((mu[j, 0] - lo0) / s), nc0 - 1) * nc1 + \
            min(int((mu[j, 1] - lo1) / s), nc1 - 1)
    om, sm = _bucket(cm0, mu[:, 2].copy(), ncol)
    m0, m1, m2, ws = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for q in range(m):
        j = om[q]
        m0[q], m1[q], m2[q], ws[q] = mu[j, 0], mu[j, 1], mu[j, 2], wt[j]
    cws = np.zeros(m + 1)
    for q in range(m):
        cws[q + 1] = cws[q] + ws[q]
    cq = np.empty(n, np.int64)
    for i in range(n):
        cq[i] = min(int((y[i, 0] - lo0) / s), nc0 - 1) * nc1 + \
            min(int((y[i, 1] - lo1) / s), nc1 - 1)
    oq, sq = _bucket(cq, y[:, 2].copy(), ncol)
    p0, p1, p2 = np.empty(n), np.empty(n), np.empty(n)
    for q in range(n):
        p0[q], p1[q], p2[q] = y[oq[q], 0], y[oq[q], 1], y[oq[q], 2]
    out = np.zeros(n)
    w_in = np.zeros(n)
    r2 = r * r
    half = 0.5 * period
    pairs = 0
    for cell in range(ncol):
        qa, qb = sq[cell], sq[cell + 1]
        if qa == qb:
            continue
        ix, iy = cell // nc1, cell % nc1
        for a in range(-kreach, kreach + 1):
            jx = ix + a
            if jx < 0 or jx >= nc0:
                continue
            gx = max(abs(a) - 1, 0) * s
            for b in range(-kreach, kreach + 1):
                jy = iy + b
                if jy < 0 or jy >= nc1:
                    continue
                gy = max(abs(b) - 1, 0) * s
                g2 = gx * gx + gy * gy
                if g2 > r2:
                    continue
                other = jx * nc1 + jy
                ma, mb = sm[other], sm[other + 1]
                if ma == mb:
                    continue
                h = math.sqrt(r2 - g2)
                x_lo, x_hi = lo0 + jx * s, lo0 + (jx + 1) * s
                y_lo, y_hi = lo1 + jy * s, lo1 + (jy + 1) * s
                lo, hi = ma, ma
                q = qa
                while q < qb:
                    if q + GROUP <= qb and p2[q] - h >= -half and p2[q + 3] + h <= half:
                        # four particles, one window: from the first's low end to the
                        # last's high end (headings sorted), no seam
                        while lo < mb and m2[lo] < p2[q] - h:
                            lo += 1
                        if hi < lo:
                            hi = lo
                        while hi < mb and m2[hi] <= p2[q + 3] + h:
                            hi += 1
                        near = False
                        for g in range(GROUP):
                            ex = max(x_lo - p0[q + g], p0[q + g] - x_hi, 0.0)
                            ey = max(y_lo - p1[q + g], p1[q + g] - y_hi, 0.0)
                            near = near or ex * ex + ey * ey <= r2
                        if near and hi > lo:
                            s0, s1, s2, s3 = kernel_run4(p0, p1, p2, q, m0, m1, m2, ws, lo, hi)
                            wacc = cws[hi] - cws[lo]
                            out[oq[q]] += s0
                            out[oq[q + 1]] += s1
                            out[oq[q + 2]] += s2
                            out[oq[q + 3]] += s3
                            for g in range(GROUP):
                                w_in[oq[q + g]] += wacc
                            pairs += GROUP * (hi - lo)
                        q += GROUP
                        continue
                    i = oq[q]
                    a0, a1, a2 = p0[q], p1[q], p2[q]
                    q += 1
                    while lo < mb and m2[lo] < a2 - h:
                        lo += 1
                    if hi < lo:
                        hi = lo
                    wlo, whi = lo, hi
                    while whi < mb and m2[whi] <= a2 + h:
                        whi += 1
                    ex = max(x_lo - a0, a0 - x_hi, 0.0)
                    ey = max(y_lo - a1, a1 - y_hi, 0.0)
                    if ex * ex + ey * ey > r2:
                        continue
                    acc, wacc = _window(a0, a1, a2, m0, m1, m2, ws, cws, wlo, whi)
                    pairs += whi - wlo
                    if a2 - h < -half:  # the window continues at the top, shifted by -P
                        k = np.searchsorted(m2[ma:mb], a2 - h + period) + ma
                        e, w = _window(a0, a1, a2 + period, m0, m1, m2, ws, cws, k, mb)
                        acc += e
                        wacc += w
                        pairs += mb - k
                    if a2 + h > half:  # ... at the bottom, shifted by +P
                        k = np.searchsorted(m2[ma:mb], a2 + h - period, side="right") + ma
                        e, w = _window(a0, a1, a2 - period, m0, m1, m2, ws, cws, ma, k)
                        acc += e
                        wacc += w
                        pairs += k - ma
                    out[i] += acc
                    w_in[i] += wacc
    return out, w_in, pairs
