"""Helpers shared by several test files (MagNav.jl reference data, a fake episode, notebooks)."""

from functools import cache

import nbformat
import numpy as np
import pandas as pd
import scipy.io

from magnav.io.datasets import fetch


@cache
def magnavjl_mat(name: str, key: str):
    """A struct of one of MagNav.jl's MATLAB test files (through the data registry)."""
    return scipy.io.loadmat(fetch(name), squeeze_me=True, struct_as_record=False)[key]


def magnavjl_tl():
    """MagNav.jl's Tolles-Lawson test data (``TL_data``)."""
    return magnavjl_mat("magnavjl/test_data_TL.mat", "TL_data")


def magnavjl_tl_params() -> dict:
    """MagNav.jl's TL parameters: band [Hz], trim, ridge lambda, Bt_scale [nT]."""
    p = magnavjl_mat("magnavjl/test_data_params.mat", "params").TL
    return {"band": (float(p.pass1), float(p.pass2)), "trim": int(round(float(p.trim))),
            "ridge": float(p.__dict__["lambda"]), "bt_scale": float(p.Bt_scale)}


def fake_episode(n: int = 40) -> pd.DataFrame:
    """A smooth made-up episode frame with estimate and covariance, for plotting tests."""
    t = np.linspace(0.0, 1.0, n)
    df = pd.DataFrame({"t": t, "x": 0.5 + 5 * t, "y": 2.25 - np.sin(np.pi * t),
                       "x_est": 0.52 + 5 * t, "y_est": 2.2 - np.sin(np.pi * t),
                       "cov_xx": 0.02 + 0 * t, "cov_xy": 0.004 + 0 * t, "cov_yy": 0.01 + 0 * t})
    df.attrs.update(start=(0.5, 2.25), goal=(5.5, 2.25), seed=0)
    return df


def clean_notebook(param_lines, code_lines):
    """A clean notebook: python3 kernel, a tagged parameters cell, one code cell."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.cells = [nbformat.v4.new_markdown_cell("# t"),
                nbformat.v4.new_code_cell("\n".join(param_lines),
                                          metadata={"tags": ["parameters"]}),
                nbformat.v4.new_code_cell("\n".join(code_lines))]
    return nb
