"""The package layout, checked from the folders themselves.

The subpackages of ``magnav/`` are the layers (:data:`LAYERS`, lowest first); a module may
import only modules of its own layer or of a lower one. The import graph is read from the
source, every ``import`` statement included (also those inside functions), so a hidden
function-level cycle or an upward import fails here too. Further rules: the compiled kernels
(``magnav/_numba``) are imported only by the backend seam; no private name crosses a
subpackage; no module is longer than 400 lines; every public name is defined in one module and
listed in the ``__all__`` of that module only; ``import magnav`` imports neither numba nor
matplotlib nor Dask.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "magnav"

#: The layers, lowest first: subpackage folders, or the top-level modules (file stems).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("params", "validate"),  # constants with their provenance; input checks
    ("_numba",),  # compiled kernels (private: only the backend seam imports them)
    ("maps",),
    ("calibration",),
    ("io",),
    ("estimation",),
    ("planning",),
    ("sim",),
    ("lab",),
    ("analysis",),
    ("viz",),
    ("repro",),
    ("cli", "__main__", "__init__", "_compat"),
)
#: The only module outside ``_numba`` that imports it.
BACKEND_SEAM = "magnav.estimation.backend"
#: Layers that hold the maths: no plotting, I/O or execution libraries.
MATHS_LAYERS = ("maps", "calibration", "estimation", "planning", "_numba")
FORBIDDEN_FOR_MATHS = {"matplotlib", "pooch", "papermill", "joblib", "tqdm", "dask",
                       "distributed", "pyarrow", "ipywidgets"}
MAX_LINES = 400
#: Public names that several modules may define (a module's command-line entry point).
SHARED_NAMES = {"main"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 2:
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _unit(module: str) -> str:
    """The layer unit of a module: its subpackage, or the top-level module's stem."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _rank(unit: str) -> int:
    for i, layer in enumerate(LAYERS):
        if unit in layer:
            return i
    raise AssertionError(f"magnav.{unit} is in no layer: add it to LAYERS in tests/test_layout.py")


def _resolve(module: str, node: ast.ImportFrom) -> str:
    """Absolute module of a ``from ... import`` (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    is_pkg = _modules()[module].name == "__init__.py"
    base = base if is_pkg else base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str) -> list[tuple[str, str | None]]:
    """``(imported module, imported name or None)`` of every import in ``module``.

    ``from magnav.a import b`` where ``b`` is a module gives ``("magnav.a.b", None)``."""
    mods = _modules()
    tree = ast.parse(mods[module].read_text())
    out: list[tuple[str, str | None]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, None) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            src = _resolve(module, node)
            for a in node.names:
                sub = f"{src}.{a.name}"
                out.append((sub, None) if sub in mods else (src, a.name))
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph = {}
    for m in mods:
        targets = set()
        for target, _ in _imports(m):
            while target and target not in mods:  # magnav.a.b.c -> magnav.a.b
                target = target.rpartition(".")[0]
            if target.startswith("magnav") and target != m and target != "magnav":
                targets.add(target)
        graph[m] = targets
    return graph


MODULES = sorted(_modules())


def test_every_module_has_a_layer():
    for m in MODULES:
        _rank(_unit(m))


@pytest.mark.parametrize("module", MODULES)
def test_imports_run_down_the_layers(module):
    mine = _rank(_unit(module))
    up = sorted(t for t in _graph()[module] if _rank(_unit(t)) > mine)
    assert not up, f"{module} (layer {mine}) imports from higher layers: {up}"


@pytest.mark.parametrize("module", MODULES)
def test_only_the_backend_seam_imports_the_compiled_kernels(module):
    if _unit(module) == "_numba" or module == BACKEND_SEAM:
        return
    bad = sorted(t for t in _graph()[module] if _unit(t) == "_numba")
    assert not bad, f"{module} imports {bad}: go through {BACKEND_SEAM}"


@pytest.mark.parametrize("module", MODULES)
def test_no_private_name_crosses_a_subpackage(module):
    mods = _modules()
    tree = ast.parse(mods[module].read_text())
    imported_mods = {}
    bad = []
    for target, name in _imports(module):
        if not target.startswith("magnav") or _unit(target) == _unit(module):
            continue
        if name is not None and name.startswith("_") and not name.startswith("__"):
            bad.append(f"{target}.{name}")
        if name is None:
            imported_mods[target.rpartition(".")[2]] = target
    for node in ast.walk(tree):  # module._private across subpackages
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in imported_mods and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            bad.append(f"{imported_mods[node.value.id]}.{node.attr}")
    assert not bad, f"{module} uses private names of other subpackages: {sorted(set(bad))}"


@pytest.mark.parametrize("module", sorted(set(MODULES) & {
    m for m in MODULES if _unit(m) in MATHS_LAYERS}))
def test_maths_layers_import_no_plotting_io_or_executors(module):
    bad = {t.split(".")[0] for t, _ in _imports(module)} & FORBIDDEN_FOR_MATHS
    assert not bad, f"{module} imports {sorted(bad)}"


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_the_graph_sees_function_level_and_relative_imports(tmp_path, monkeypatch):
    pkg = tmp_path / "magnav"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("import numpy\n\ndef f():\n    from .b import g\n")
    (pkg / "sub" / "b.py").write_text("def g():\n    pass\n")
    monkeypatch.setattr(sys.modules[__name__], "PKG", pkg)
    assert _graph()["magnav.sub.a"] == {"magnav.sub.b"}


@pytest.mark.parametrize("module", MODULES)
def test_modules_stay_small(module):
    n = len(_modules()[module].read_text().splitlines())
    assert n <= MAX_LINES, f"{module} has {n} lines: split it along its concerns"


def _public_definitions(path: Path) -> set[str]:
    out = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            out.add(node.name)
        elif isinstance(node, ast.Assign):
            out.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.add(node.target.id)
    return {n for n in out if not n.startswith("_")}


def _all(path: Path) -> list[str]:
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Assign | ast.AugAssign):
            target = node.targets[0] if isinstance(node, ast.Assign) else node.target
            if isinstance(target, ast.Name) and target.id == "__all__":
                names.extend(ast.literal_eval(node.value))
    return names


def test_each_public_name_is_defined_once():
    where: dict[str, list[str]] = {}
    for m, p in _modules().items():
        if p.name == "__init__.py":
            continue
        for n in _public_definitions(p) - SHARED_NAMES:
            where.setdefault(n, []).append(m)
    twice = {n: ms for n, ms in where.items() if len(ms) > 1}
    assert not twice, f"public names defined in several modules: {twice}"


def test_each_name_is_exported_from_the_module_that_defines_it():
    exported: dict[str, list[str]] = {}
    for m, p in _modules().items():
        if p.name == "__init__.py":
            assert not _all(p) or m == "magnav", f"{m}: a package face lists no __all__"
            continue
        names = _all(p)
        assert len(names) == len(set(names)), f"{m}: a name twice in __all__"
        missing = set(names) - _public_definitions(p)
        assert not missing, f"{m} exports names it does not define: {sorted(missing)}"
        for n in names:
            exported.setdefault(n, []).append(m)
    twice = {n: ms for n, ms in exported.items() if len(ms) > 1}
    assert not twice, f"names in the __all__ of several modules: {twice}"


def test_import_magnav_is_light():
    code = ("import sys, magnav; heavy = {'numba', 'matplotlib', 'dask', 'distributed'}; "
            "print(sorted(heavy & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", f"import magnav imports {out}"
