"""The notebook runner's kernels talk over encrypted sockets: no "Kernel is running over TCP
without encryption" warning from ipykernel in the log of ``make figures``."""

import os
import subprocess
import sys

import nbformat
import pytest
import zmq

from magnav.repro import notebooks as runner
from tests.helpers import clean_notebook


def test_kernel_config_asks_for_curve_encryption():
    cfg = runner.kernel_config()
    expected = "auto" if zmq.has("curve") else "disabled"
    assert cfg.KernelManager.transport_encryption == expected


@pytest.mark.notebooks
@pytest.mark.skipif(not zmq.has("curve"), reason="pyzmq without CurveZMQ")
def test_a_run_prints_no_unencrypted_tcp_warning(tmp_path):
    nb = clean_notebook(["results_dir = '.'"], ["print('ran')"])
    nbformat.write(nb, tmp_path / "fig99_enc.ipynb")
    code = ("import sys; from magnav.repro import notebooks as r; "
            "r.run_notebook({'name': 'fig99_enc'}, sys.argv[1], notebooks_dir=sys.argv[2])")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "res"), str(tmp_path)],
                       capture_output=True, text=True, env=dict(os.environ), timeout=240)
    assert p.returncode == 0, p.stderr
    assert "ok in" in p.stdout
    assert "without encryption" not in p.stderr + p.stdout
    out = nbformat.read(tmp_path / "res" / "notebooks" / "fig99_enc.ipynb", as_version=4)
    assert out.cells[-1].outputs[0]["text"] == "ran\n"
