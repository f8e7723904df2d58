"""Saving figures: PDF and PNG, byte-identical run after run, with the parameters that made them.

Figure names follow the project rule ``results/figures/figNN[x]_<slug>.{pdf,png}`` (or
``bench_<slug>`` for benchmarks); :func:`save_figure` refuses any other name.

Byte-identical on another machine too: another CPU's BLAS or compiled kernels change plotted
values in their last digits, which matplotlib's PDF writer (10 decimals of a point) would carry
into the file. While :func:`save_figure` writes a PDF, every number of magnitude 1 or more
(coordinates, sizes [pt]) is written to :data:`PDF_DECIMALS` decimals (0.01 pt, 3.5 um on the
page) and smaller ones (colours, alphas, fractions of a point) to
:data:`PDF_SMALL_DECIMALS`; the PNG, a raster, is unaffected by such noise already.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

__all__ = ["FIGURE_NAME_PATTERNS", "save_figure", "format_params", "PDF_DECIMALS",
           "PDF_SMALL_DECIMALS"]

#: Decimals of the numbers of magnitude >= 1 in a saved PDF (coordinates [pt]).
PDF_DECIMALS = 2
#: Decimals of the numbers of magnitude < 1 in a saved PDF (colours, alphas).
PDF_SMALL_DECIMALS = 4

#: Allowed figure names: ``figNN[x]_<slug>`` (paper figures) or ``bench_<slug>``.
FIGURE_NAME_PATTERNS = (re.compile(r"^fig\d\d[a-z]?_[a-z0-9_]+$"),
                        re.compile(r"^bench_[a-z0-9_]+$"))

_CAPTION_GID = "magnav-params-caption"

# Fixed metadata so that the same figure gives byte-identical files run after run.
_METADATA: dict[str, dict[str, Any]] = {
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": "magnav", "Producer": "magnav"},
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": "magnav"},
}


# ---------------------------------------------------------------------------- saving
@contextmanager
def _pdf_numbers_rounded() -> Iterator[None]:
    """Within the block, matplotlib's PDF writer rounds its floats (module docstring)."""
    from matplotlib import _path
    from matplotlib.backends import backend_pdf

    original, path_ops = backend_pdf.pdfRepr, backend_pdf.PdfFile.pathOperations
    ops = [backend_pdf.Op.moveto.value, backend_pdf.Op.lineto.value, b"",
           backend_pdf.Op.curveto.value, backend_pdf.Op.closepath.value]

    def rounded(obj):
        if isinstance(obj, (float, np.floating)) and np.isfinite(obj):
            digits = PDF_DECIMALS if abs(obj) >= 1.0 else PDF_SMALL_DECIMALS
            obj = round(float(obj), digits) + 0.0  # + 0.0: no "-0"
        return original(obj)

    def path_operations(path, transform, clip=None, simplify=None, sketch=None):
        # matplotlib's own pathOperations with PDF_DECIMALS instead of its 6 decimals
        return [backend_pdf.Verbatim(_path.convert_to_string(
            path, transform, clip, simplify, sketch, PDF_DECIMALS, ops, True))]

    backend_pdf.pdfRepr = rounded
    backend_pdf.PdfFile.pathOperations = staticmethod(path_operations)
    try:
        yield
    finally:
        backend_pdf.pdfRepr = original
        backend_pdf.PdfFile.pathOperations = staticmethod(path_ops)



def _check_name(name: str) -> None:
    if not isinstance(name, str) or not any(p.match(name) for p in FIGURE_NAME_PATTERNS):
        raise ValueError(
            f"figure name {name!r} does not follow the project rule: it must match "
            r"'^fig\d\d[a-z]?_[a-z0-9_]+$' (e.g. 'fig04a_synthetic_map') or "
            r"'^bench_[a-z0-9_]+$'; no extension, lower case")


def _fmt_value(v: Any) -> str:
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        return f"{float(v):g}"
    if isinstance(v, str):
        return v
    if isinstance(v, Path):
        return v.name
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k}: {_fmt_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, Sequence | np.ndarray):
        items = list(v)
        if len(items) > 8:
            return f"[{_fmt_value(items[0])}, ..., {_fmt_value(items[-1])}] ({len(items)})"
        return "(" + ", ".join(_fmt_value(x) for x in items) + ")"
    return str(v)


def format_params(params: Mapping[str, Any], *, skip_suffixes: Sequence[str] = ("_dir",)
                  ) -> str:
    """Short ``"key=value, key=value"`` form of a parameter dict (for captions and metadata).

    Parameters
    ----------
    params : mapping
        Parameter names and values. Floats are printed with ``%g``, sequences as tuples (long
        ones abbreviated), paths by their file name.
    skip_suffixes : sequence of str
        Keys ending with one of these are left out (by default ``*_dir``: output folders such as
        ``results_dir`` say nothing about the figure and differ between machines).

    Returns
    -------
    str
    """
    parts = [f"{k}={_fmt_value(v)}" for k, v in params.items()
             if not any(str(k).endswith(s) for s in skip_suffixes)]
    return ", ".join(parts)


def _stamp_caption(fig: Figure, text: str, fontsize: float = 6.0) -> None:
    """Put ``text`` (grey, small, wrapped) just below everything else drawn on ``fig``."""
    for t in list(fig.texts):
        if t.get_gid() == _CAPTION_GID:
            t.remove()
    if not text:
        return
    width_in = fig.get_figwidth()
    n_chars = max(40, int(width_in * 72.0 / (0.52 * fontsize)))
    lines = textwrap.wrap(text, width=n_chars, break_on_hyphens=False)
    fig.canvas.draw()  # lay out (incl. constrained/tight layout) before measuring
    renderer = fig.canvas.get_renderer()
    bbox = fig.get_tightbbox(renderer)  # inches
    y_in = min(bbox.y0, 0.0) - 0.04
    fig.text(0.5, y_in / fig.get_figheight(), "\n".join(lines), ha="center", va="top",
             fontsize=fontsize, color="0.45", gid=_CAPTION_GID, wrap=False)


def save_figure(fig: Figure, results_dir: str | Path, name: str, *,
                params: Mapping[str, Any] | None = None,
                formats: Iterable[str] = ("pdf", "png"), dpi: int = 150) -> list[Path]:
    """Save ``fig`` as ``<results_dir>/figures/<name>.<fmt>`` for each format, reproducibly.

    The files carry no timestamps (PDF ``CreationDate``/``ModDate`` and the PNG ``Software``
    entry are left out), so the same figure gives byte-identical files run after run.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to save.
    results_dir : str or pathlib.Path
        Results folder; files go to its ``figures/`` sub-folder (created if needed).
    name : str
        File stem, ``figNN[x]_<slug>`` (e.g. ``"fig04a_synthetic_map"``) or ``bench_<slug>``.
    params : mapping, optional
        Parameters that made the figure. When given, a small grey caption
        (``"seed=0, N=250, ..."``, see :func:`format_params`) is stamped below the figure
        (replacing one stamped earlier) and the same text goes into the PDF ``Subject`` and
        ``Keywords`` and the PNG ``Description`` metadata.
    formats : iterable of str
        File formats (extensions) to write.
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    list of pathlib.Path
        The written files, in the order of ``formats``.

    Raises
    ------
    ValueError
        ``name`` does not follow the naming rule, or no format is given.
    """
    _check_name(name)
    formats = [str(f).lower().lstrip(".") for f in formats]
    if not formats:
        raise ValueError("formats is empty; give at least one of e.g. ('pdf', 'png')")
    out_dir = Path(results_dir) / "figures"
    out_dir.mkdir(parents=True, exist_ok=True)
    text = format_params(params) if params is not None else ""
    if params is not None:
        _stamp_caption(fig, text)
    written: list[Path] = []
    for fmt in formats:
        meta = dict(_METADATA.get(fmt, {}))
        if text and fmt == "pdf":
            meta["Subject"] = text
            meta["Keywords"] = text.replace(", ", "; ")
        elif text and fmt == "png":
            meta["Description"] = text
        path = out_dir / f"{name}.{fmt}"
        with mpl.rc_context({"svg.hashsalt": "magnav", "pdf.compression": 6}), \
                _pdf_numbers_rounded():
            fig.savefig(path, format=fmt, dpi=dpi, metadata=meta or None,
                        bbox_inches="tight", pad_inches=0.05)
        written.append(path)
    return written


