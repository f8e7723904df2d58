r"""Seeded random anomaly maps: a documented family of test maps for the planner benchmark.

:func:`random_anomaly_map` draws, from ``numpy.random.default_rng(seed)``,

* ``kind="gaussians"`` (default): :math:`n` isotropic Gaussian anomalies on a uniform field,

  .. math::
      B(x, y) = B_0 + \sum_{i=1}^{n} s_i A_i
      \exp\!\Big(-\frac{(x - c_{x,i})^2 + (y - c_{y,i})^2}{2 r_i^2}\Big)\ [\mathrm{nT}],

  with :math:`n` uniform in ``n_anomalies`` (inclusive), sign :math:`s_i = \pm 1` with equal
  probability, amplitude :math:`A_i` uniform in ``amplitude`` [nT], width :math:`r_i` uniform in
  ``width`` [m], centre uniform over the map shrunk by ``width[0]``;
* ``kind="field"``: a Gaussian random field of correlation length ``corr_length`` [m] (white
  noise smoothed by a Gaussian kernel of that standard deviation, FFT with zero padding) scaled
  to a standard deviation of ``amplitude[1]`` [nT], on :math:`B_0`.

The defaults give maps of the synthetic map's extent (6 m x 4.5 m, 0.1 m grid, 25,000 nT),
with 2 to 4 anomalies of 300 to 1500 nT and 0.4 to 1.2 m width: the paper's start-goal line
(0.5, 2.25) -> (5.5, 2.25) crosses informative and flat ground alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from magnav.maps.grid import GridMap
from magnav.params import SYNTHETIC_BASE_NT, SYNTHETIC_X_RANGE, SYNTHETIC_Y_RANGE

__all__ = ["random_anomaly_map", "anomaly_parameters"]


def _pair(name: str, v: Sequence[float], positive: bool = True) -> tuple[float, float]:
    try:
        lo, hi = (float(a) for a in v)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (low, high); got {v!r}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi and (lo > 0 or not positive)):
        raise ValueError(f"{name} must be a finite pair with 0 < low <= high; got {v!r}")
    return lo, hi


def anomaly_parameters(seed: int, *, extent: Sequence[float] = (*SYNTHETIC_X_RANGE,
                       *SYNTHETIC_Y_RANGE), n_anomalies: Sequence[int] = (2, 4),
                       amplitude: Sequence[float] = (300.0, 1500.0),
                       width: Sequence[float] = (0.4, 1.2)) -> NDArray:
    """The drawn anomalies of ``kind="gaussians"``: array (n, 4) of centre x, centre y [m],
    signed amplitude [nT] and width [m] (same draws as :func:`random_anomaly_map`)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    n_lo, n_hi = (int(a) for a in n_anomalies)
    if not 1 <= n_lo <= n_hi:
        raise ValueError(f"n_anomalies must be a pair 1 <= low <= high; got {n_anomalies!r}")
    a_lo, a_hi = _pair("amplitude", amplitude)
    w_lo, w_hi = _pair("width", width)
    x0, x1, y0, y1 = (float(e) for e in extent)
    if not (x1 - x0 > 2 * w_lo and y1 - y0 > 2 * w_lo):
        raise ValueError(f"extent {extent!r} is too small for anomalies of width {w_lo!r} m")
    rng = np.random.default_rng(seed)
    n = int(rng.integers(n_lo, n_hi + 1))
    cx = rng.uniform(x0 + w_lo, x1 - w_lo, n)
    cy = rng.uniform(y0 + w_lo, y1 - w_lo, n)
    sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    amp = rng.uniform(a_lo, a_hi, n)
    r = rng.uniform(w_lo, w_hi, n)
    return np.column_stack([cx, cy, sign * amp, r])


def random_anomaly_map(seed: int, *, extent: Sequence[float] = (*SYNTHETIC_X_RANGE,
                       *SYNTHETIC_Y_RANGE), resolution: float = 0.1, kind: str = "gaussians",
                       n_anomalies: Sequence[int] = (2, 4),
                       amplitude: Sequence[float] = (300.0, 1500.0),
                       width: Sequence[float] = (0.4, 1.2), corr_length: float = 0.6,
                       base: float = SYNTHETIC_BASE_NT, method: str = "linear",
                       outside: str = "raise") -> GridMap:
    """A seeded random anomaly map (module docstring).

    Parameters
    ----------
    seed : int
        Seed of every draw (the same seed gives the same map).
    extent : (x0, x1, y0, y1)
        Map extent [m]; each side a whole number of ``resolution`` steps.
    resolution : float
        Grid spacing [m].
    kind : {"gaussians", "field"}
        Anomaly model.
    n_anomalies : (int, int)
        Range of the number of anomalies (inclusive).
    amplitude : (float, float)
        Range of the anomaly amplitudes [nT]; for ``kind="field"`` the field's standard
        deviation is ``amplitude[1]``.
    width : (float, float)
        Range of the anomaly widths (standard deviations) [m].
    corr_length : float
        Correlation length of ``kind="field"`` [m].
    base : float
        Uniform field [nT].
    method, outside
        As for :class:`magnav.maps.grid.GridMap`.
    """
    if kind not in ("gaussians", "field"):
        raise ValueError(f"kind must be 'gaussians' or 'field'; got {kind!r}")
    if not (np.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number [m]; got {resolution!r}")
    x0, x1, y0, y1 = (float(e) for e in extent)
    axes = []
    for nm, lo, hi in (("x", x0, x1), ("y", y0, y1)):
        n = (hi - lo) / resolution
        if not (n >= 1 and abs(n - round(n)) < 1e-6):
            raise ValueError(f"extent along {nm} ({lo!r}, {hi!r}) is not a whole number of "
                             f"resolution={resolution!r} m steps")
        axes.append(np.linspace(lo, hi, int(round(n)) + 1))
    x, y = axes
    xx, yy = np.meshgrid(x, y)
    if kind == "gaussians":
        b = np.full(xx.shape, float(base))
        for cx, cy, a, r in anomaly_parameters(seed, extent=extent, n_anomalies=n_anomalies,
                                               amplitude=amplitude, width=width):
            b += a * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2.0 * r * r))
        return GridMap(x, y, b, method=method, outside=outside)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    if not (np.isfinite(corr_length) and corr_length > 0):
        raise ValueError(f"corr_length must be a positive number [m]; got {corr_length!r}")
    _, a_hi = _pair("amplitude", amplitude)
    rng = np.random.default_rng(seed)
    pad = int(np.ceil(4 * corr_length / resolution))
    ny, nx = xx.shape
    noise = rng.standard_normal((ny + 2 * pad, nx + 2 * pad))
    ky = np.fft.fftfreq(noise.shape[0], d=resolution)
    kx = np.fft.fftfreq(noise.shape[1], d=resolution)
    k2 = ky[:, None] ** 2 + kx[None, :] ** 2
    smooth = np.fft.ifft2(np.fft.fft2(noise) * np.exp(-2 * np.pi**2 * corr_length**2 * k2)).real
    f = smooth[pad:pad + ny, pad:pad + nx]
    f = (f - f.mean()) / f.std() * a_hi
    return GridMap(x, y, base + f, method=method, outside=outside)
