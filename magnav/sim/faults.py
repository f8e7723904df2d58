r"""Faults as data: spikes, biases, dropouts and kidnappings applied to a simulated episode.

Each fault is a small frozen dataclass; :func:`magnav.sim.episode.run_episode` takes a list of
them (``faults=[...]``) and applies them at the given steps k (the loop's 1-based step):

- :class:`Outlier` adds ``offset`` [nT] to the reading of step ``step``;
- :class:`Bias` adds ``offset`` [nT] to the readings of steps ``start .. start + steps - 1``;
- :class:`Drift` adds ``rate * (k - start) * dt`` [nT] to every reading from step ``start``
  (a diurnal-like linear drift; ``rate`` [nT/s]);
- :class:`Dropout` replaces those readings by NaN (no reading);
- :class:`Kidnap` moves the *true* robot by ``(dx, dy)`` [m] after its motion at step ``step``
  (the filter is not told).

:func:`reading_fault` and :func:`kidnap_offset` are the two hooks the loop calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Outlier", "Bias", "Drift", "Dropout", "Kidnap", "Fault", "check_faults",
           "reading_fault", "kidnap_offset"]


def _step(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return value


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number; got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Outlier:
    """One wild reading: ``offset`` [nT] added to the reading of step ``step``."""

    step: int
    offset: float

    def __post_init__(self) -> None:
        _step("Outlier.step", self.step)
        _finite("Outlier.offset", self.offset)


@dataclass(frozen=True)
class Bias:
    """``offset`` [nT] added to the readings of ``steps`` steps from ``start``."""

    start: int
    steps: int
    offset: float

    def __post_init__(self) -> None:
        _step("Bias.start", self.start)
        _step("Bias.steps", self.steps)
        _finite("Bias.offset", self.offset)


@dataclass(frozen=True)
class Drift:
    """A linear drift of ``rate`` [nT/s] added to every reading from step ``start``:
    ``rate * (k - start) * dt`` at step k >= start (0 at ``start``), ``dt`` the run's step [s]
    (the paper's 0.1 s unless given)."""

    start: int
    rate: float
    dt: float = 0.1

    def __post_init__(self) -> None:
        _step("Drift.start", self.start)
        _finite("Drift.rate", self.rate)
        if _finite("Drift.dt", self.dt) <= 0:
            raise ValueError(f"Drift.dt must be > 0 [s]; got {self.dt!r}")


@dataclass(frozen=True)
class Dropout:
    """No reading (NaN) for ``steps`` steps from ``start``."""

    start: int
    steps: int

    def __post_init__(self) -> None:
        _step("Dropout.start", self.start)
        _step("Dropout.steps", self.steps)


@dataclass(frozen=True)
class Kidnap:
    """The true robot jumps by ``(dx, dy)`` [m] at step ``step`` (after its motion)."""

    step: int
    dx: float
    dy: float

    def __post_init__(self) -> None:
        _step("Kidnap.step", self.step)
        _finite("Kidnap.dx", self.dx)
        _finite("Kidnap.dy", self.dy)


Fault = Outlier | Bias | Drift | Dropout | Kidnap
_FAULTS = (Outlier, Bias, Drift, Dropout, Kidnap)


def check_faults(faults) -> tuple:
    """The faults as a tuple; raises TypeError naming an entry that is not a fault."""
    if faults is None:
        return ()
    if isinstance(faults, _FAULTS):
        faults = [faults]
    out = tuple(faults)
    for i, f in enumerate(out):
        if not isinstance(f, _FAULTS):
            raise TypeError(f"faults[{i}] must be an Outlier, Bias, Drift, Dropout or Kidnap; "
                            f"got {f!r}")
    return out


def reading_fault(faults: Sequence, step: int, z: float) -> float:
    """The reading [nT] of step ``step`` after the reading faults (NaN during a dropout)."""
    for f in faults:
        if isinstance(f, Outlier) and f.step == step:
            z = z + f.offset
        elif isinstance(f, Bias) and f.start <= step < f.start + f.steps:
            z = z + f.offset
        elif isinstance(f, Drift) and step >= f.start:
            z = z + f.rate * (step - f.start) * f.dt
        elif isinstance(f, Dropout) and f.start <= step < f.start + f.steps:
            z = float("nan")
    return z


def kidnap_offset(faults: Sequence, step: int) -> tuple[float, float]:
    """Total jump (dx, dy) [m] of the true robot at step ``step``."""
    dx = sum(f.dx for f in faults if isinstance(f, Kidnap) and f.step == step)
    dy = sum(f.dy for f in faults if isinstance(f, Kidnap) and f.step == step)
    return float(dx), float(dy)
