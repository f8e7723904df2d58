"""Checks of user input at the public boundary, with errors that name the parameter.

Each helper raises :class:`TypeError` (wrong kind: a string where a number is due) or
:class:`ValueError` (out of range), always naming the parameter and showing the value with
``!r``, so that a mistake is reported by magnav rather than from deep inside numpy or pandas.
:func:`check_episode` is the closed loop's check (:func:`magnav.loop.prepare_episode`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["check_number", "check_int", "check_seed", "check_vector", "check_episode",
           "check_units", "UNITS_RATIO_MAX", "MAX_DEFAULT_STEPS"]

#: Largest ratio between the map's grid spacing and the robot's step v*dt (and smallest ratio
#: between the map's extent and the step) accepted before suspecting mm vs m.
UNITS_RATIO_MAX = 1000.0
#: Largest default step cap (3x the start-goal distance in steps + 50) accepted.
MAX_DEFAULT_STEPS = 50_000


def _kind(value) -> str:
    return type(value).__name__


def check_number(name: str, value, *, minimum: float | None = None,
                 exclusive: bool = False, maximum: float | None = None) -> float:
    """``value`` as a finite float; a string, bool or None is refused with the name.

    ``minimum`` (``exclusive``: strictly above) and ``maximum`` bound it.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number; got {value!r} (a {_kind(value)})")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number; got {value!r}")
    if minimum is not None and (v <= minimum if exclusive else v < minimum):
        rel = ">" if exclusive else ">="
        raise ValueError(f"{name} must be {rel} {minimum:g}; got {value!r}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{name} must be <= {maximum:g}; got {value!r}")
    return v


def check_int(name: str, value, *, minimum: int | None = None) -> int:
    """``value`` as an int (a whole float such as 250.0 is accepted); strings are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be an integer; got {value!r} (a {_kind(value)})")
    if not (math.isfinite(float(value)) and float(value) == int(value)):
        raise ValueError(f"{name} must be an integer; got {value!r}")
    v = int(value)
    if minimum is not None and v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return v


def check_seed(seed) -> int:
    """A seed: a non-negative integer (what :class:`numpy.random.SeedSequence` takes)."""
    return check_int("seed", seed, minimum=0)


def check_vector(name: str, value, size: int, *, minimum: float | None = None) -> np.ndarray:
    """``value`` as a float array of ``size`` finite numbers (each >= ``minimum``)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"{name} must be a sequence of {size} numbers; got {value!r}")
    if len(value) != size:
        raise ValueError(f"{name} must have {size} entries; got {len(value)}: {value!r}")
    for i, v in enumerate(value):
        check_number(f"{name}[{i}]", v, minimum=minimum)
    return np.asarray(value, dtype=float)


#: (check, keyword arguments) of each numeric parameter of :data:`magnav.params.PAPER_DEFAULTS`.
_INTS = {"n_particles": 2, "n_hypotheses": 2, "horizon": 1}
_NUMBERS = {"v": dict(minimum=0.0, exclusive=True), "alpha": dict(minimum=0.0, exclusive=True,
                                                                  maximum=1.0),
            "w_d": dict(minimum=0.0), "dt": dict(minimum=0.0, exclusive=True),
            "sigma": dict(minimum=0.0, exclusive=True),
            "resample_threshold": dict(minimum=0.0, maximum=1.0),
            "goal_tolerance": dict(minimum=0.0, exclusive=True)}


def check_episode(cfg: Mapping, start: np.ndarray, goal: np.ndarray) -> None:
    """Check the parameters of an episode (``cfg``: every key of PAPER_DEFAULTS).

    Refuses numbers given as strings, ``v <= 0``, ``goal_tolerance <= 0``, a negative ``w_d``,
    a start heading outside [-2 pi, 2 pi] (degrees?), and a goal within ``goal_tolerance`` of
    the start.
    """
    for k, lo in _INTS.items():
        check_int(k, cfg[k], minimum=lo)
    for k, kw in _NUMBERS.items():
        check_number(k, cfg[k], **kw)
    if cfg["alpha"] == 1.0:
        raise ValueError(f"alpha must be in (0, 1); got {cfg['alpha']!r}")
    check_vector("motion_std", cfg["motion_std"], 3, minimum=0.0)
    check_vector("init_std", cfg["init_std"], 3, minimum=0.0)
    if cfg["eer_reference"] == "filter" and min(cfg["init_std"]) <= 0:
        raise ValueError("eer_reference='filter' needs the entropy of the initial belief, "
                         f"which is undefined for init_std={cfg['init_std']!r} with a zero")
    om = cfg["omegas_deg"]
    if isinstance(om, (str, bytes)) or not isinstance(om, (Sequence, np.ndarray)) or not len(om):
        raise TypeError(f"omegas_deg must be a non-empty sequence of numbers [deg/s]; got {om!r}")
    for i, w in enumerate(om):
        check_number(f"omegas_deg[{i}]", w)
    theta = float(start[2])
    if abs(theta) > 2.0 * math.pi:
        raise ValueError(f"start heading {theta!r} is outside [-2 pi, 2 pi] rad: degrees? "
                         f"(use math.radians({theta!r}))")
    gap = math.hypot(goal[0] - start[0], goal[1] - start[1])
    if gap < cfg["goal_tolerance"]:
        raise ValueError(f"goal {tuple(goal.tolist())!r} is within goal_tolerance="
                         f"{cfg['goal_tolerance']!r} m of the start {tuple(start[:2].tolist())!r}"
                         ": nothing to do")


def check_units(field, v: float, dt: float, n_steps: int | None = None) -> None:
    """Refuse a map whose grid spacing or extent is ~1000x off the robot's step ``v * dt``
    (a map in millimetres with speeds in metres), and a default step cap above
    :data:`MAX_DEFAULT_STEPS`."""
    step = v * dt
    x0, x1, y0, y1 = field.extent
    spacing = (field.dx, field.dy) if hasattr(field, "dx") and hasattr(field, "dy") else None
    if spacing is not None:
        ratio = float(max(spacing)) / step
        if ratio > UNITS_RATIO_MAX:
            raise ValueError(f"the map's grid spacing {max(spacing):g} is {ratio:.3g}x the "
                             f"robot's step v*dt = {step:g} m: is the map in millimetres (or "
                             "v in mm/s)? Give the map, poses and v in metres")
    span = max(x1 - x0, y1 - y0)
    if span < step:
        raise ValueError(f"the map ({span:g} across) is smaller than one robot step v*dt = "
                         f"{step:g} m: units?")
    if n_steps is not None and n_steps > MAX_DEFAULT_STEPS:
        raise ValueError(f"the default step cap is {n_steps} steps (3x the start-goal distance "
                         f"at v*dt = {step:g} m per step) > {MAX_DEFAULT_STEPS}: are the poses "
                         "in millimetres? Use metres, or pass max_steps explicitly")
