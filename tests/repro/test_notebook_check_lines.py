"""magnav.repro.notebook_check: notebooks stay thin (at most MAX_CODE_LINES lines of code)."""

import json
import subprocess
import sys
from pathlib import Path

import nbformat

from magnav.repro import notebook_check as checker
from tests.helpers import clean_notebook

ROOT = Path(__file__).resolve().parents[2]


def test_code_lines_count_code_not_blanks_comments_or_markdown():
    nb = clean_notebook(["a = 1  # a parameter", "", "# a comment"],
                        ["import numpy as np", "    # indented comment", "x = np.arange(3)",
                         "   ", "print(x)"])
    nb.cells.append(nbformat.v4.new_markdown_cell("a\nb\nc"))
    nb.cells.append(nbformat.v4.new_raw_cell("d = 4"))
    assert checker.code_lines(nb) == 4
    as_json = json.loads(nbformat.writes(nb))  # source as a list of lines on disk
    assert checker.code_lines(as_json) == 4


def test_a_long_notebook_fails_the_check(tmp_path):
    n = checker.MAX_CODE_LINES
    ok = clean_notebook(["a = 1"], [f"b{i} = {i}" for i in range(n - 1)])
    long = clean_notebook(["a = 1"], [f"b{i} = {i}" for i in range(n)])
    assert checker.problems(ok) == []
    probs = checker.problems(long)
    assert len(probs) == 1 and f"{n + 1} lines of code, more than {n}" in probs[0]
    nbformat.write(long, tmp_path / "long.ipynb")
    r = subprocess.run([sys.executable, "-m", "magnav.repro.notebook_check", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "long.ipynb" in r.stderr and "lines of code" in r.stderr


def test_committed_notebooks_are_thin():
    for p in checker.notebook_paths([ROOT / "notebooks"]):
        n = checker.code_lines(json.loads(p.read_text(encoding="utf-8")))
        assert n <= checker.MAX_CODE_LINES, f"{p.name}: {n} lines of code"
