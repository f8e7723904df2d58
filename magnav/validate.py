"""Check notebook parameters and episode inputs in the parent process, before any work starts.

A notebook's parameters arrive from its ``parameters`` cell, from papermill (``-p name value``
passes text unless it reads as a number or a boolean: ``-p goal '[4.0,2.0]'`` gives the
*string* ``'[4.0,2.0]'``; ``-y``/``-r`` give real lists) or from a widget. :func:`check_parameters`
converts what can be converted without guessing (a whole float where an integer goes, a tuple
or NumPy array where a list goes, NumPy scalars) and refuses everything else with a
:class:`ParameterError` whose message is one line naming the parameter and showing the value.
:func:`check_episode_inputs` checks a start pose and a goal against a map (on the map, finite),
so that :func:`magnav.simulate.run_sweep` refuses them before dispatching to its workers
rather than from inside every joblib worker.

Usage in a notebook, in the cell right after the ``parameters`` cell::

    from magnav.validate import check_parameters
    globals().update(check_parameters(globals()))

Only the names of :data:`SCHEMA` found in the mapping are checked and returned.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["ParameterError", "SCHEMA", "check_parameters", "check_parameter",
           "check_episode_inputs", "check_pose", "check_point"]


class ParameterError(ValueError):
    """A parameter has the wrong type or value (the message is one line)."""


_HINT_TEXT = " (papermill -p passes text: give lists with -y 'name: [..]' or -r)"


def _show(value: Any) -> str:
    if isinstance(value, str):
        return f"the string {value!r}"
    return f"{value!r}"


def _fail(name: str, what: str, value: Any, hint: str = "") -> ParameterError:
    return ParameterError(f"{name} must be {what}; got {_show(value)}{hint}")


def _number(name: str, value: Any, what: str) -> float:
    """A finite real number (bool and text refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise _fail(name, what, value, _HINT_TEXT if isinstance(value, str) else "")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(name, what, value)
    return x


def _integer(name: str, value: Any, what: str) -> int:
    """An integer; a whole float (250.0, e.g. from YAML) is converted."""
    x = _number(name, value, what)
    if x != int(x):
        raise _fail(name, what, value)
    return int(x)


def integer(low: int | None = None) -> Callable[[str, Any], int]:
    """Kind: an integer >= ``low``."""
    what = "an integer" + ("" if low is None else f" >= {low}")

    def check(name: str, value: Any) -> int:
        x = _integer(name, value, what)
        if low is not None and x < low:
            raise _fail(name, what, value)
        return x

    return check


def real(low: float | None = None, *, strict: bool = False) -> Callable[[str, Any], float]:
    """Kind: a finite real number >= ``low`` (> ``low`` with ``strict``)."""
    what = "a finite number" + ("" if low is None else f" {'>' if strict else '>='} {low:g}")

    def check(name: str, value: Any) -> float:
        x = _number(name, value, what)
        if low is not None and (x <= low if strict else x < low):
            raise _fail(name, what, value)
        return x

    return check


def optional(kind: Callable[[str, Any], Any]) -> Callable[[str, Any], Any]:
    """Kind: ``None`` or ``kind``."""

    def check(name: str, value: Any) -> Any:
        return None if value is None else kind(name, value)

    return check


def numbers_list(size: int | None = None, *, low: float | None = None, meaning: str = ""
                 ) -> Callable[[str, Any], list[float]]:
    """Kind: a list (or tuple / 1-D array) of finite numbers, of length ``size`` if given."""
    what = (f"a list of {size} numbers" if size else "a non-empty list of numbers") + (
        f" >= {low:g}" if low is not None else "") + (f" ({meaning})" if meaning else "")

    def check(name: str, value: Any) -> list[float]:
        if isinstance(value, str):
            raise _fail(name, what, value, _HINT_TEXT)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)) or (size and len(value) != size) or not value:
            raise _fail(name, what, value)
        out = [_number(name, v, what) if not isinstance(v, str) else None for v in value]
        if any(v is None for v in out) or (low is not None and min(out) < low):
            raise _fail(name, what, value)
        return out

    return check


def text() -> Callable[[str, Any], str]:
    """Kind: a string (a path is converted)."""

    def check(name: str, value: Any) -> str:
        if hasattr(value, "__fspath__"):
            value = str(value)
        if not isinstance(value, str) or not value:
            raise _fail(name, "a non-empty string", value)
        return value

    return check


def text_list() -> Callable[[str, Any], list[str]]:
    """Kind: a list of strings."""

    def check(name: str, value: Any) -> list[str]:
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or not all(
                isinstance(v, str) for v in value):
            raise _fail(name, "a list of strings", value, _HINT_TEXT if isinstance(value, str)
                        else "")
        return list(value)

    return check


def boolean() -> Callable[[str, Any], bool]:
    """Kind: True or False."""

    def check(name: str, value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise _fail(name, "True or False", value)
        return bool(value)

    return check


#: Every notebook parameter name and its kind (the same name means the same thing everywhere).
SCHEMA: dict[str, Callable[[str, Any], Any]] = {
    "results_dir": text(), "map_spec": text(), "heading": text(), "field_variant": text(),
    "planner": text(), "log_dir": optional(text()), "terms": text_list(),
    "start": numbers_list(3, meaning="x [m], y [m], theta [rad]"),
    "goal": numbers_list(2, meaning="x [m], y [m]"),
    "peak": numbers_list(2, meaning="x [m], y [m]"),
    "pose": numbers_list(3, meaning="x [m], y [m], theta [rad]"),
    "seed": integer(0), "seeds": integer(1), "ablation_seeds": integer(1), "laps": integer(1),
    "n_particles": integer(2), "n_hypotheses": integer(2), "horizon": integer(1),
    "max_steps": optional(integer(1)), "n_jobs": integer(-1),
    "ellipse_every": integer(1), "ellipses_every": integer(1), "lab_heading_deg": integer(),
    "w_h": real(0.0), "ablation_w_h": real(0.0), "w_d": real(0.0, strict=True),
    "weights": numbers_list(low=0.0), "w_h_values": numbers_list(low=0.0),
    "compare": numbers_list(2, low=0.0), "amplitude": real(), "sigma": real(0.0, strict=True),
    "resolution": real(0.0, strict=True), "iqr_k": real(0.0, strict=True),
    "ridge": real(0.0), "show_heading_differences": boolean(),
    "store_dir": optional(text()), "backend": optional(text()), "scheduler": optional(text()),
    "maps": text_list(), "planners": text_list(), "pareto_maps": text_list(),
    "n_seeds": integer(1), "pareto_seeds": integer(1),
}


def check_parameter(name: str, value: Any) -> Any:
    """``value`` of parameter ``name`` (a key of :data:`SCHEMA`) converted, or ParameterError."""
    if name not in SCHEMA:
        raise KeyError(f"no parameter {name!r} in magnav.validate.SCHEMA; known: "
                       f"{sorted(SCHEMA)}")
    return SCHEMA[name](name, value)


def check_parameters(values: Mapping[str, Any], names: Sequence[str] | None = None
                     ) -> dict[str, Any]:
    """The parameters of :data:`SCHEMA` found in ``values``, converted; raise on the first bad one.

    Parameters
    ----------
    values : mapping
        E.g. a notebook's ``globals()``; names outside :data:`SCHEMA` are ignored.
    names : sequence of str, optional
        Check only these (each must be in ``values`` and in :data:`SCHEMA`).

    Returns
    -------
    dict
        ``{name: converted value}`` (e.g. ``goal`` as a list of two floats, ``n_particles`` as
        an int).

    Raises
    ------
    ParameterError
        One line, e.g. ``goal must be a list of 2 numbers (x [m], y [m]); got the string
        '[4.0,2.0]' (papermill -p passes text: ...)``.
    """
    if names is None:
        names = [n for n in SCHEMA if n in values]
    missing = [n for n in names if n not in values]
    if missing:
        raise KeyError(f"parameters {missing!r} not given")
    return {n: check_parameter(n, values[n]) for n in names}


def check_point(name: str, p: Any, field: Any = None, size: int = 2) -> np.ndarray:
    """A point (``size`` = 2) or pose (3) as a float array, on ``field``'s map if given."""
    meaning = "x [m], y [m]" if size == 2 else "x [m], y [m], theta [rad]"
    xy = np.asarray(numbers_list(size, meaning=meaning)(name, p), dtype=float)
    if field is not None and not bool(field.contains(xy[0], xy[1])):
        x0, x1, y0, y1 = field.extent
        raise ParameterError(f"{name} ({xy[0]:g}, {xy[1]:g}) is not on the map: x in "
                             f"[{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] m; got {p!r}")
    return xy


def check_pose(name: str, p: Any, field: Any = None) -> np.ndarray:
    """A pose (x, y, theta) as a float array (3,), its position on ``field`` if given."""
    return check_point(name, p, field, size=3)


def check_episode_inputs(field: Any, start: Any, goal: Any, *, max_steps: Any = None,
                         grid: Mapping[str, Any] | None = None) -> None:
    """Refuse a bad start, goal, step cap or sweep grid with one line, before any run starts.

    ``start`` (x [m], y [m], theta [rad]) and ``goal`` (x [m], y [m]) must be finite and on
    ``field`` (a :class:`~magnav.maps.GridMap`); ``max_steps`` None or an integer >= 1;
    ``grid`` values of ``w_h`` numbers >= 0 and of ``seed`` integers >= 0. Other keys are left
    to :func:`magnav.loop.prepare_episode`.
    """
    check_pose("start", start, field)
    check_point("goal", goal, field)
    check_parameter("max_steps", max_steps)
    for key, kind in (("w_h", "w_h"), ("seed", "seed")):
        if grid is not None and key in grid:
            vals = grid[key]
            if isinstance(vals, str):
                raise _fail(f"grid[{key!r}]", "a list of values", vals)
            for v in vals:
                check_parameter(kind, v)
