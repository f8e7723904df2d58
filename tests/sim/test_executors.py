"""Executors (magnav.sim.executors): outcomes as tasks complete, errors captured, identical
sweeps on joblib and Dask (a LocalCluster of 2 one-thread workers)."""

import logging
import math

import pandas as pd
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.sim.executors import EXECUTORS, Outcome, resolve_executor, run_tasks
from magnav.sim.sweep import run_sweep

FIELD = gaussian_peak_map()
TINY = {"n_particles": 40, "n_hypotheses": 6, "horizon": 5, "max_steps": 15, "progress": False}
GRID = {"w_h": [0.0, 0.5, 5.0], "seed": [0, 1, 2]}


@pytest.fixture(scope="module")
def scheduler():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize("executor", ["joblib", "scheduler"])
def test_run_tasks_yields_every_outcome_and_captures_errors(executor, scheduler):
    # math.pow / math.sqrt: picklable top-level callables; sqrt(-1) raises in the worker
    tasks = {f"t{i}": (float(i),) for i in range(-1, 6)}
    addr = scheduler if executor == "scheduler" else None
    out = list(run_tasks(math.sqrt, tasks, executor=executor, n_jobs=2, scheduler=addr,
                         key_prefix=f"test-{executor}"))
    assert sorted(o.key for o in out) == sorted(tasks)
    by = {o.key: o for o in out}
    assert not by["t-1"].ok and by["t-1"].error == "ValueError: math domain error"
    for i in range(6):
        assert by[f"t{i}"] == Outcome(f"t{i}", math.sqrt(i))
    shared = list(run_tasks(math.pow, {"a": (3.0,), "b": (0.5,)}, shared=(4.0,),
                            executor=executor, scheduler=addr, key_prefix=f"pow-{executor}"))
    assert {o.key: o.value for o in shared} == {"a": 64.0, "b": 2.0}


def test_resolve_executor_and_arguments():
    assert EXECUTORS == ("joblib", "local-cluster", "scheduler")
    assert resolve_executor(None, None) == "joblib"
    assert resolve_executor(None, "tcp://127.0.0.1:8786") == "scheduler"
    assert resolve_executor("local-cluster", None) == "local-cluster"
    with pytest.raises(ValueError, match="executor must be one of"):
        resolve_executor("spark", None)
    with pytest.raises(ValueError, match="scheduler"):
        resolve_executor("scheduler", None)
    with pytest.raises(ValueError, match="scheduler"):
        resolve_executor("joblib", "tcp://127.0.0.1:8786")
    with pytest.raises(ValueError, match="n_jobs must be an int >= 1; got 0"):
        run_tasks(math.sqrt, {"a": (1.0,)}, n_jobs=0)
    with pytest.raises(ValueError, match="retries must be an int >= 0"):
        run_tasks(math.sqrt, {"a": (1.0,)}, retries=-1)
    assert list(run_tasks(math.sqrt, {})) == []


def test_joblib_in_this_process_with_one_job():
    out = list(run_tasks(math.sqrt, {"a": (4.0,), "b": (-1.0,)}, executor="joblib", n_jobs=1))
    by = {o.key: o for o in out}
    assert by["a"].ok and by["a"].value == 2.0
    assert not by["b"].ok and isinstance(by["b"].exception, ValueError)


def test_joblib_and_dask_give_identical_stored_tables(tmp_path, scheduler):
    local, lsteps = run_sweep(FIELD, GRID, n_jobs=2, keep_steps=True, store=tmp_path / "j",
                              **TINY)
    dask, dsteps = run_sweep(FIELD, GRID, scheduler=scheduler, keep_steps=True,
                             store=tmp_path / "d", **TINY)
    plain, psteps = run_sweep(FIELD, GRID, scheduler=scheduler, keep_steps=True, **TINY)
    drop = ["cycle_ms_median"]  # wall time, differs run to run
    tj = pd.read_parquet(tmp_path / "j" / "runs").drop(columns=drop)
    td = pd.read_parquet(tmp_path / "d" / "runs").drop(columns=drop)
    pd.testing.assert_frame_equal(tj, td)
    pd.testing.assert_frame_equal(local.drop(columns=drop), dask.drop(columns=drop))
    pd.testing.assert_frame_equal(lsteps, dsteps)
    pd.testing.assert_frame_equal(plain.drop(columns=drop), local.iloc[:, :-3].drop(columns=drop))
    pd.testing.assert_frame_equal(psteps, lsteps)
    # rows in the order of the product, whatever the order of completion
    assert list(zip(dask.w_h, dask.seed, strict=True)) == [(w, s) for w in GRID["w_h"]
                                                           for s in GRID["seed"]]
