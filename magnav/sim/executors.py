"""Executors of a sweep: joblib processes, a Dask LocalCluster, or a Dask scheduler.

:func:`run_tasks` calls ``fn(*shared, *args)`` for every ``key -> args`` of a task mapping and
yields an :class:`Outcome` per task **as the tasks complete** (in no fixed order: the caller
sorts). ``fn`` must be a picklable top-level function, and its result must depend on its
arguments only (the run seeds its random streams from its own parameters), so that every
executor gives the same numbers.

Executors
---------
``"joblib"``
    ``n_jobs`` loky worker processes on this machine (``n_jobs=1``: in this process).
``"local-cluster"``
    A :class:`dask.distributed.LocalCluster` of ``n_jobs`` worker processes with one thread
    each, no dashboard and quiet logs, closed when the iteration ends.
``"scheduler"``
    An existing Dask scheduler at ``scheduler`` (e.g. ``"tcp://10.0.0.5:8786"``); start its
    workers with ``dask worker ADDRESS --nthreads 1``.

On Dask the ``shared`` arguments (e.g. the map) are scattered to every worker once, each task
is submitted under its own key (``pure``) with ``retries``, and a task whose worker is lost is
re-run by the scheduler. An exception raised by ``fn`` is caught in the worker and returned as
the outcome's ``error`` (``"TypeName: message"``), so one failing run neither stops the sweep
nor is retried in vain.

This module does not import :mod:`magnav.sim.episode`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Outcome", "run_tasks", "EXECUTORS", "resolve_executor"]

#: Where the tasks of a sweep run (module docstring).
EXECUTORS = ("joblib", "local-cluster", "scheduler")


@dataclass(frozen=True)
class Outcome:
    """Result of one task: ``value`` when it succeeded, else ``error`` (a one-line message)
    and, when the task itself raised, the ``exception``."""

    key: str
    value: Any = None
    error: str | None = None
    exception: BaseException | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _call(fn: Callable, key: str, shared: tuple, args: tuple) -> Outcome:
    """Run one task in a worker, turning an exception into an error outcome."""
    try:
        return Outcome(key, fn(*shared, *args))
    except Exception as exc:  # noqa: BLE001 - stored as the run's error, never swallowed
        msg = " ".join(str(exc).split())
        return Outcome(key, error=f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__,
                       exception=exc)


def resolve_executor(executor: str | None, scheduler: str | None) -> str:
    """The executor's name: ``executor``, or ``"scheduler"`` when only ``scheduler`` is given,
    else ``"joblib"``.

    Raises
    ------
    ValueError
        An unknown executor, a scheduler address without the ``"scheduler"`` executor, or the
        ``"scheduler"`` executor without an address.
    """
    name = executor if executor is not None else ("scheduler" if scheduler else "joblib")
    if name not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}; got {executor!r}")
    if (name == "scheduler") != bool(scheduler):
        raise ValueError("scheduler (an address) is needed with, and only with, executor="
                         f"'scheduler'; got executor={executor!r}, scheduler={scheduler!r}")
    return name


def run_tasks(fn: Callable, tasks: Mapping[str, tuple], *, shared: tuple = (),
              executor: str | None = None, n_jobs: int = 2, scheduler: str | None = None,
              retries: int = 2, key_prefix: str = "magnav") -> Iterator[Outcome]:
    """Yield ``Outcome(key, fn(*shared, *args))`` for every ``key -> args`` as tasks complete.

    Parameters
    ----------
    fn : callable
        Picklable top-level function.
    tasks : mapping
        Task key -> tuple of positional arguments after ``shared``.
    shared : tuple
        Leading arguments common to every task (sent once per worker on Dask).
    executor : {"joblib", "local-cluster", "scheduler"}, optional
        See the module docstring; default from :func:`resolve_executor`.
    n_jobs : int
        Worker processes of ``"joblib"`` and ``"local-cluster"`` (>= 1).
    scheduler : str, optional
        Address of the Dask scheduler (``"scheduler"`` executor).
    retries : int
        Dask retries of a task whose worker was lost (>= 0).
    key_prefix : str
        Prefix of the Dask task keys (``"<key_prefix>-<key>"``); give one that identifies
        the whole configuration, so that two sweeps on one scheduler never share a result.
    """
    name = resolve_executor(executor, scheduler)
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1:
        raise ValueError(f"n_jobs must be an int >= 1; got {n_jobs!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be an int >= 0; got {retries!r}")
    if not tasks:
        return iter(())
    if name == "joblib":
        return _run_joblib(fn, tasks, shared, n_jobs)
    return _run_dask(fn, tasks, shared, name, n_jobs, scheduler, retries, key_prefix)


def _run_joblib(fn, tasks, shared, n_jobs) -> Iterator[Outcome]:
    from joblib import Parallel, delayed

    jobs = (delayed(_call)(fn, key, shared, args) for key, args in tasks.items())
    yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(jobs)


def _run_dask(fn, tasks, shared, name, n_jobs, scheduler, retries, key_prefix
              ) -> Iterator[Outcome]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if name == "local-cluster":
        cluster = LocalCluster(n_workers=n_jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        shared_f = tuple(client.scatter(s, broadcast=True) for s in shared)
        futures = {client.submit(_call, fn, key, shared_f, args, key=f"{key_prefix}-{key}",
                                 pure=True, retries=retries): key
                   for key, args in tasks.items()}
        for fut in as_completed(futures):
            key = futures[fut]
            if fut.status == "finished":
                yield fut.result()
            else:  # the task itself errs only when its workers kept dying (KilledWorker)
                exc = fut.exception()
                yield Outcome(key, error=f"{type(exc).__name__}: {exc}")
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

