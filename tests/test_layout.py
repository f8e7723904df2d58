"""The package layout: no import cycle, maths modules free of I/O, plotting and experiments.

The import graph is read from the source (every ``import`` statement, including those inside
functions), so a hidden function-level cycle fails here too. Every module must be placed in a
layer below; a new module is added to the layer it belongs to.
"""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "magnav"

#: Pure maths: may import only other maths modules (and numpy, scipy, pandas, filterpy).
MATHS = {"angles", "params", "maps", "models", "entropy", "kernels", "resampling", "filter",
         "planner", "information", "heading", "metrics", "compiled", "compiled_eer",
         "numba_base", "compiled_cells", "plan_common", "robust",
         "planners", "roadmap", "receding", "faults", "anomaly_maps", "validate",
         "tolles_lawson", "tl_design", "outliers", "gridding", "jit", "bilinear",
         "compiled_filter", "compiled_slab", "compiled_plan",
         "compiled_gauss"}
#: Reading and writing files (external data, logs, stores, the notebook runner).
IO = {"datasets", "logs", "notebooks", "notebook_check", "store"}
#: Figures.
PLOTTING = {"plotting", "figures"}
#: Experiments and what they print: closed loop, simulation, lab, statistics, sweeps.
EXPERIMENTS = {"loop", "simulate", "emulator", "lab", "analysis", "report",
               "ablations", "parallel", "cli", "__main__", "benchmark", "explore", "reliability",
               "__init__"}
#: Third-party modules a maths module must not import.
FORBIDDEN_FOR_MATHS = {"matplotlib", "pooch", "papermill", "joblib", "tqdm", "dask",
                       "distributed", "pyarrow", "ipywidgets"}


def _modules() -> list[str]:
    return sorted(p.stem for p in PKG.glob("*.py"))


def _imports(name: str) -> set[str]:
    """Top-level names of everything ``magnav/<name>.py`` imports (``magnav.x`` -> ``x``)."""
    tree = ast.parse((PKG / f"{name}.py").read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                out.add(parts[1] if parts[0] == "magnav" and len(parts) > 1 else parts[0])
        elif isinstance(node, ast.ImportFrom) and node.module:
            parts = node.module.split(".")
            if parts[0] == "magnav":
                if len(parts) > 1:
                    out.add(parts[1])
                else:  # from magnav import x
                    out.update(a.name for a in node.names)
            else:
                out.add(parts[0])
    return out


def _graph() -> dict[str, set[str]]:
    mods = set(_modules())
    return {m: _imports(m) & mods - {m} for m in mods}


def test_every_module_has_a_layer():
    layers = MATHS | IO | PLOTTING | EXPERIMENTS
    missing = [m for m in _modules() if m not in layers]
    assert not missing, f"place {missing} in a layer of tests/test_layout.py"


@pytest.mark.parametrize("name", sorted(set(_modules()) & MATHS))
def test_maths_modules_import_only_maths(name):
    imports = _imports(name)
    bad = (imports & (set(_modules()) - MATHS)) | (imports & FORBIDDEN_FOR_MATHS)
    assert not bad, f"maths module magnav.{name} imports {sorted(bad)}"


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycle = stack[stack.index(n):] + [n]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_the_check_sees_function_level_imports(tmp_path, monkeypatch):
    """The graph must include imports inside functions (the kind that hid the old cycle)."""
    (tmp_path / "a.py").write_text("import numpy\n\ndef f():\n    from magnav.b import g\n")
    monkeypatch.setattr(__import__(__name__), "PKG", tmp_path)
    assert "b" in _imports("a") and "numpy" in _imports("a")


@pytest.mark.parametrize("name", _modules())
def test_modules_stay_small(name):
    n = len((PKG / f"{name}.py").read_text().splitlines())
    assert n <= 500, f"magnav/{name}.py has {n} lines: split it along its concerns"
