"""The committed-notebook check: no outputs, python3 kernel, a parameters cell."""

import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from magnav.repro import notebook_check as checker
from tests.helpers import clean_notebook

ROOT = Path(__file__).resolve().parents[2]


def test_check_notebooks_passes_on_repo():
    r = subprocess.run([sys.executable, "-m", "magnav.repro.notebook_check",
                        str(ROOT / "notebooks")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_check_notebooks_flags_dirty(tmp_path):
    good = clean_notebook(["a = 1"], ["print(a)"])
    nbformat.write(good, tmp_path / "good.ipynb")
    out = clean_notebook(["a = 1"], ["print(a)"])
    out.cells[2].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1\n")]
    out.cells[2].execution_count = 1
    nbformat.write(out, tmp_path / "with_outputs.ipynb")
    kern = clean_notebook(["a = 1"], ["print(a)"])
    kern.metadata["kernelspec"]["name"] = "magnav-venv"
    nbformat.write(kern, tmp_path / "bad_kernel.ipynb")
    notag = clean_notebook(["a = 1"], ["print(a)"])
    notag.cells[1].metadata = {}
    nbformat.write(notag, tmp_path / "no_parameters.ipynb")

    r = subprocess.run([sys.executable, "-m", "magnav.repro.notebook_check", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 1
    for bad in ("with_outputs.ipynb", "bad_kernel.ipynb", "no_parameters.ipynb"):
        assert bad in r.stderr
    assert "good.ipynb" not in r.stderr
    assert "outputs" in r.stderr and "execution counts" in r.stderr
    assert checker.check([tmp_path / "good.ipynb"]) == {}


@pytest.mark.filterwarnings("ignore:Overriding existing pre_save_hook:UserWarning")
def test_lab_saves_notebooks_without_outputs(tmp_path):
    """make lab's pre-save hook: a notebook saved from the lab (with outputs) is clean on disk."""
    from jupyter_server.services.contents.filemanager import FileContentsManager

    cm = FileContentsManager(root_dir=str(tmp_path), pre_save_hook=checker.pre_save_hook)
    nb = clean_notebook(["a = 1"], ["print(a)"])
    nb.cells[2].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1\n")]
    nb.cells[2].execution_count = 3
    assert checker.problems(nb)  # it has outputs before saving
    cm.save({"type": "notebook", "format": "json", "content": nb}, "ran.ipynb")
    on_disk = nbformat.read(tmp_path / "ran.ipynb", as_version=4)
    assert checker.problems(on_disk) == []
    cfg = (ROOT / "etc" / "jupyter_server_config.py").read_text()
    assert "pre_save_hook" in cfg and "--config=" in (ROOT / "Makefile").read_text()
