r"""The paper's lab experiment, emulated on the real UF lab map, and the heading-compensated map.

**Everything the emulator produces is emulated, not measured**: the paper's hardware logs are
not public. What is real is the map (the UF lab surveys, :func:`magnav.datasets.lab_map`) and
the calibration path (``uf_lab/figure8_path.csv``); the robot, its magnetometers and its own
field are models with inferred, documented parameters.

Emulated robot (:class:`OwnshipModel`, :func:`sensor_readings`)
-------------------------------------------------------------
A TurtleBot-like differential-drive robot, body frame x forward, y left, z up, heading
:math:`\theta`, with small random roll and pitch (floor unevenness, ``tilt_std_deg``). The
earth field at the robot is :math:`\mathbf B_E = B_e(x, y)\,\mathbf u` with :math:`B_e` the lab
map (nT) and :math:`\mathbf u` a fixed direction (inclination ``inclination_deg``, default 57 deg
as in Gainesville FL; horizontal azimuth ``azimuth_deg`` in the lab frame, default 0; both
inferred). In the body frame :math:`\mathbf b = R^T \mathbf B_E`, :math:`R = R_z(\theta)
R_y(\text{pitch}) R_x(\text{roll})`.

* Vector magnetometer: :math:`(b_x, b_y, b_z) = \mathbf b + \sigma_v \boldsymbol\eta` (the
  earth-field direction rotated by the heading, with the lab total field as magnitude).
* Scalar magnetometer: :math:`b_t = |\mathbf b + \mathbf p + D\mathbf b| + \epsilon_{19}
  + \epsilon_{20} V + \sigma_s\eta`: permanent field :math:`\mathbf p` and induced field
  :math:`D\mathbf b` of the platform (body frame), a bias and a motor term proportional to the
  speed (the paper's :math:`\epsilon_{19}, \epsilon_{20}`). The default :math:`\mathbf p` and
  :math:`D` are chosen so that the heading effect has the size the four UF heading surveys show
  (first harmonic about 480 nT, second about 80 nT; see :func:`fit_heading_model`).

Calibration (:func:`emulate_calibration_run`, :func:`calibrate_tl`): the robot drives the lab's
figure-8 path (checked against the map extent and rescaled only if it does not fit) at a
varying speed; :class:`~magnav.tolles_lawson.TollesLawson` is fitted in reference mode, target
:math:`b_t - B_e(x_{mocap}, y_{mocap})` (the paper's eq. 7), with the ground-robot term set
``("permanent", "induced5", "bias", "velocity")``.

Closed loop (:func:`run_lab_episode`): the loop of :func:`magnav.simulate.closed_loop` (the EER
planner and the particle filter of :mod:`magnav.simulate`), but the filter's measurement is the
TL-compensated scalar reading :math:`b_t - A c` instead of the map value plus Gaussian noise.
The robot starts facing +y as in the paper. Start (-1.5, -1.0), goal (2.5, 1.0) are inferred:
the strong peak near (0, 0.7) and the trough near (-1.3, 0.5) lie beside the straight start-goal
line, so the entropy weight has something to bend the path towards.

Heading-compensated lab map (:func:`fit_heading_model`)
-------------------------------------------------------
Per node :math:`n` and survey heading :math:`h`,
:math:`b(n, h) = B_e(n) + c_0 + c_1\cos h + c_2\sin h + c_3\cos 2h + c_4\sin 2h` with shared
heading coefficients. :math:`c_0` is not separable from the mean of :math:`B_e`: it is fixed by
requiring the heading terms to average to zero over the surveyed headings, i.e. the features
are centred over all survey rows and :math:`B_e(n)` is the heading-averaged field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from magnav.datasets import LAB_HEADINGS_DEG, lab_map, lab_path, lab_survey
from magnav.logs import REQUIRED_COLUMNS, write_log
from magnav.maps import GridMap
from magnav.simulate import (
    PAPER_DEFAULTS,
    build_filter_and_planner,
    closed_loop,
    episode_rngs,
    prepare_episode,
)
from magnav.tolles_lawson import TollesLawson

__all__ = ["LAB_EXTENT", "LAB_START", "LAB_GOAL", "LAB_WH", "CALIBRATION_TERMS",
           "EPISODE_COLUMNS", "LAB_PLANNER_DEFAULTS", "OwnshipModel", "HeadingFit",
           "fit_heading_model",
           "heading_features", "lab_field", "sensor_readings", "fit_path_to_extent",
           "drive_path", "emulate_calibration_run", "calibrate_tl", "run_lab_episode",
           "LabExperiment", "run_lab_experiment", "run_lab_runs", "wh_label",
           "ENTROPY_ESTIMATORS", "iqr_outliers", "iqr_outlier_table", "outlier_text",
           "PAPER_W_D", "w_d_text", "RUN_TABLE_COLUMNS", "run_summary", "run_table",
           "run_table_text"]

#: (xmin, xmax, ymin, ymax) of the UF lab map [m].
LAB_EXTENT = (-3.0, 3.0, -1.75, 1.75)
#: Start pose (x [m], y [m], theta [rad]) of the emulated lab runs: facing +y as in the paper;
#: the position is inferred (see the module docstring).
LAB_START = (-1.5, -1.0, math.pi / 2)
#: Goal (x, y) [m] of the emulated lab runs (inferred).
LAB_GOAL = (2.5, 1.0)
#: The paper's lab entropy weights (Fig. 8 a-d).
LAB_WH = (0.0, 0.5, 1.0, 5.0)
#: Planner parameters of the emulated lab runs that differ from
#: :data:`magnav.simulate.PAPER_DEFAULTS` (inferred). With the paper's w_d = 1/500 per mm every
#: run with w_h >= 0.5 drives off the lab map: the lab field has large gradients everywhere, so
#: the EER term never vanishes and the one-step distance differences between actions (about
#: 2 mm) weigh nothing. w_d = 0.1 per mm gives the behaviour the paper describes for its lab
#: runs (w_h = 0 turns straight to the goal, larger w_h detour via the peak and arrive).
LAB_PLANNER_DEFAULTS: dict[str, Any] = {"w_d": 0.1}
#: The paper's distance weight [per mm] (``PAPER_DEFAULTS["w_d"]``, 1/500).
PAPER_W_D = float(PAPER_DEFAULTS["w_d"])
#: TL term set for a ground robot (well conditioned with a varying speed; NOTES.md item 5).
CALIBRATION_TERMS = ("permanent", "induced5", "bias", "velocity")

#: Columns of :func:`run_lab_episode` (the log schema's required columns, then online outputs).
EPISODE_COLUMNS = (*REQUIRED_COLUMNS, "step", "bt_comp", "be_ref", "x_est", "y_est",
                   "theta_est", "cov_xx", "cov_xy", "cov_yy", "cov_tt", "det_cov", "entropy",
                   "entropy_printed", "entropy_gauss", "eer", "ess", "resampled",
                   "update_skipped", "err")
#: Lab column -> key of the :func:`magnav.simulate.closed_loop` record it is taken from.
_LOOP_ALIASES = {"v_cmd": "v", "omega_cmd": "omega", "bt_comp": "z"}


def _per_mm(w: float) -> str:
    """``0.1`` -> ``"0.1/mm"``, ``1/500`` -> ``"1/500 per mm"`` (1/n for n > 100)."""
    w = float(w)
    if 0 < w < 0.01 and abs(1 / w - round(1 / w)) < 1e-9 * (1 / w):
        return f"1/{round(1 / w)} per mm"
    return f"{w:g}/mm"


def w_d_text(w_d: float, *, tex: bool = False) -> str:
    """Label of a distance weight for titles and tables, saying where it comes from.

    ``w_d_text(0.1)`` -> ``"w_d = 0.1/mm (inferred; paper 1/500)"`` (the lab default
    :data:`LAB_PLANNER_DEFAULTS`), ``w_d_text(1/500)`` -> ``"w_d = 1/500 per mm (paper)"``, any
    other value -> ``"w_d = <value>/mm (paper 1/500)"``; NaN -> ``"w_d not logged"``.
    ``tex=True`` writes the symbol as ``$w_d$`` (matplotlib).
    """
    sym = "$w_d$" if tex else "w_d"
    w_d = float(w_d)
    if not math.isfinite(w_d):
        return f"{sym} not logged"
    paper = _per_mm(PAPER_W_D).removesuffix(" per mm").removesuffix("/mm")
    if math.isclose(w_d, PAPER_W_D, rel_tol=1e-9):
        return f"{sym} = {_per_mm(w_d)} (paper)"
    if math.isclose(w_d, float(LAB_PLANNER_DEFAULTS["w_d"]), rel_tol=1e-9):
        return f"{sym} = {_per_mm(w_d)} (inferred; paper {paper})"
    return f"{sym} = {_per_mm(w_d)} (paper {paper})"


def wh_label(w_h: float) -> str:
    """File-name label of an entropy weight: 0 -> "0", 0.5 -> "0p5", 5 -> "5"."""
    return f"{float(w_h):g}".replace(".", "p").replace("-", "m")


# ============================================================================ heading model
def heading_features(h: ArrayLike) -> NDArray[np.float64]:
    """``[cos h, sin h, cos 2h, sin 2h]`` per heading ``h`` [rad], shape (n, 4)."""
    h = np.asarray(h, dtype=float).reshape(-1)
    return np.column_stack([np.cos(h), np.sin(h), np.cos(2 * h), np.sin(2 * h)])


@dataclass
class HeadingFit:
    """Result of :func:`fit_heading_model`.

    Attributes
    ----------
    map : GridMap
        Heading-compensated field :math:`B_e(n)` [nT] (the heading-averaged field).
    coef : dict
        ``c0`` .. ``c4`` [nT] of :math:`c_0 + c_1\\cos h + c_2\\sin h + c_3\\cos 2h +
        c_4\\sin 2h`; ``c0`` is the value implied by the zero-mean constraint.
    residual_std : float
        Standard deviation [nT] of the survey readings minus the model.
    raw_spread_std : float
        The same for the model without heading terms (per-node mean only): the pooled
        heading-to-heading spread of the raw surveys [nT].
    residual_dof_std : float
        ``sqrt(SSR / (n_rows - n_unknowns))`` [nT].
    feature_means : ndarray (4,)
        Means of the four heading features over the survey rows (what is subtracted).
    residuals : pandas.DataFrame
        One row per survey reading: ``x, y, heading_deg, h`` (heading used, rad), ``b``,
        ``fitted``, ``residual``, ``raw_residual`` (minus the per-node mean).
    heading : str
        ``"measured"`` or ``"nominal"``.
    """

    map: GridMap
    coef: dict[str, float]
    residual_std: float
    raw_spread_std: float
    residual_dof_std: float
    feature_means: NDArray[np.float64]
    residuals: pd.DataFrame
    heading: str

    def heading_effect(self, h: ArrayLike) -> NDArray[np.float64]:
        """:math:`c_0 + c_1\\cos h + \\dots` [nT] at headings ``h`` [rad]."""
        c = np.array([self.coef[f"c{i}"] for i in range(1, 5)])
        return self.coef["c0"] + heading_features(h) @ c


def fit_heading_model(surveys: Mapping[int, pd.DataFrame] | None = None, *,
                      heading: str = "measured", method: str = "linear",
                      outside: str = "raise", decimals: int = 6) -> HeadingFit:
    r"""Fit the planar TL heading model to surveys of one grid taken at several headings.

    Solves, by least squares (:func:`scipy.linalg.lstsq`, SVD driver), for the per-node field
    :math:`B_e(n)` and shared :math:`c_1..c_4` in

    .. math:: b(n, h) = B_e(n) + \sum_k c_k\,(f_k(h) - \bar f_k),
              \quad f = (\cos h, \sin h, \cos 2h, \sin 2h),

    where :math:`\bar f_k` is the mean of feature k over all survey rows (so the heading terms
    average to zero and :math:`c_0 = -\sum_k c_k \bar f_k` in the uncentred form).

    Parameters
    ----------
    surveys : mapping {heading_deg: DataFrame}, optional
        Frames with columns ``x, y, theta, scalar_mag`` (as :func:`magnav.datasets.lab_survey`);
        default: the four UF lab surveys. Every survey must cover the same grid.
    heading : {"measured", "nominal"}
        Use each row's measured heading ``theta`` [rad], or the survey's nominal heading.
    method, outside
        Passed to :meth:`GridMap.from_points` for the returned map.
    decimals : int
        Rounding of the coordinates when matching nodes across surveys.

    Returns
    -------
    HeadingFit
    """
    if heading not in ("measured", "nominal"):
        raise ValueError(f"heading must be 'measured' or 'nominal', got {heading!r}")
    if surveys is None:
        surveys = {h: lab_survey(h) for h in LAB_HEADINGS_DEG}
    if len(surveys) < 2:
        raise ValueError("need surveys at two or more headings")
    frames = []
    for hdeg, df in surveys.items():
        missing = [c for c in ("x", "y", "theta", "scalar_mag") if c not in df]
        if missing:
            raise ValueError(f"survey at heading {hdeg} lacks column(s) {missing}")
        f = df[["x", "y", "theta", "scalar_mag"]].astype(float).copy()
        f["heading_deg"] = float(hdeg)
        frames.append(f)
    rows = pd.concat(frames, ignore_index=True)
    if not np.all(np.isfinite(rows[["x", "y", "theta", "scalar_mag"]].to_numpy())):
        raise ValueError("surveys contain NaN/inf values")
    key = list(zip(np.round(rows.x, decimals), np.round(rows.y, decimals), strict=True))
    nodes = sorted(set(key))
    index = {k: i for i, k in enumerate(nodes)}
    node = np.array([index[k] for k in key])
    counts = np.bincount(node, minlength=len(nodes))
    if np.any(counts != len(surveys)):
        bad = nodes[int(np.flatnonzero(counts != len(surveys))[0])]
        raise ValueError(f"node {bad} is not surveyed exactly once at every heading")
    h = (rows.theta.to_numpy() if heading == "measured"
         else np.deg2rad(rows.heading_deg.to_numpy()))
    F = heading_features(h)
    fbar = F.mean(axis=0)
    n, p_nodes = len(rows), len(nodes)
    A = np.zeros((n, p_nodes + 4))
    A[np.arange(n), node] = 1.0
    A[:, p_nodes:] = F - fbar
    b = rows.scalar_mag.to_numpy()
    sol = scipy.linalg.lstsq(A, b, lapack_driver="gelsd")[0]
    be, c = sol[:p_nodes], sol[p_nodes:]
    fitted = A @ sol
    resid = b - fitted
    node_mean = np.bincount(node, weights=b) / counts
    raw_resid = b - node_mean[node]
    xy = np.array(nodes)
    grid = GridMap.from_points(xy[:, 0], xy[:, 1], be, method=method, outside=outside,
                               decimals=decimals)
    coef = {"c0": float(-c @ fbar), **{f"c{i + 1}": float(c[i]) for i in range(4)}}
    table = pd.DataFrame({"x": rows.x, "y": rows.y, "heading_deg": rows.heading_deg, "h": h,
                          "b": b, "fitted": fitted, "residual": resid,
                          "raw_residual": raw_resid})
    dof = n - p_nodes - 4
    return HeadingFit(map=grid, coef=coef, residual_std=float(np.std(resid)),
                      raw_spread_std=float(np.std(raw_resid)),
                      residual_dof_std=float(np.sqrt(np.sum(resid**2) / dof)),
                      feature_means=fbar, residuals=table, heading=heading)


def lab_field(variant: str = "raw") -> GridMap:
    """The emulator's true field: ``"raw"`` = ``lab_map(0)``, or ``"heading_compensated"``."""
    if variant == "raw":
        return lab_map(0)
    if variant == "heading_compensated":
        return fit_heading_model().map
    raise ValueError(f"variant must be 'raw' or 'heading_compensated', got {variant!r}")


# ============================================================================ sensors
@dataclass(frozen=True)
class OwnshipModel:
    """Emulated platform field and magnetometers (all inferred; see the module docstring).

    Parameters
    ----------
    permanent : (3,) nT
        Permanent field of the robot at the scalar sensor, body frame.
    induced : (3, 3)
        Induced-field matrix D (dimensionless, body frame): field ``D b`` for body field ``b``.
    bias : float
        Constant offset of the scalar magnetometer [nT] (paper's eps19).
    velocity : float
        Motor term [nT per m/s] (paper's eps20 V).
    scalar_noise : float
        Scalar magnetometer white noise std [nT].
    vector_noise : float
        Vector magnetometer white noise std per axis [nT].
    tilt_std_deg : float
        Std of the random roll and pitch [deg].
    inclination_deg : float
        Inclination of the earth field (positive down).
    azimuth_deg : float
        Azimuth of the horizontal field in the lab frame, from +x towards +y.
    """

    permanent: tuple[float, float, float] = (730.0, -500.0, 250.0)
    induced: tuple[tuple[float, float, float], ...] = ((-0.004, 0.0015, 0.001),
                                                        (0.0015, 0.0085, -0.0005),
                                                        (0.001, -0.0005, 0.003))
    bias: float = 120.0
    velocity: float = 300.0
    scalar_noise: float = 10.0
    vector_noise: float = 5.0
    tilt_std_deg: float = 0.3
    inclination_deg: float = 57.0
    azimuth_deg: float = 0.0

    def direction(self) -> NDArray[np.float64]:
        """Unit earth-field direction in the lab frame (z up; points down for inclination > 0)."""
        i, a = math.radians(self.inclination_deg), math.radians(self.azimuth_deg)
        return np.array([math.cos(i) * math.cos(a), math.cos(i) * math.sin(a), -math.sin(i)])

    def as_dict(self) -> dict[str, Any]:
        """Parameters as plain lists/floats (for log metadata)."""
        return {"permanent": list(self.permanent), "induced": [list(r) for r in self.induced],
                "bias": self.bias, "velocity": self.velocity,
                "scalar_noise": self.scalar_noise, "vector_noise": self.vector_noise,
                "tilt_std_deg": self.tilt_std_deg, "inclination_deg": self.inclination_deg,
                "azimuth_deg": self.azimuth_deg}


def _body_rotation(theta: NDArray, roll: NDArray, pitch: NDArray) -> NDArray:
    """R = Rz(theta) Ry(pitch) Rx(roll), body to lab, shape (n, 3, 3)."""
    cz, sz = np.cos(theta), np.sin(theta)
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    R = np.empty((theta.size, 3, 3))
    R[:, 0] = np.stack([cz * cp, cz * sp * sr - sz * cr, cz * sp * cr + sz * sr], axis=1)
    R[:, 1] = np.stack([sz * cp, sz * sp * sr + cz * cr, sz * sp * cr - cz * sr], axis=1)
    R[:, 2] = np.stack([-sp, cp * sr, cp * cr], axis=1)
    return R


def sensor_readings(field: GridMap, x: ArrayLike, y: ArrayLike, theta: ArrayLike,
                    v: ArrayLike, rng: np.random.Generator,
                    model: OwnshipModel | None = None) -> pd.DataFrame:
    """Emulated magnetometer readings at poses ``(x, y, theta)`` moving at speed ``v``.

    Returns a frame with ``bt, bx, by, bz`` [nT] (see the module docstring), ``be_ref`` (the
    map value at the pose, nT) and ``interference`` (``bt - be_ref`` without the noise, nT).
    """
    model = OwnshipModel() if model is None else model
    x, y, theta, v = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (x, y, theta, v))
    x, y, theta, v = np.broadcast_arrays(x, y, theta, v)
    n = x.size
    be = np.asarray(field(x, y), dtype=float).reshape(n)
    tilt = math.radians(model.tilt_std_deg) * rng.standard_normal((2, n))
    R = _body_rotation(theta.reshape(n), tilt[0], tilt[1])
    bw = be[:, None] * model.direction()[None, :]
    b_body = np.einsum("nji,nj->ni", R, bw)
    D = np.asarray(model.induced, dtype=float)
    total = b_body + np.asarray(model.permanent, dtype=float) + b_body @ D.T
    clean = np.linalg.norm(total, axis=1) + model.bias + model.velocity * v.reshape(n)
    bt = clean + model.scalar_noise * rng.standard_normal(n)
    vec = b_body + model.vector_noise * rng.standard_normal((n, 3))
    return pd.DataFrame({"bt": bt, "bx": vec[:, 0], "by": vec[:, 1], "bz": vec[:, 2],
                         "be_ref": be, "interference": clean - be})


# ============================================================================ calibration
def fit_path_to_extent(waypoints: ArrayLike, extent: Sequence[float] = LAB_EXTENT, *,
                       margin: float = 0.1) -> tuple[NDArray[np.float64], str]:
    """Check that waypoints fit in ``extent`` shrunk by ``margin``; rescale/translate if not.

    Returns ``(waypoints, note)``: unchanged with a note saying so when they fit; otherwise
    scaled about their centre (uniformly, only down) and moved to the extent's centre, and the
    note says by how much.
    """
    wp = np.asarray(waypoints, dtype=float)
    x0, x1, y0, y1 = (float(e) for e in extent)
    lo = np.array([x0 + margin, y0 + margin])
    hi = np.array([x1 - margin, y1 - margin])
    pmin, pmax = wp.min(axis=0), wp.max(axis=0)
    if np.all(pmin >= lo) and np.all(pmax <= hi):
        return wp.copy(), (f"path x in [{pmin[0]:.2f}, {pmax[0]:.2f}], y in [{pmin[1]:.2f}, "
                           f"{pmax[1]:.2f}] m fits in the map extent (margin {margin} m); "
                           "unchanged")
    span = np.maximum(pmax - pmin, 1e-12)
    scale = float(min(1.0, *((hi - lo) / span)))
    centre = 0.5 * (pmin + pmax)
    target = 0.5 * (lo + hi)
    out = (wp - centre) * scale + target
    return out, (f"path x in [{pmin[0]:.2f}, {pmax[0]:.2f}], y in [{pmin[1]:.2f}, "
                 f"{pmax[1]:.2f}] m does not fit in the map extent (margin {margin} m): "
                 f"scaled by {scale:.3f} and moved by ({target[0] - centre[0]:+.2f}, "
                 f"{target[1] - centre[1]:+.2f}) m")


def drive_path(waypoints: ArrayLike, *, laps: int = 3, v_mean: float = 0.2, fs: float = 10.0,
               speed: str = "varying") -> pd.DataFrame:
    """Sample a drive along a closed waypoint path at ``fs`` [Hz], heading along the tangent.

    ``speed="varying"``: ``v_mean`` with slow +-20 % / +-10 % variations and a stop about
    every 55 s (so that the TL velocity term is identifiable); ``"constant"``: ``v_mean``.
    Returns ``t, x, y, theta, v_cmd, omega_cmd`` (log-schema units).
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 3:
        raise ValueError(f"waypoints must be (n >= 3, 2), got shape {wp.shape}")
    if speed not in ("varying", "constant"):
        raise ValueError(f"speed must be 'varying' or 'constant', got {speed!r}")
    if np.allclose(wp[0], wp[-1]):
        wp = wp[:-1]
    closed = np.vstack([wp, wp[:1]])
    s_wp = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    length = s_wp[-1]
    tangent = np.gradient(np.vstack([wp[-1:], wp, wp[:1]]), axis=0)[1:-1]
    head = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
    turn = 2 * np.pi * np.round((head[-1] - head[0]) / (2 * np.pi))
    head = np.concatenate([head, [head[0] + turn]])
    t = np.arange(0.0, 1.5 * laps * length / v_mean, 1.0 / fs)
    if speed == "varying":
        v = v_mean * (1 + 0.2 * np.sin(2 * np.pi * t / 17.0) + 0.1 * np.sin(2 * np.pi * t / 5.3))
        for t0 in np.arange(20.0, t[-1], 55.0):
            v = v * (1 - np.clip(1 - np.clip(np.abs(t - t0) - 1.5, 0, None) / 2.0, 0, 1))
    else:
        v = np.full_like(t, v_mean)
    s = np.cumsum(v) / fs
    keep = s < laps * length
    t, v, s = t[keep], v[keep], s[keep]
    s_lap = np.mod(s, length)
    x = np.interp(s_lap, s_wp, closed[:, 0])
    y = np.interp(s_lap, s_wp, closed[:, 1])
    theta_u = np.interp(s_lap, s_wp, head) + np.floor(s / length) * turn
    omega = np.gradient(theta_u) * fs
    theta = np.angle(np.exp(1j * theta_u))
    return pd.DataFrame({"t": t, "x": x, "y": y, "theta": theta, "v_cmd": v,
                         "omega_cmd": omega})


def emulate_calibration_run(field: GridMap, *, seed: int, model: OwnshipModel | None = None,
                            laps: int = 3, v_mean: float = 0.2, fs: float = 10.0,
                            speed: str = "varying", waypoints: ArrayLike | None = None
                            ) -> pd.DataFrame:
    """Emulated TL calibration drive: the lab's figure-8 (default) with the emulated sensors.

    Returns a log-schema frame (``t, x, y, theta, v_cmd, omega_cmd, bt, bx, by, bz``) plus
    ``be_ref`` [nT] (map at the mocap pose) and ``interference`` [nT, noise-free truth];
    ``attrs`` records ``emulated=True``, the seed, the model and the path note of
    :func:`fit_path_to_extent`.
    """
    model = OwnshipModel() if model is None else model
    wp = lab_path("figure8_path") if waypoints is None else np.asarray(waypoints, dtype=float)
    wp, note = fit_path_to_extent(wp, field.extent)
    drive = drive_path(wp, laps=laps, v_mean=v_mean, fs=fs, speed=speed)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xCA1]))
    sens = sensor_readings(field, drive.x, drive.y, drive.theta, drive.v_cmd, rng, model)
    df = pd.concat([drive, sens], axis=1)
    df.attrs.update({"emulated": True, "kind": "calibration", "seed": int(seed),
                     "path": "uf_lab/figure8_path.csv" if waypoints is None else "custom",
                     "path_note": note, "laps": int(laps), "speed": speed, "fs": fs,
                     "ownship": model.as_dict()})
    return df


def calibrate_tl(log: pd.DataFrame, field: GridMap, *,
                 terms: Sequence[str] = CALIBRATION_TERMS, ridge: float = 1e-3,
                 trim: int = 0, speed_column: str = "v_cmd") -> TollesLawson:
    """Fit TL in reference mode on a calibration log: target ``bt - field(x, y)``.

    The speed for the velocity term is the commanded ``v_cmd`` (the motor current follows
    it). Returns the fitted :class:`~magnav.tolles_lawson.TollesLawson` (``summary_`` holds the
    residual std and the condition number).
    """
    be = np.asarray(field(log["x"].to_numpy(), log["y"].to_numpy()), dtype=float)
    tl = TollesLawson(tuple(terms), ridge=ridge, trim=trim)
    vel = log[speed_column].to_numpy() if "velocity" in terms else None
    tl.fit(log["bx"].to_numpy(), log["by"].to_numpy(), log["bz"].to_numpy(),
           log["bt"].to_numpy(), reference=be, velocity=vel)
    return tl


# ============================================================================ closed loop
def run_lab_episode(field: GridMap, tl: TollesLawson, *, w_h: float, seed: int,
                    start: Sequence[float] = LAB_START, goal: Sequence[float] = LAB_GOAL,
                    model: OwnshipModel | None = None, max_steps: int | None = None,
                    init_mean: Sequence[float] | None = None, **params) -> pd.DataFrame:
    """One emulated closed-loop lab run: planner, robot, magnetometers, TL, particle filter.

    As :func:`magnav.simulate.run_episode` (the same loop, :func:`magnav.simulate.closed_loop`;
    same parameters, defaults :data:`magnav.simulate.PAPER_DEFAULTS` updated with
    :data:`LAB_PLANNER_DEFAULTS`, same stopping rules and random streams), except that the
    reading given to the filter is the TL-compensated scalar magnetometer ``bt_comp = bt - A c``
    of the emulated sensors (:func:`sensor_readings`), with ``tl`` fitted by
    :func:`calibrate_tl`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`EPISODE_COLUMNS` (log schema; ``entropy``, ``entropy_printed`` and
        ``entropy_gauss`` in bits, entropies before resampling; ``det_cov`` of the position
        block [m^4]). ``attrs``: every parameter, ``emulated=True``, ``start``, ``goal``,
        ``termination``, ``reached_goal``.
    """
    cfg, start_a, goal_a, max_steps = prepare_episode(
        field, start, goal, params, {**PAPER_DEFAULTS, **LAB_PLANNER_DEFAULTS}, max_steps)
    model = OwnshipModel() if model is None else model
    use_v = "velocity" in tl.terms

    rng_truth, rng_sensor, rng_filter, rng_plan = episode_rngs(seed)
    pf, planner = build_filter_and_planner(field, cfg, rng_filter)
    pf.initialize_gaussian(start_a if init_mean is None else init_mean, cfg["init_std"])

    def measure(truth, v, omega, rng):
        s = sensor_readings(field, truth[0], truth[1], truth[2], v, rng, model)
        bt, bx, by, bz = (s[c].to_numpy() for c in ("bt", "bx", "by", "bz"))
        z = float(bt[0] - tl.interference(bx, by, bz, bt,
                                          velocity=np.array([v]) if use_v else None)[0])
        return z, {"bt": bt[0], "bx": bx[0], "by": by[0], "bz": bz[0],
                   "be_ref": float(s.be_ref.iloc[0])}

    loop = closed_loop(field, pf, planner, start=start_a, goal=goal_a, w_h=w_h,
                       max_steps=max_steps, cfg=cfg, rng_truth=rng_truth,
                       rng_sensor=rng_sensor, rng_plan=rng_plan, measure=measure)
    for r in loop.records:
        r["resampled"], r["update_skipped"] = int(r["resampled"]), int(r["update_skipped"])
    df = loop.frame(EPISODE_COLUMNS, aliases=_LOOP_ALIASES)
    final = loop.final_xy
    df.attrs.update({k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.items()})
    df.attrs.update({
        "emulated": True, "kind": "closed_loop", "w_h": float(w_h), "seed": int(seed),
        "start": start_a.tolist(), "goal": goal_a.tolist(), "max_steps": int(max_steps),
        "termination": loop.termination,
        "reached_goal": bool(math.hypot(final[0] - goal_a[0], final[1] - goal_a[1])
                             < cfg["goal_tolerance"]),
        "tl_terms": list(tl.terms), "tl_coef": tl.coef_.tolist(), "ownship": model.as_dict(),
        "wall_s": loop.wall_s,
    })
    return df


#: Entropy estimators of a closed-loop log for :func:`iqr_outlier_table`: name -> column.
ENTROPY_ESTIMATORS: dict[str, str] = {"corrected": "entropy", "printed": "entropy_printed"}


def iqr_outliers(df: pd.DataFrame, column: str = "entropy", *, k: float = 1.5) -> pd.DataFrame:
    r"""Per-step 1.5 IQR (Tukey) outlier marks of one entropy column of a closed-loop log.

    The fences are those of :func:`magnav.outliers.iqr_filter` over the whole run (offline),
    computed from the finite values; NaN values are left out (never outliers), and an
    infinite value (the printed estimator is ``+inf`` when a particle has zero weight) counts
    as an outlier beyond the fence on its side.

    Timing, with the filter's cycle at step k (predict from the set :math:`\{x_{k-1}, w_{k-1}\}`,
    update, entropy, then resample if ESS < N/2):

    * ``at_resampling``: ``resampled[k] = 1``; the filter resampled at the end of step k,
      *after* this entropy value was computed from the same (uneven) posterior weights
      :math:`w_k` whose ESS triggered the resampling;
    * ``after_resampling``: ``resampled[k-1] = 1``; the set propagated into step k carried
      the uniform weights 1/N that the resampling of step k-1 left.

    Both can hold (two resamplings in a row).

    Returns
    -------
    pandas.DataFrame
        Index of ``df``; ``value`` (the column), ``filtered`` (NaN at outliers), ``outlier``,
        ``high`` (above the upper fence), ``at_resampling``, ``after_resampling`` (bool);
        ``attrs["fences"] = (lo, hi)``.
    """
    from magnav.outliers import iqr_bounds, iqr_filter

    v = df[column].to_numpy(dtype=float)
    inf = np.isinf(v)
    finite = np.where(inf, np.nan, v)
    filtered, mask = iqr_filter(finite, k=k, nan_policy="omit")
    mask = mask | inf
    filtered[inf] = np.nan
    ok = np.isfinite(finite)
    lo, hi = iqr_bounds(finite[ok], k) if ok.any() else (np.nan, np.nan)
    res = df["resampled"].to_numpy() > 0
    out = pd.DataFrame({"value": v, "filtered": filtered, "outlier": mask,
                        "high": mask & ((v > hi) | (v == np.inf)),
                        "at_resampling": res, "after_resampling": np.r_[False, res[:-1]]},
                       index=df.index)
    out.attrs["fences"] = (lo, hi)
    return out


def iqr_outlier_table(runs: Mapping[float, pd.DataFrame], *, k: float = 1.5,
                      estimators: Mapping[str, str] | None = None
                      ) -> tuple[pd.DataFrame, dict[tuple[str, float], pd.DataFrame]]:
    """1.5 IQR outliers of the entropy estimators of every run, and where they sit.

    Parameters
    ----------
    runs : mapping {w_h: closed-loop log}
        Frames with ``resampled`` and the estimator columns (:func:`run_lab_episode` or a
        loaded log).
    k : float
        Fence multiplier.
    estimators : mapping {name: column}, optional
        Default :data:`ENTROPY_ESTIMATORS` (the corrected Boers entropy and the paper's printed
        estimator); an estimator whose column a log lacks is skipped for that log.

    Returns
    -------
    (table, marks)
        ``table``: one row per estimator and run, columns ``estimator, w_h, n_points,
        n_outliers, n_outliers_at_resampling, n_outliers_after_resampling, n_resampled,
        column, n_outliers_high, n_outliers_at_or_after_resampling, n_outliers_elsewhere,
        fence_lo, fence_hi`` (the timing of "at" and "after" as in :func:`iqr_outliers`:
        at = the filter resampled at the end of that step, after computing the value; after =
        it resampled at the previous step). ``marks``: ``{(estimator, w_h): frame of
        iqr_outliers}``.
    """
    estimators = ENTROPY_ESTIMATORS if estimators is None else estimators
    rows, marks = [], {}
    for name, col in estimators.items():
        for w, df in runs.items():
            if col not in df:
                continue
            m = iqr_outliers(df, col, k=k)
            marks[(name, float(w))] = m
            o = m.outlier.to_numpy()
            at, after = m.at_resampling.to_numpy(), m.after_resampling.to_numpy()
            rows.append({
                "estimator": name, "w_h": float(w), "n_points": int(df[col].notna().sum()),
                "n_outliers": int(o.sum()), "n_outliers_at_resampling": int((o & at).sum()),
                "n_outliers_after_resampling": int((o & after).sum()),
                "n_resampled": int(at.sum()), "column": col,
                "n_outliers_high": int(m.high.sum()),
                "n_outliers_at_or_after_resampling": int((o & (at | after)).sum()),
                "n_outliers_elsewhere": int((o & ~at & ~after).sum()),
                "fence_lo": m.attrs["fences"][0], "fence_hi": m.attrs["fences"][1]})
    return pd.DataFrame(rows), marks


@dataclass
class LabExperiment:
    """Result of :func:`run_lab_experiment` (all emulated).

    Attributes: ``field`` (true map = filter map), ``calibration`` (calibration log),
    ``tl`` (fitted compensator), ``tl_summary`` (residual std, injected noise, condition
    number, ...), ``runs`` ({w_h: episode frame}), ``files`` ({name: written path}),
    ``model`` (the emulated platform, reused by :func:`run_lab_runs`).
    """

    field: GridMap
    calibration: pd.DataFrame
    tl: TollesLawson
    tl_summary: dict[str, Any]
    runs: dict[float, pd.DataFrame] = dc_field(default_factory=dict)
    files: dict[str, Path] = dc_field(default_factory=dict)
    model: OwnshipModel = dc_field(default_factory=OwnshipModel)


def run_lab_experiment(out_dir: str | Path | None = None, *,
                       w_h_values: Sequence[float] = LAB_WH, seed: int = 0,
                       field_variant: str = "raw", model: OwnshipModel | None = None,
                       laps: int = 3, terms: Sequence[str] = CALIBRATION_TERMS,
                       ridge: float = 1e-3, start: Sequence[float] = LAB_START,
                       goal: Sequence[float] = LAB_GOAL, max_steps: int | None = None,
                       **params) -> LabExperiment:
    """Emulated lab experiment: calibration drive, TL fit, one closed-loop run per ``w_h``.

    Every run uses the same ``seed`` (common random numbers across ``w_h``). When
    ``out_dir`` is given the logs are written there in the log schema
    (:func:`magnav.logs.write_log`): ``lab_emulated_calibration.csv`` and
    ``lab_emulated_wh<label>.csv`` (label from :func:`wh_label`).
    """
    model = OwnshipModel() if model is None else model
    fld = lab_field(field_variant)
    cal = emulate_calibration_run(fld, seed=seed, model=model, laps=laps)
    tl = calibrate_tl(cal, fld, terms=terms, ridge=ridge)
    vel = cal["v_cmd"].to_numpy() if "velocity" in tl.terms else None
    comp = tl.transform(cal.bx, cal.by, cal.bz, cal.bt, velocity=vel, detrend=None)
    resid = comp - cal.be_ref.to_numpy()
    summary = {"dataset": "emulated lab calibration (figure-8)", "mode": "reference",
               "terms": "+".join(tl.terms), "n": len(cal),
               "raw_std_nT": float(np.std(cal.bt - cal.be_ref)),
               "residual_std_nT": float(np.std(resid)), "residual_mean_nT": float(resid.mean()),
               "injected_noise_nT": model.scalar_noise, "cond": float(tl.cond_),
               "ridge": ridge, "path_note": cal.attrs["path_note"]}
    cal["bt_comp"] = comp
    exp = LabExperiment(field=fld, calibration=cal, tl=tl, tl_summary=summary, model=model)
    meta = {"emulated": True, "field_variant": field_variant, "seed": int(seed)}
    if out_dir is not None:
        out = Path(out_dir)
        exp.files["calibration"] = write_log(cal, out / "lab_emulated_calibration.csv",
                                             metadata={**meta, "tl_summary": summary})
    exp.runs = run_lab_runs(exp, w_h_values, seed=seed, start=start, goal=goal,
                            max_steps=max_steps, **params)
    for w, df in exp.runs.items():
        df.attrs["field_variant"] = field_variant
        if out_dir is not None:
            exp.files[f"wh{wh_label(w)}"] = write_log(
                df, Path(out_dir) / f"lab_emulated_wh{wh_label(w)}.csv", metadata=meta)
    return exp


def run_lab_runs(exp: LabExperiment, w_h_values: Sequence[float] = LAB_WH, *, seed: int,
                 start: Sequence[float] = LAB_START, goal: Sequence[float] = LAB_GOAL,
                 max_steps: int | None = None, **params) -> dict[float, pd.DataFrame]:
    """Closed-loop runs, one per ``w_h``, on the field, compensator and platform of ``exp``.

    :func:`run_lab_episode` with ``exp.field``, ``exp.tl`` and ``exp.model``, the same
    ``seed`` for every run (common random numbers). Used by :func:`run_lab_experiment` and to
    rerun the same weights with other planner parameters (e.g. ``w_d=PAPER_W_D``) without a
    new calibration. Returns ``{w_h: episode frame}`` (not written to disk).
    """
    return {float(w): run_lab_episode(exp.field, exp.tl, w_h=float(w), seed=seed, start=start,
                                      goal=goal, model=exp.model, max_steps=max_steps,
                                      **params)
            for w in w_h_values}


#: Columns of :func:`run_table`.
RUN_TABLE_COLUMNS = ("w_d", "w_d_source", "w_h", "steps", "termination", "reached_goal",
                     "final_dist_goal_m", "rmse_m", "mean_log10_det_cov")


def run_summary(df: pd.DataFrame, *, w_d: float | None = None,
                w_h: float | None = None) -> dict[str, Any]:
    """One row of :func:`run_table` for a closed-loop log.

    ``w_d`` [per mm] and ``w_h`` default to ``df.attrs`` (NaN when missing). ``steps``: the
    recorded steps; ``termination`` (``"goal"``, ``"left_map"``, ``"max_steps"``, or
    ``"unknown"`` for a log without it); ``final_dist_goal_m``: distance [m] of the *true*
    position at the last recorded step to the goal (``attrs["goal"]``, default
    :data:`LAB_GOAL`; a run that left the map has no record of the step that left, so it is the
    last position on the map); ``reached_goal``: ``attrs["reached_goal"]`` when present, else
    that distance < ``goal_tolerance``; ``rmse_m``: RMS position error of the estimate over
    the run [m]; ``mean_log10_det_cov``: time-average of log10 det(position covariance)
    [log10 m^4] (both as in :func:`magnav.simulate.summarize_episode`; NaN for a run without
    steps).
    """
    a = df.attrs
    w_d = float(a.get("w_d", float("nan"))) if w_d is None else float(w_d)
    w_h = float(a.get("w_h", float("nan"))) if w_h is None else float(w_h)
    goal = np.asarray(a.get("goal", LAB_GOAL), dtype=float)[:2]
    tol = float(a.get("goal_tolerance", PAPER_DEFAULTS["goal_tolerance"]))
    if len(df):
        xy = df[["x", "y"]].to_numpy(dtype=float)
        final = xy[-1]
        err2 = (df.x - df.x_est).to_numpy() ** 2 + (df.y - df.y_est).to_numpy() ** 2
        rmse = float(np.sqrt(np.mean(err2)))
        mean_log_det = float(np.mean(np.log10(df.det_cov.to_numpy(dtype=float))))
    else:
        final = np.asarray(a.get("start", LAB_START), dtype=float)[:2]
        rmse = mean_log_det = float("nan")
    dist = float(np.hypot(*(final - goal)))
    reached = bool(a["reached_goal"]) if "reached_goal" in a else bool(dist < tol)
    if not math.isfinite(w_d):
        source = "unknown"
    elif math.isclose(w_d, PAPER_W_D, rel_tol=1e-9):
        source = "paper"
    elif math.isclose(w_d, float(LAB_PLANNER_DEFAULTS["w_d"]), rel_tol=1e-9):
        source = "inferred"
    else:
        source = "custom"
    return {"w_d": w_d, "w_d_source": source, "w_h": w_h, "steps": int(len(df)),
            "termination": str(a.get("termination", "unknown")), "reached_goal": reached,
            "final_dist_goal_m": dist, "rmse_m": rmse, "mean_log10_det_cov": mean_log_det}


def run_table(runs: Mapping[tuple[float, float], pd.DataFrame]) -> pd.DataFrame:
    """Outcome of every run: one :func:`run_summary` row per ``(w_d, w_h)`` key of ``runs``.

    Columns :data:`RUN_TABLE_COLUMNS`, sorted by ``w_d`` (descending: the lab default first)
    and ``w_h``.
    """
    rows = [run_summary(df, w_d=wd, w_h=wh) for (wd, wh), df in runs.items()]
    table = pd.DataFrame(rows, columns=list(RUN_TABLE_COLUMNS))
    return table.sort_values(["w_d", "w_h"], ascending=[False, True],
                             ignore_index=True)


def run_table_text(table: pd.DataFrame) -> str:
    """One sentence per distance weight of a :func:`run_table`: how each run ended.

    E.g. ``"w_d = 0.1/mm (inferred; paper 1/500): w_h = 0 goal after 61 steps (0.14 m from
    the goal), w_h = 0.5 left_map after 22 steps (2.31 m from the goal); ..."``, then, per
    weight, how many of its runs with ``w_h > 0`` reached the goal and how many left the map.
    """
    out = []
    for wd, t in table.groupby("w_d", sort=False, dropna=False):
        parts = [f"w_h = {r.w_h:g} {r.termination} after {r.steps} steps "
                 f"({r.final_dist_goal_m:.2f} m from the goal)" for r in t.itertuples()]
        pos = t[t.w_h > 0]
        tail = ""
        if len(pos):
            tail = (f" Of the {len(pos)} runs with w_h > 0, {int(pos.reached_goal.sum())} "
                    f"reached the goal and {int((pos.termination == 'left_map').sum())} left "
                    "the map.")
        out.append(f"{w_d_text(wd)}: " + "; ".join(parts) + "." + tail)
    return "\n".join(out)


def outlier_text(table: pd.DataFrame) -> str:
    """One sentence per estimator of an :func:`iqr_outlier_table`: outliers and where they sit.

    E.g. ``"corrected estimator: 0 outliers in 4 runs."`` and ``"printed estimator: 36
    outliers in 4 runs (36 above the upper fence): 33 at resampling steps, 11 after one, 3
    elsewhere (a step can be both at and after a resampling)."``, one per line.
    """
    lines = []
    for name, t in table.groupby("estimator", sort=False):
        n = int(t.n_outliers.sum())
        line = f"{name} estimator: {n} outlier{'s' * (n != 1)} in {len(t)} runs"
        if n:
            line += (f" ({int(t.n_outliers_high.sum())} above the upper fence): "
                     f"{int(t.n_outliers_at_resampling.sum())} at resampling steps, "
                     f"{int(t.n_outliers_after_resampling.sum())} after one, "
                     f"{int(t.n_outliers_elsewhere.sum())} elsewhere (a step can be both at "
                     "and after a resampling)")
        lines.append(line + ".")
    return "\n".join(lines) if lines else "no entropy estimator in these logs."
