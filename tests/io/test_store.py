"""The Parquet sweep store: run keys, config check, atomic files, failed rows, resume."""

import math

import numpy as np
import pandas as pd
import pytest

import magnav.sim.sweep as sim
from magnav.io.store import SweepStore, canonical_json, normalize_values, run_key, to_toml
from magnav.maps.synthetic import gaussian_peak_map

FIELD = gaussian_peak_map()
TINY = {"n_particles": 40, "n_hypotheses": 6, "horizon": 5, "max_steps": 15, "progress": False}
GRID = {"w_h": [0.0, 5.0], "seed": [0, 1, 2]}
METRICS = ["time_s", "path_length", "max_abs_dev", "mean_log_det", "rmse", "nees_mean"]


def _no_timing(df):
    return df.drop(columns=["cycle_ms_median"])


def test_run_key_depends_on_values_only():
    k = run_key({"w_h": 0.5, "seed": 3})
    assert k == run_key({"seed": 3, "w_h": 0.5})  # order of the keys
    assert k == run_key({"seed": np.int64(3), "w_h": np.float64(0.5)})
    assert run_key({"w_h": 1, "seed": 0}) == run_key({"w_h": 1.0, "seed": 0})
    assert k.startswith("seed3_w_h0.5-") and len(k.rsplit("-", 1)[1]) == 12
    assert len({run_key({"w_h": w, "seed": s}) for w in (0, 0.5, 5) for s in range(20)}) == 60
    assert run_key({"omegas_deg": [5, 15], "seed": 0}) != run_key({"omegas_deg": [5], "seed": 0})
    assert canonical_json({"b": (1.0, 2), "a": range(2)}) == '{"a":[0,1],"b":[1,2]}'
    with pytest.raises(ValueError, match="non-finite"):
        run_key({"w_h": math.nan, "seed": 0})


def test_normalize_values_one_type_per_column():
    assert normalize_values([0, 0.5, 1]) == [0.0, 0.5, 1.0]
    assert all(isinstance(v, float) for v in normalize_values([0, 0.5, 1]))
    assert normalize_values([1, 2]) == [1, 2] and isinstance(normalize_values([1, 2])[0], int)
    assert normalize_values([True, 2.0]) == [True, 2.0]


def test_config_compare_is_canonical(tmp_path):
    st = SweepStore(tmp_path / "s")
    cfg = {"sweep": {"map": "synthetic", "seeds": [0, 1]}, "grid": {"w_h": [0, 0.5]}}
    assert st.open_config(cfg) is True
    assert st.read_config() == {"sweep": {"map": "synthetic", "seeds": [0, 1]},
                                "grid": {"w_h": [0, 0.5]}}
    # other key order, 0.0 for 0: the same configuration
    assert st.open_config({"grid": {"w_h": [0.0, 0.5]},
                           "sweep": {"seeds": [0, 1], "map": "synthetic"}}) is False
    with pytest.raises(ValueError, match=r"sweep\.seeds: stored \[0, 1\], now \[0, 1, 2\]"):
        st.open_config({**cfg, "sweep": {"map": "synthetic", "seeds": [0, 1, 2]}})
    assert "[grid]" in to_toml(cfg) and '"w_h" = [0, 0.5]' in to_toml(cfg)


def test_atomic_files_leftovers_are_ignored_and_cleaned(tmp_path):
    st = SweepStore(tmp_path)
    st.open_config({"grid": {"w_h": [0]}})
    row = {"w_h": 0.0, "seed": 0, "x": 1.5, "status": "ok", "error": ""}
    st.write_run("a-1", row, pd.DataFrame({"step": [1, 2]}))
    # what a SIGKILL during a write leaves: a hidden, half-written temporary file
    (st.runs_dir / ".b-2.parquet.123.tmp").write_bytes(b"PAR1 truncated")
    assert st.stored_keys() == {"a-1"}
    t = pd.read_parquet(st.runs_dir)
    assert len(t) == 1 and t.run_key.tolist() == ["a-1"]
    st.write_run("a-1", {**row, "x": 2.5}, None)  # a rerun replaces, never appends
    assert pd.read_parquet(st.runs_dir).x.tolist() == [2.5]
    assert not st.steps_path("a-1").exists()
    st.open_config({"grid": {"w_h": [0]}})
    assert not list(tmp_path.rglob("*.tmp"))
    with pytest.raises(ValueError, match="status"):
        st.write_run("c", {"status": "done", "error": ""})


def test_store_matches_plain_sweep_and_rerun_adds_nothing(tmp_path):
    plain, psteps = sim.run_sweep(FIELD, GRID, n_jobs=1, keep_steps=True, **TINY)
    runs, steps = sim.run_sweep(FIELD, GRID, n_jobs=2, keep_steps=True, store=tmp_path, **TINY)
    assert runs.columns[-3:].tolist() == ["status", "error", "run_key"]
    pd.testing.assert_frame_equal(_no_timing(runs.iloc[:, :-3]), _no_timing(plain))
    pd.testing.assert_frame_equal(steps, psteps)
    files = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*.parquet")}
    again, _ = sim.run_sweep(FIELD, GRID, n_jobs=1, keep_steps=True, store=tmp_path, **TINY)
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*.parquet")} == files
    pd.testing.assert_frame_equal(again, runs)
    table = pd.read_parquet(tmp_path / "runs")
    assert len(table) == 6 and table.run_key.is_unique
    assert len(pd.read_parquet(tmp_path / "steps")) == len(steps)
    with pytest.raises(ValueError, match="different configuration"):
        sim.run_sweep(FIELD, GRID, n_jobs=1, store=tmp_path, keep_steps=True,
                      **{**TINY, "n_particles": 50})


def test_failed_run_is_stored_and_retried(tmp_path, monkeypatch):
    ref, rsteps = sim.run_sweep(FIELD, GRID, n_jobs=1, store=tmp_path / "ref", keep_steps=True,
                                **TINY)
    real = sim.run_episode

    def flaky(field, **kw):
        if kw["seed"] == 1:
            raise RuntimeError("sensor\nunplugged")
        return real(field, **kw)

    monkeypatch.setattr(sim, "run_episode", flaky)  # n_jobs=1 runs in this process
    runs, steps = sim.run_sweep(FIELD, GRID, n_jobs=1, keep_steps=True, store=tmp_path, **TINY)
    bad = runs[runs.seed == 1]
    assert bad.status.tolist() == ["failed"] * 2
    assert bad.error.tolist() == ["RuntimeError: sensor unplugged"] * 2
    assert bad[METRICS].isna().all().all() and (bad.steps == 0).all()
    assert (runs[runs.seed != 1].status == "ok").all() and (runs.error[runs.seed != 1] == "").all()
    assert set(steps.seed) == {0, 2}
    # ok and failed files read as one table with the types of an ok row
    mixed = pd.read_parquet(tmp_path / "runs")
    assert len(mixed) == 6
    assert mixed.dtypes.to_dict() == ref.dtypes.to_dict()
    assert (ref.status == "ok").all()
    # without --retry-failed the failed rows stay; with it they are run again
    monkeypatch.setattr(sim, "run_episode", real)
    same, _ = sim.run_sweep(FIELD, GRID, n_jobs=1, store=tmp_path, keep_steps=True, **TINY)
    assert (same.status == "failed").sum() == 2
    fixed, fsteps = sim.run_sweep(FIELD, GRID, n_jobs=1, store=tmp_path, keep_steps=True,
                                  retry_failed=True, **TINY)
    pd.testing.assert_frame_equal(_no_timing(fixed), _no_timing(ref))
    pd.testing.assert_frame_equal(fsteps, rsteps)
    assert len(pd.read_parquet(tmp_path / "runs")) == 6


def test_store_arguments_are_checked(tmp_path):
    with pytest.raises(ValueError, match="retry_failed and config need a store"):
        sim.run_sweep(FIELD, GRID, retry_failed=True, **TINY)
    with pytest.raises(ValueError, match="repeated values"):
        sim.run_sweep(FIELD, {"w_h": [0, 0.0], "seed": [0]}, store=tmp_path, **TINY)
