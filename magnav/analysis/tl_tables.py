r"""The Tolles-Lawson calibrations of Fig. 3 and their residual table (``tl_residuals.csv``).

Two fits, each returned as a :class:`TLRun` (the signals the figure draws and one table row):

* :func:`lab_tl_run`, the **emulated** lab calibration: the emulated TurtleBot
  (:class:`magnav.lab.emulator.OwnshipModel`) drives the UF lab's figure-8 path
  (:func:`magnav.lab.emulator.emulate_calibration_run`) on the lab map, and TL is fitted in
  reference mode (:func:`magnav.lab.experiment.calibrate_tl`, target :math:`B_t - B_e` with
  :math:`B_e` the map at the mocap pose); the compensated signal :math:`\hat B_e` is compared
  with that reference field;
* :func:`flight_tl_run`, MagNav.jl's **real** flight segment (``magnavjl/test_data_TL.mat``):
  classic TL (0.1-0.9 Hz band-pass, ridge 1e-3, 20 samples trimmed) on the raw scalar
  magnetometer ``mag_1_uc``, compared with MagNav.jl's own compensated ``mag_1_c``.

:func:`tl_residual_table` stacks the rows: ``dataset, mode, terms, n_samples, raw_std_nT,
residual_std_nT, residual_mean_nT, injected_noise_nT, cond, collinear, reference,
std_vs_magnav_nT`` (NaN where a quantity does not apply to a fit). The ``*_nT`` columns are
rounded to :data:`NT_DECIMALS` decimals (1e-6 nT): ``residual_mean_nT`` and
``std_vs_magnav_nT`` are small differences of fields of 1e4-5e4 nT, so their last digits carry
the least-squares solver's rounding (about 1e-9 nT, which differs from one CPU or BLAS to
another); a micro-nanotesla is far below any physical meaning and far above that noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any

import numpy as np
import pandas as pd
import scipy.io

from magnav.calibration.tolles_lawson import TollesLawson
from magnav.io.datasets import fetch
from magnav.lab.emulator import OwnshipModel, emulate_calibration_run
from magnav.lab.experiment import calibrate_tl, lab_field
from magnav.params import CALIBRATION_TERMS

__all__ = ["TLRun", "lab_tl_run", "flight_tl_run", "tl_residual_table", "FLIGHT_DATA",
           "NT_DECIMALS"]

#: MagNav.jl's TL flight segment (a registered data file, :func:`magnav.io.datasets.fetch`).
FLIGHT_DATA = "magnavjl/test_data_TL.mat"
#: Decimals of the table's ``*_nT`` columns (an absolute resolution of 1e-6 nT).
NT_DECIMALS = 6


@dataclass
class TLRun:
    """One TL calibration: the signals Fig. 3 draws and its row of the residual table.

    Attributes
    ----------
    t : array_like
        Time [s].
    raw : array_like
        Raw scalar magnetometer reading [nT].
    compensated : ndarray
        TL output [nT] (lab: the estimate :math:`\\hat B_e`; flight: the compensated signal).
    reference : array_like
        What the output is compared with [nT] (lab: the map at the mocap pose; flight:
        MagNav.jl's ``mag_1_c``).
    tl : TollesLawson
        The fitted compensator (``cond_``, ``collinear_``, ``summary_``).
    row : dict
        The table row (see the module docstring).
    data : object
        The input: the calibration log (lab, a DataFrame) or MagNav.jl's ``TL_data`` struct.
    noise : float
        Injected scalar noise [nT] (NaN for real data).
    """

    t: Any
    raw: Any
    compensated: np.ndarray
    reference: Any
    tl: TollesLawson
    row: dict
    data: Any = dc_field(repr=False)
    noise: float = float("nan")

    @property
    def residual(self) -> np.ndarray:
        """``compensated - reference`` [nT]."""
        return np.asarray(self.compensated) - np.asarray(self.reference)


def lab_tl_run(*, seed: int = 0, laps: int = 3, terms: Sequence[str] = CALIBRATION_TERMS,
               ridge: float = 1e-3, field_variant: str = "raw",
               model: OwnshipModel | None = None) -> TLRun:
    """The emulated lab calibration (figure-8, ``laps`` laps), TL in reference mode.

    ``field_variant`` is the emulated true field (:func:`magnav.lab.experiment.lab_field`),
    ``model`` the emulated platform (default :class:`~magnav.lab.emulator.OwnshipModel`).
    """
    model = OwnshipModel() if model is None else model
    field = lab_field(field_variant)
    cal = emulate_calibration_run(field, seed=seed, model=model, laps=laps)
    tl = calibrate_tl(cal, field, terms=terms, ridge=ridge)
    vel = cal["v_cmd"].to_numpy() if "velocity" in terms else None
    be_hat = tl.transform(cal.bx, cal.by, cal.bz, cal.bt, velocity=vel, detrend=None)
    resid = be_hat - cal.be_ref.to_numpy()
    row = {"dataset": "emulated lab calibration (figure-8)", "mode": "reference",
           "terms": "+".join(tl.terms), "n_samples": len(cal),
           "raw_std_nT": float(np.std(cal.bt - cal.be_ref)),
           "residual_std_nT": float(np.std(resid)), "residual_mean_nT": float(np.mean(resid)),
           "injected_noise_nT": model.scalar_noise, "cond": float(tl.cond_),
           "collinear": ";".join(tl.collinear_), "reference": "lab map at mocap pose",
           "std_vs_magnav_nT": float("nan")}
    return TLRun(t=cal.t, raw=cal.bt, compensated=be_hat, reference=cal.be_ref, tl=tl,
                 row=row, data=cal, noise=model.scalar_noise)


def flight_tl_run(*, ridge: float = 1e-3, band: tuple[float, float] = (0.1, 0.9),
                  trim: int = 20) -> TLRun:
    """MagNav.jl's real flight segment (:data:`FLIGHT_DATA`), TL in classic mode (default
    terms, band-pass ``band`` [Hz], ``trim`` samples trimmed), compared with MagNav.jl's
    compensated output ``mag_1_c``."""
    T = scipy.io.loadmat(fetch(FLIGHT_DATA), squeeze_me=True,
                         struct_as_record=False)["TL_data"]
    fs = float(T.fs)
    tl = TollesLawson(ridge=ridge, fs=fs, band=band, trim=trim)
    comp = tl.fit_transform(T.flux_a_x, T.flux_a_y, T.flux_a_z, T.mag_1_uc, detrend=None)
    t = np.arange(T.mag_1_uc.size) / fs
    row = {"dataset": "MagNav.jl test_data_TL.mat (real flight)", "mode": "classic",
           "terms": "+".join(tl.terms), "n_samples": int(T.mag_1_uc.size),
           "raw_std_nT": float(np.std(T.mag_1_uc)),
           "residual_std_nT": float(tl.summary_["residual_std_nT"]),
           "residual_mean_nT": float("nan"), "injected_noise_nT": float("nan"),
           "cond": float(tl.cond_), "collinear": ";".join(tl.collinear_),
           "reference": "band-passed fit residual; std vs MagNav.jl mag_1_c = "
                        f"{np.std(comp - T.mag_1_c):.4f} nT",
           "std_vs_magnav_nT": float(np.std(comp - T.mag_1_c))}
    return TLRun(t=t, raw=T.mag_1_uc, compensated=comp, reference=T.mag_1_c, tl=tl, row=row,
                 data=T)


def tl_residual_table(*runs: TLRun) -> pd.DataFrame:
    """One row per run (:attr:`TLRun.row`), in the order given; the ``*_nT`` columns rounded
    to :data:`NT_DECIMALS` decimals."""
    table = pd.DataFrame([r.row for r in runs])
    nt = [c for c in table.columns if c.endswith("_nT")]
    table[nt] = table[nt].round(NT_DECIMALS)
    return table
