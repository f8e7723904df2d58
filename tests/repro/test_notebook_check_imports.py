"""The notebooks import every magnav name from where it lives: from ``magnav`` itself when the
package face has it (``magnav.__all__``), otherwise from the module that defines it (a
top-level ``def``, ``class`` or assignment there), never from a module that merely re-imports
it."""

from __future__ import annotations

import ast
import importlib.util
import json
from functools import cache
from pathlib import Path

import pytest

import magnav
from magnav.repro.notebook_check import notebook_paths

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = notebook_paths([ROOT / "notebooks"])


@cache
def defined_names(module: str) -> frozenset[str]:
    """The names ``module`` defines at its top level (``def``, ``class``, assignments), read
    from its source; empty for a package face or a module without source."""
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None or spec.origin.endswith("__init__.py"):
        return frozenset()
    names: set[str] = set()
    for node in ast.parse(Path(spec.origin).read_text(encoding="utf-8")).body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return frozenset(names)


def is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def magnav_imports(nb_path: Path) -> list[tuple[str, str]]:
    """``(module, name)`` of every ``from magnav... import name`` in the notebook's code."""
    nb = json.loads(nb_path.read_text(encoding="utf-8"))
    out = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "magnav":
                out += [(node.module, a.name) for a in node.names]
    return out


def misplaced(imports: list[tuple[str, str]]) -> list[str]:
    """The imports that do not follow the rule, each with where the name should come from."""
    bad = []
    for module, name in imports:
        if is_module(f"{module}.{name}"):
            continue  # a module (``from magnav.viz import explore``)
        if module == "magnav":
            if name not in magnav.__all__:
                bad.append(f"magnav has no public {name!r}")
        elif name in magnav.__all__:
            bad.append(f"{name} from {module}: import it from magnav")
        elif name not in defined_names(module):
            bad.append(f"{name} from {module}: not defined there")
    return bad


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_imports_from_the_defining_module(path):
    bad = misplaced(magnav_imports(path))
    assert not bad, f"{path.name}: " + "; ".join(bad)


def test_the_rule_flags_reimports_and_package_names():
    assert misplaced([("magnav", "run_episode"), ("magnav.io.tables", "write_table"),
                      ("magnav.viz", "explore")]) == []
    bad = misplaced([("magnav.sim.episode", "run_episode"),  # magnav has it
                     ("magnav.lab.experiment", "OwnshipModel"),  # re-imported there
                     ("magnav", "no_such_name")])
    assert len(bad) == 3
    assert "import it from magnav" in bad[0] and "not defined there" in bad[1]
