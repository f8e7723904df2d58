"""The explorer of ``notebooks/explore.ipynb``: the ipywidgets that drive :mod:`magnav.viz.explore`.

:func:`app` builds the user interface, an :class:`Explorer` (an ``ipywidgets.VBox``)::

    explorer = app(map_spec="synthetic", w_h=5.0, seed=0, start=[0.5, 2.25, 0.0],
                   goal=[5.5, 2.25])
    display(explorer)
    explorer.run()  # the default run (the "Run episode" button runs it again)

Widgets, top to bottom: map (a :data:`~magnav.viz.explore.MAP_CHOICES` name, or a survey CSV
path in "CSV path"), planner, ``w_h`` (0, then a 1-2-5 log scale,
:func:`~magnav.viz.explore.w_h_options`), seed, start x/y/θ, goal x/y, N, M, H, max steps (0:
no cap given, i.e. the default of :func:`magnav.sim.episode.run_episode`), the **Run episode**
button with a status line; then the run's figure (:func:`~magnav.viz.explore.draw_run`), its
summary (:func:`~magnav.viz.explore.summary_frame`), the **step** slider and the decision at
that step (:func:`~magnav.viz.explore.draw_decision`). A new run moves the slider to the step
whose actions differ most in EER. Moving the slider redraws only the decision; changing any
other widget changes nothing until **Run episode** is pressed. A bad input (a start off the
map, a missing CSV file) shows as one red line in the status, without a traceback.
"""

from __future__ import annotations

import html
import time
from collections.abc import Sequence
from typing import Any

import ipywidgets as widgets
import matplotlib.pyplot as plt
from IPython.display import display
from matplotlib.figure import Figure

from magnav.io.datasets import FIELD_SPECS
from magnav.viz.explore import (
    CSV_CHOICE,
    EXPLORE_DEFAULTS,
    MAP_CHOICES,
    PLANNER_NAMES,
    Exploration,
    draw_decision,
    draw_run,
    explore,
    load_map,
    summary_frame,
    w_h_options,
)

__all__ = ["Explorer", "app"]

_WIDE = {"description_width": "70px"}
_POSE = {"width": "150px"}


def _float_boxes(values: Sequence[float], names: Sequence[str]) -> list[widgets.FloatText]:
    return [widgets.FloatText(value=v, description=d, style=_WIDE, layout=_POSE)
            for v, d in zip(values, names, strict=True)]


class Explorer(widgets.VBox):
    """The explorer's user interface (see the module docstring); build it with :func:`app`.

    Attributes
    ----------
    exploration : Exploration or None
        The last successful run (None before the first).
    controls : dict of str -> widget
        The input widgets by name: ``map``, ``csv``, ``planner``, ``w_h``, ``seed``, ``start``
        (three boxes), ``goal`` (two), ``N``, ``M``, ``H``, ``max_steps``, ``run``, ``step``.
    """

    def __init__(self, *, map_spec: str, planner: str, w_h: float, seed: int,
                 start: Sequence[float], goal: Sequence[float], n_particles: int,
                 n_hypotheses: int, horizon: int, max_steps: int | None) -> None:
        known = map_spec in FIELD_SPECS
        c = {
            "map": widgets.Dropdown(options=MAP_CHOICES, description="map", style=_WIDE,
                                    value=map_spec if known else CSV_CHOICE),
            "csv": widgets.Text(value="" if known else map_spec, description="CSV path",
                                placeholder="survey CSV (x, y, B columns)", style=_WIDE),
            "planner": widgets.Dropdown(options=PLANNER_NAMES, value=planner,
                                        description="planner", style=_WIDE),
            "w_h": widgets.SelectionSlider(options=[(f"{w:g}", w) for w in w_h_options(w_h)],
                                           value=w_h, description="w_h", style=_WIDE),
            "seed": widgets.BoundedIntText(value=seed, min=0, max=2**31 - 1,
                                           description="seed", style=_WIDE),
            "start": _float_boxes(start, ("start x", "start y", "start θ")),
            "goal": _float_boxes(goal, ("goal x", "goal y")),
            "N": widgets.IntSlider(value=n_particles, min=20, max=1000, step=10,
                                   description="N", style=_WIDE),
            "M": widgets.IntSlider(value=n_hypotheses, min=2, max=60, description="M",
                                   style=_WIDE),
            "H": widgets.IntSlider(value=horizon, min=1, max=30, description="H", style=_WIDE),
            "max_steps": widgets.BoundedIntText(value=max_steps or 0, min=0, max=100000,
                                                description="max steps", style=_WIDE),
            "run": widgets.Button(description="Run episode", button_style="primary",
                                  icon="play"),
            "step": widgets.IntSlider(value=1, min=1, max=1, description="step", style=_WIDE,
                                      continuous_update=False, layout={"width": "600px"}),
        }
        self.controls = c
        self.status = widgets.HTML()
        self.summary = widgets.HTML()
        self.out_run, self.out_decision = widgets.Output(), widgets.Output()
        self.exploration: Exploration | None = None
        self._busy = False
        c["run"].on_click(self.run)
        c["step"].observe(self.draw_step, names="value")
        rows = widgets.VBox([
            widgets.HBox([c["map"], c["csv"], c["planner"]]),
            widgets.HBox([c["w_h"], c["seed"]]),
            widgets.HBox([*c["start"], *c["goal"]]),
            widgets.HBox([c["N"], c["M"], c["H"], c["max_steps"]]),
            widgets.HBox([c["run"], self.status]),
        ])
        super().__init__([rows, self.out_run, self.summary, c["step"], self.out_decision])

    @staticmethod
    def _show(out: widgets.Output, fig: Figure) -> None:
        with out:
            out.clear_output(wait=True)
            display(fig)
        plt.close(fig)

    def draw_step(self, change: Any = None) -> None:
        """Draw the decision at the step slider's value (the slider's observer)."""
        exp = self.exploration
        if self._busy or exp is None:
            return
        if not exp.decisions:
            with self.out_decision:
                self.out_decision.clear_output()
                print(f"planner {exp.planner!r} records no decision table")
            return
        self._show(self.out_decision, draw_decision(exp, self.controls["step"].value))

    def run(self, _: Any = None) -> None:
        """Run one episode with the widgets' values and draw it (the button's handler).

        The run is then :attr:`exploration`; a bad input leaves it as it was and says what was
        wrong in the status line (one red line)."""
        c = self.controls
        self.status.value = "running..."
        t0 = time.perf_counter()
        try:
            field = load_map(c["map"].value, c["csv"].value)
            exp = explore(field, planner=c["planner"].value, w_h=c["w_h"].value,
                          seed=c["seed"].value, start=[w.value for w in c["start"]],
                          goal=[w.value for w in c["goal"]], n_particles=c["N"].value,
                          n_hypotheses=c["M"].value, horizon=c["H"].value,
                          max_steps=c["max_steps"].value or None)
        except (ValueError, KeyError, OSError) as exc:  # one line, no traceback
            self.status.value = f"<b style='color:#b00'>{html.escape(str(exc))}</b>"
            return
        self.exploration, self._busy = exp, True
        c["step"].max = max(1, len(exp.decisions))
        c["step"].value = exp.most_informative_step()
        self._busy = False
        self._show(self.out_run, draw_run(exp))
        row = summary_frame(exp).set_index("quantity").T.rename_axis(columns=None)
        self.summary.value = row.to_html(index=False)
        self.draw_step()
        self.status.value = f"{len(exp.frame)} steps in {time.perf_counter() - t0:.1f} s"


def app(map_spec: str = "synthetic", *, planner: str = "eer", w_h: float = 5.0, seed: int = 0,
        start: Sequence[float] = (0.5, 2.25, 0.0), goal: Sequence[float] = (5.5, 2.25),
        n_particles: int = EXPLORE_DEFAULTS["n_particles"],
        n_hypotheses: int = EXPLORE_DEFAULTS["n_hypotheses"],
        horizon: int = EXPLORE_DEFAULTS["horizon"],
        max_steps: int | None = EXPLORE_DEFAULTS["max_steps"]) -> Explorer:
    """The explorer with these initial values; nothing is run until :meth:`Explorer.run`.

    ``map_spec`` is a :func:`magnav.io.datasets.load_field` name or a survey CSV path; the
    other arguments are those of :func:`magnav.viz.explore.explore` (``max_steps`` None or 0:
    the default cap). Display the returned widget, then call its ``run()`` (or press the
    button).
    """
    if planner not in PLANNER_NAMES:
        raise ValueError(f"planner must be one of {PLANNER_NAMES!r}; got {planner!r}")
    return Explorer(map_spec=map_spec, planner=planner, w_h=float(w_h), seed=int(seed),
                    start=list(start), goal=list(goal), n_particles=int(n_particles),
                    n_hypotheses=int(n_hypotheses), horizon=int(horizon),
                    max_steps=max_steps)
