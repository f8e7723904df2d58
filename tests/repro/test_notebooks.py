"""Every registered notebook runs with its small parameters and writes its figures/tables.

The runner is :mod:`magnav.repro.notebooks` with the registry ``notebooks/registry.toml``; the
notebook kernel inherits ``MAGNAV_DATA_DIR`` and the thread pins from ``conftest.py``.
"""

import json
from pathlib import Path

import nbformat
import pytest

from magnav.repro import notebooks as runner
from magnav.viz.figures import FIGURE_NAME_PATTERNS
from tests.helpers import clean_notebook

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.notebooks
@pytest.mark.parametrize("name", runner.registry_names())
def test_notebook_runs_small(name, tmp_path):
    entry = runner.get_entry(name)
    timings, failures = runner.run_all([name], tmp_path, small=True, log=lambda s: None)
    assert not failures, failures[name]
    expected = runner.expected_files(entry, tmp_path)
    assert expected, f"registry entry {name} lists no output files"
    for p in expected:
        assert p.is_file() and p.stat().st_size > 0, f"{name} did not write {p}"
    assert {p.suffix for p in expected if p.parent.name == "figures"} <= {".pdf", ".png"}
    assert (tmp_path / "notebooks" / f"{name}.ipynb").is_file()
    saved = json.loads((tmp_path / runner.timings_file([name])).read_text())
    assert set(saved) - {"parameters", "failed"} == {name, "total"} and saved[name] > 0
    assert saved["parameters"] == "small"


# ---------------------------------------------------------------------------- timings files
@pytest.fixture
def fake_runs(monkeypatch):
    """run_notebook replaced by a stub (no notebook is executed); names in the returned set
    fail."""
    failing: set[str] = set()

    def fake(entry, results_dir, **kw):
        if entry["name"] in failing:
            raise runner.NotebookError(f"{entry['name']} failed (fake)")
        return 1.5

    monkeypatch.setattr(runner, "run_notebook", fake)
    return failing


def test_full_run_writes_full_timings_partial_run_does_not_touch_them(tmp_path, fake_runs):
    names = runner.registry_names()
    runner.run_all(list(reversed(names)), tmp_path, log=lambda s: None)  # order irrelevant
    full = tmp_path / runner.TIMINGS_FULL
    saved = json.loads(full.read_text())
    assert set(saved) == {*names, "total", "parameters"} and saved["parameters"] == "full"
    assert all(saved[n] == 1.5 for n in names)
    assert not (tmp_path / runner.TIMINGS_PARTIAL).exists()
    got, note = runner.read_full_timings(tmp_path)
    assert note is None and got["notebooks_s"] == {n: 1.5 for n in names}
    assert got["total_s"] == saved["total"]

    before = full.read_text()
    runner.run_all(names[:1], tmp_path, log=lambda s: None)
    assert full.read_text() == before  # the partial run left the full record alone
    part = json.loads((tmp_path / runner.TIMINGS_PARTIAL).read_text())
    assert set(part) == {names[0], "total", "parameters", "failed"} and part["failed"] == []

    fake_runs.add(names[-1])  # a "full" run with a failure is not a full record either
    _, failures = runner.run_all(names, tmp_path, log=lambda s: None)
    assert set(failures) == {names[-1]} and full.read_text() == before
    assert json.loads((tmp_path / runner.TIMINGS_PARTIAL).read_text())["failed"] == [names[-1]]


def test_read_full_timings_notes(tmp_path, fake_runs):
    names = runner.registry_names()
    got, note = runner.read_full_timings(tmp_path)
    assert got is None and "not found" in note and "make figures" in note
    if len(names) > 1:
        runner.run_all(names[:1], tmp_path, log=lambda s: None)
        got, note = runner.read_full_timings(tmp_path)
        assert got is None and runner.TIMINGS_PARTIAL in note
    runner.run_all(names, tmp_path, small=True, log=lambda s: None)
    got, note = runner.read_full_timings(tmp_path)
    assert got is None and "'small'" in note
    (tmp_path / runner.TIMINGS_FULL).write_text(json.dumps({"old_nb": 1.0, "total": 1.0}))
    got, note = runner.read_full_timings(tmp_path)
    assert got is None and "old_nb" in note and names[0] in note


def test_cli_only_reports_partial_file(tmp_path, fake_runs, capsys):
    name = runner.registry_names()[0]
    assert runner.main(["--only", name, "--results-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    expected = runner.TIMINGS_FULL if runner.is_full_selection([name]) else runner.TIMINGS_PARTIAL
    assert expected in out and (tmp_path / expected).is_file()
    assert runner.main(["--all", "--results-dir", str(tmp_path)]) == 0
    assert runner.TIMINGS_FULL in capsys.readouterr().out
    assert runner.is_full_selection(runner.registry_names())
    assert not runner.is_full_selection(runner.registry_names() * 2)


def test_registry_is_consistent():
    names = runner.registry_names()
    assert len(names) == len(set(names))
    for e in runner.REGISTRY:
        assert (ROOT / "notebooks" / f"{e['name']}.ipynb").is_file(), e["name"]
        own = runner.notebook_parameters(e["name"])
        assert "results_dir" in own, e["name"]
        unknown = set(e["small"]) - set(own)
        assert not unknown, f"{e['name']}: small overrides {sorted(unknown)} are not parameters"
        for stem in e["figures"]:
            assert any(p.match(stem) for p in FIGURE_NAME_PATTERNS), stem


def test_notebook_parameters_reads_the_cell_and_registry_errors(tmp_path):
    nb = clean_notebook(["results_dir = '.'", "seeds = 50  # paper", "w = [0.0, 5.0]"],
                         ["x = 1"])
    nbformat.write(nb, tmp_path / "fig99_p.ipynb")
    assert runner.notebook_parameters("fig99_p", tmp_path) == {"results_dir": ".", "seeds": 50,
                                                               "w": [0.0, 5.0]}
    bad = tmp_path / "registry.toml"
    bad.write_text('[[notebook]]\nname = "a"\n[[notebook]]\nname = "a"\n')
    with pytest.raises(ValueError, match="twice"):
        runner.load_registry(bad)
    bad.write_text('[[notebook]]\nname = "a"\nfull = {}\n')
    with pytest.raises(ValueError, match="unknown"):
        runner.load_registry(bad)


def test_every_notebook_is_registered():
    present = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
    missing = [n for n in present if n not in runner.registry_names()]
    assert not missing, (f"notebooks/{missing} not in notebooks/registry.toml "
                         "(make figures and the tests would skip them)")


def test_missing_notebook_fails_clearly(tmp_path):
    entry = {"name": "fig99_not_there", "small": {}, "figures": ["fig99_x"],
             "tables": []}
    with pytest.raises(runner.NotebookError, match="fig99_not_there.*does not exist"):
        runner.run_notebook(entry, tmp_path, notebooks_dir=tmp_path, log=lambda s: None)


def test_missing_output_is_named(tmp_path):
    nb = clean_notebook(["results_dir = '.'"], ["x = 1"])
    nbformat.write(nb, tmp_path / "fig99_noop.ipynb")
    entry = {"name": "fig99_noop", "small": {}, "figures": ["fig99_noop"],
             "tables": ["fig99_noop.csv"]}
    with pytest.raises(runner.NotebookError) as err:
        runner.run_notebook(entry, tmp_path / "res", notebooks_dir=tmp_path, log=lambda s: None)
    msg = str(err.value)
    assert "fig99_noop.pdf" in msg and "fig99_noop.png" in msg and "fig99_noop.csv" in msg


def test_parameters_small_override_and_results_dir(tmp_path):
    entry = {"name": "n", "small": {"b": 3}}
    assert runner.parameters(entry, tmp_path) == {"results_dir": str(tmp_path.resolve())}
    assert runner.parameters(entry, tmp_path, small=True) == {
        "b": 3, "results_dir": str(tmp_path.resolve())}


def test_cli_rejects_small_without_results_dir():
    with pytest.raises(SystemExit) as e:
        runner.main(["--all", "--small"])
    assert e.value.code == 2


