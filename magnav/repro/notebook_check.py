"""Check that the committed notebooks are clean and thin.

``python -m magnav.repro.notebook_check notebooks`` (``make check-notebooks``, part of
``make test``). A notebook fails the check if it

* has outputs or execution counts in any code cell (strip them with
  ``.venv/bin/nbstripout notebooks/*.ipynb`` before committing),
* has a kernelspec whose name is not ``python3``, or
* does not have, as its first code cell, a cell tagged ``parameters`` (papermill injects the
  runner's parameters after that cell, see :mod:`magnav.repro.notebooks`), or
* has more than :data:`MAX_CODE_LINES` lines of code (:func:`code_lines`: the non-blank lines
  of its code cells that are not comments). A notebook holds its parameters, calls into
  ``magnav`` and plots; logic that needs more belongs in the package, where it is tested.

Each failing notebook is named with its problems; the exit status is 1 if any fails, else 0.
Arguments may be folders (every ``*.ipynb`` in them, recursively, checkpoints excluded) or
notebook files.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

KERNEL_NAME = "python3"
PARAMETERS_TAG = "parameters"
#: Most lines of code a notebook may have (see :func:`code_lines`).
MAX_CODE_LINES = 80


def code_lines(nb: dict[str, Any]) -> int:
    """Lines of code of a notebook (parsed JSON): the lines of its code cells that are neither
    blank nor a comment (``#`` first); a cell's ``source`` may be a string or a list of lines."""
    n = 0
    for c in nb.get("cells", []):
        if c.get("cell_type") != "code":
            continue
        src = c.get("source", "")
        src = "".join(src) if isinstance(src, list) else str(src)
        n += sum(1 for line in src.splitlines()
                 if line.strip() and not line.lstrip().startswith("#"))
    return n


def problems(nb: dict[str, Any]) -> list[str]:
    """Problems of one notebook (parsed JSON); empty if it is clean."""
    out: list[str] = []
    cells = nb.get("cells", [])
    n_out = n_exec = 0
    for c in cells:
        if c.get("cell_type") != "code":
            continue
        if c.get("outputs"):
            n_out += 1
        if c.get("execution_count") is not None:
            n_exec += 1
    if n_out:
        out.append(f"{n_out} code cell(s) have outputs")
    if n_exec:
        out.append(f"{n_exec} code cell(s) have execution counts")
    ks = nb.get("metadata", {}).get("kernelspec", {}) or {}
    if ks.get("name") != KERNEL_NAME:
        out.append(f"kernelspec name is {ks.get('name')!r}, must be {KERNEL_NAME!r}")
    code = [c for c in cells if c.get("cell_type") == "code"]
    if not code:
        out.append("no code cell (the first code cell must be tagged 'parameters')")
    elif PARAMETERS_TAG not in (code[0].get("metadata", {}).get("tags") or []):
        out.append("first code cell is not tagged 'parameters'")
    n_code = code_lines(nb)
    if n_code > MAX_CODE_LINES:
        out.append(f"{n_code} lines of code, more than {MAX_CODE_LINES} (move the logic into "
                   "magnav; a notebook holds parameters, calls and plots)")
    return out


def strip_outputs(nb: dict[str, Any]) -> dict[str, Any]:
    """Remove every code cell's outputs and execution count (in place; returns ``nb``)."""
    for c in nb.get("cells", []):
        if c.get("cell_type") == "code":
            c["outputs"] = []
            c["execution_count"] = None
    return nb


def pre_save_hook(model: dict[str, Any], **kwargs: Any) -> None:
    """Jupyter server ``pre_save_hook``: a notebook is saved without outputs.

    ``make lab`` installs it (``etc/jupyter_server_config.py``), so running a notebook in
    JupyterLab and saving it (or the autosave) leaves the committed file clean: the outputs
    stay in the browser session, the file on disk passes this check.
    """
    if model.get("type") == "notebook" and isinstance(model.get("content"), dict):
        strip_outputs(model["content"])


def notebook_paths(args: Iterable[str | Path]) -> list[Path]:
    """The notebooks named by ``args`` (files, or folders searched recursively)."""
    paths: list[Path] = []
    for a in args:
        p = Path(a)
        if p.is_dir():
            paths += sorted(q for q in p.rglob("*.ipynb") if ".ipynb_checkpoints" not in q.parts)
        else:
            paths.append(p)
    return paths


def check(args: Iterable[str | Path]) -> dict[Path, list[str]]:
    """``{notebook: [problems]}`` for the failing notebooks among ``args``."""
    bad: dict[Path, list[str]] = {}
    for p in notebook_paths(args):
        try:
            nb = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            bad[p] = [f"cannot be read as a notebook: {exc}"]
            continue
        probs = problems(nb)
        if probs:
            bad[p] = probs
    return bad


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv) or ["notebooks"]
    missing = [a for a in args if not Path(a).exists()]
    if missing:
        print(f"check_notebooks: no such file or folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    paths = notebook_paths(args)
    bad = check(args)
    for p, probs in bad.items():
        print(f"{p}: " + "; ".join(probs), file=sys.stderr)
    if bad:
        print(f"check_notebooks: {len(bad)} of {len(paths)} notebook(s) not clean "
              "(strip outputs with: .venv/bin/nbstripout notebooks/*.ipynb)", file=sys.stderr)
        return 1
    print(f"check_notebooks: {len(paths)} notebook(s) clean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
