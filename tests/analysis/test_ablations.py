"""Ablations of the paper's choices (magnav.analysis.ablations): each variant's keywords reach
its sweep, the same seeds for every variant, one summary row each."""

import pytest

from magnav.analysis import ablations
from magnav.analysis.ablations import ABLATION_METRICS, ABLATIONS, ablation_table
from magnav.analysis.claims import metrics_table
from magnav.maps.synthetic import gaussian_peak_map

TINY = {"n_particles": 30, "n_hypotheses": 5, "horizon": 3, "max_steps": 8}


def test_variants_change_one_choice_each():
    assert list(ABLATIONS)[0].startswith("baseline") and ABLATIONS[list(ABLATIONS)[0]] == {}
    assert {k for kw in ABLATIONS.values() for k in kw} == {"eer_weighting", "distance_unit",
                                                            "eer_update"}
    assert all(len(kw) <= 1 for kw in ABLATIONS.values())


def test_table_rows_are_the_variants_sweeps(monkeypatch):
    field = gaussian_peak_map(resolution=0.1)
    seen = {}
    real = ablations.run_sweep

    def recording(fld, grid, **kw):
        runs, steps = real(fld, grid, **kw)
        seen[kw["name"]] = (dict(grid), kw, runs)
        return runs, steps

    monkeypatch.setattr(ablations, "run_sweep", recording)
    table = ablation_table(field, w_h=5.0, seeds=2, dev_col="max_dev_right", n_jobs=1, **TINY)
    assert table.variant.tolist() == list(ABLATIONS) and (table.n_runs == 2).all()
    assert (table.w_h == 5.0).all()
    assert set(ABLATION_METRICS) <= set(table.columns)
    for (name, kw), (_, row) in zip(ABLATIONS.items(), table.iterrows(), strict=True):
        grid, sweep_kw, runs = seen[name[:24]]
        assert grid["w_h"] == [5.0] and list(grid["seed"]) == [0, 1]  # the same seeds
        for k, v in {**TINY, **kw}.items():
            assert sweep_kw[k] == v
            if k in kw:
                assert row[k] == v
        assert row.dev_toward_peak_mean == pytest.approx(runs.max_dev_right.mean())
        assert row.dev_toward_peak_max == pytest.approx(runs.max_dev_right.max())
        m = metrics_table(runs, "w_h").iloc[0]
        for k in ABLATION_METRICS:
            assert row[k] == pytest.approx(m[k], nan_ok=True)
