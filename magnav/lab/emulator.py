r"""The emulated lab robot: its platform field, its magnetometers, and the drives it makes.

**Everything the emulator produces is emulated, not measured**: the paper's hardware logs are
not public. What is real is the map (the UF lab surveys, :func:`magnav.io.datasets.lab_map`) and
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
  (first harmonic about 480 nT, second about 80 nT; see
  :func:`magnav.calibration.heading.fit_heading_model`).

Drives (:func:`drive_path`, :func:`emulate_calibration_run`): the lab's figure-8 path (checked
against the map extent and rescaled only if it does not fit) at a varying speed, with the
emulated sensors; the TL fit and the closed loop on top of them are :mod:`magnav.lab.experiment`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from magnav.io.datasets import lab_path
from magnav.maps.grid import GridMap
from magnav.params import LAB_EXTENT, OWNSHIP_DEFAULTS

__all__ = ["OwnshipModel", "sensor_readings", "fit_path_to_extent", "drive_path",
           "emulate_calibration_run"]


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

    permanent: tuple[float, float, float] = OWNSHIP_DEFAULTS["permanent"]
    induced: tuple[tuple[float, float, float], ...] = OWNSHIP_DEFAULTS["induced"]
    bias: float = OWNSHIP_DEFAULTS["bias"]
    velocity: float = OWNSHIP_DEFAULTS["velocity"]
    scalar_noise: float = OWNSHIP_DEFAULTS["scalar_noise"]
    vector_noise: float = OWNSHIP_DEFAULTS["vector_noise"]
    tilt_std_deg: float = OWNSHIP_DEFAULTS["tilt_std_deg"]
    inclination_deg: float = OWNSHIP_DEFAULTS["inclination_deg"]
    azimuth_deg: float = OWNSHIP_DEFAULTS["azimuth_deg"]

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
