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
button with a status line (after a run: its steps, time, and the truth's first and last
recorded positions); below them the **place map** (an ipympl canvas) where a click places the
start or the goal (the "click places: start | goal" toggle, which moves on to the other after
each click); then the run's figure (:func:`~magnav.viz.explore.draw_run`), its
summary (:func:`~magnav.viz.explore.summary_frame`), the **step** slider and the decision at
that step (:func:`~magnav.viz.explore.draw_decision`). A new run moves the slider to the step
whose actions differ most in EER. Moving the slider redraws only the decision; changing any
other widget changes nothing until **Run episode** is pressed. A bad input (a start off the
map, a missing CSV file) shows as one red line in the status, without a traceback.

The place map: a click on the map writes the clicked x and y [m] into the start boxes (θ is
kept) or the goal boxes, rounded finer than a pixel; a click off the map is refused with a
red line under the map. The boxes still work: typing a value moves the markers (start: a
white dot with a heading tick, goal: a gold star). The map shown is the map choice's (redrawn
when the choice changes) or, for a survey CSV, the last run's.
"""

from __future__ import annotations

import html
import sys
import time
import warnings
from collections.abc import Sequence
from typing import Any

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display
from matplotlib.figure import Figure

from magnav.io.datasets import FIELD_SPECS
from magnav.validate import check_point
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
from magnav.viz.plotting import plot_map

__all__ = ["Explorer", "app", "PLACE_AXES", "place_figsize", "place_fraction"]

_WIDE = {"description_width": "70px"}
_POSE = {"width": "150px"}
_ERROR = "<b style='color:#b00'>{}</b>"

#: The place map's axes in its figure (left, bottom, width, height) [figure fractions]; fixed
#: (the figure's size gives the map its aspect), so :func:`place_fraction` is exact.
PLACE_AXES: tuple[float, float, float, float] = (0.15, 0.14, 0.80, 0.82)


def _place_limits(field: Any) -> tuple[float, float, float, float]:
    """The place map's axis limits [m]: the map's cells, as :func:`~magnav.viz.plotting.plot_map`
    draws them (node extent plus half a cell)."""
    x0, x1, y0, y1 = field.extent
    hx, hy = 0.5 * field.dx, 0.5 * field.dy
    return x0 - hx, x1 + hx, y0 - hy, y1 + hy


def place_figsize(field: Any, width: float = 4.0) -> tuple[float, float]:
    r"""The place map's figure size (width, height) [in]: the height that gives its axes
    (:data:`PLACE_AXES`) the map's aspect, 1 m in x as long as 1 m in y,

    .. math:: h = W\,\frac{w}{h_a}\,\frac{y_{hi} - y_{lo}}{x_{hi} - x_{lo}},

    clipped to [2, 6] in (a very long or tall map is then drawn stretched) and rounded to
    0.01 in (whole pixels at 100 dpi)."""
    xl, xh, yl, yh = _place_limits(field)
    _, _, aw, ah = PLACE_AXES
    h = np.clip(width * aw * (yh - yl) / ((xh - xl) * ah), 2.0, 6.0)
    return float(width), round(float(h), 2)


def place_fraction(field: Any, x: float, y: float) -> tuple[float, float]:
    r"""Where the point (x, y) [m] shows on the place map of ``field``, as fractions of its
    canvas from the top-left corner (what a browser click needs: multiply by the canvas' size
    [px]),

    .. math:: f_x = l + w\,\frac{x - x_{lo}}{x_{hi} - x_{lo}}, \qquad
              f_y = 1 - b - h\,\frac{y - y_{lo}}{y_{hi} - y_{lo}},

    with (l, b, w, h) = :data:`PLACE_AXES` and the axis limits of the drawn map cells."""
    xl, xh, yl, yh = _place_limits(field)
    left, bottom, aw, ah = PLACE_AXES
    return (float(left + aw * (x - xl) / (xh - xl)),
            float(1.0 - bottom - ah * (y - yl) / (yh - yl)))


def _ipympl() -> tuple[type, type]:
    """ipympl's ``Canvas`` and ``FigureManager``, imported without keeping ipympl as pyplot's
    backend (``import ipympl`` calls ``matplotlib.use``; the explorer's other figures stay
    inline). pyplot's backend is loaded first: the inline backend registers IPython's figure
    formatters when it is loaded while it is the backend (later, ``display(fig)`` would show
    "<Figure size ...>"). The first import switches pyplot, which closes its open figures."""
    import matplotlib

    backend = matplotlib.get_backend()
    if "ipympl" not in sys.modules:
        plt.switch_backend(backend)
    from ipympl.backend_nbagg import Canvas, FigureManager  # the notebooks extra

    if matplotlib.get_backend() != backend:
        matplotlib.use(backend)
    return Canvas, FigureManager


def _decimals(field: Any) -> int:
    """Decimals of a clicked coordinate: finer than 1/1000 of the map's width (a pixel)."""
    x0, x1, _, _ = field.extent
    return max(0, int(np.ceil(-np.log10((x1 - x0) / 1000.0))))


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
        (three boxes), ``goal`` (two), ``N``, ``M``, ``H``, ``max_steps``, ``run``, ``step``,
        ``place`` (what a click on the place map places: "start" or "goal").
    place_canvas : ipympl.backend_nbagg.Canvas
        The place map (its figure ``place_fig``, axes ``place_ax``, map ``place_field``);
        clicks go to :meth:`on_click`, which reports in ``place_status``.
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
            "place": widgets.ToggleButtons(options=["start", "goal"], value="start",
                                           description="click places", style=_WIDE,
                                           tooltips=["a click on the map moves the start",
                                                     "a click on the map moves the goal"]),
        }
        self.controls = c
        self.status = widgets.HTML()
        self.summary = widgets.HTML()
        self.out_run, self.out_decision = widgets.Output(), widgets.Output()
        self.exploration: Exploration | None = None
        self._busy = False
        c["run"].on_click(self.run)
        c["step"].observe(self.draw_step, names="value")
        self._build_place_map()
        rows = widgets.VBox([
            widgets.HBox([c["map"], c["csv"], c["planner"]]),
            widgets.HBox([c["w_h"], c["seed"]]),
            widgets.HBox([*c["start"], *c["goal"]]),
            widgets.HBox([c["N"], c["M"], c["H"], c["max_steps"]]),
            widgets.HBox([c["run"], self.status]),
        ])
        self.place_canvas.layout = {"flex": "0 0 auto"}
        hint = widgets.HTML("<span style='color:#555; line-height:1.4'>a click on the map "
                            "moves the start (white dot; its tick: θ) or the goal (star) and "
                            "writes it into the boxes above; typing in the boxes moves the "
                            "markers</span>", layout={"width": "380px"})
        place = widgets.HBox([self.place_canvas, widgets.VBox(
            [c["place"], self.place_status, hint], layout={"margin": "10px 0 0 10px"})])
        super().__init__([widgets.VBox([rows, place]), self.out_run, self.summary, c["step"],
                          self.out_decision])

    # ------------------------------------------------------------------ the place map
    def _build_place_map(self) -> None:
        """The ipympl canvas of the place map, its click handler and the boxes' observers."""
        Canvas, FigureManager = _ipympl()
        self.place_status = widgets.HTML()
        self.place_field: Any = None
        self._place_key: tuple[str, str] | None = None
        self.place_fig = Figure(figsize=(4.0, 3.0))
        self.place_ax = self.place_fig.add_axes(PLACE_AXES)
        self.place_canvas = Canvas(self.place_fig)
        with warnings.catch_warnings():  # ipympl 0.10's Toolbar passes traitlets an argument
            warnings.filterwarnings("ignore", "Passing unrecognized arguments",
                                    DeprecationWarning)
            FigureManager(self.place_canvas, 0)  # answers the browser's messages
        self.place_canvas.header_visible = False
        self.place_canvas.toolbar_visible = False  # a click places; no pan or zoom
        self.place_canvas.resizable = False
        self.place_canvas.mpl_connect("button_press_event", self.on_click)
        for box in (*self.controls["start"], *self.controls["goal"]):
            box.observe(self._move_markers, names="value")
        self.controls["map"].observe(self._map_changed, names="value")
        self._map_changed()

    def _map_changed(self, change: Any = None) -> None:
        """Draw the map choice's map on the place map (a CSV path that does not load: the last
        run's map stays, and the line under the map says why)."""
        c = self.controls
        try:
            field = load_map(c["map"].value, c["csv"].value)
        except (ValueError, KeyError, OSError) as exc:
            self.place_status.value = _ERROR.format(html.escape(f"place map: {exc}"))
            return
        self._draw_place_map(field, (c["map"].value, c["csv"].value))

    def _draw_place_map(self, field: Any, key: tuple[str, str]) -> None:
        ax = self.place_ax
        ax.clear()
        plot_map(ax, field, cmap="viridis", colorbar=False)
        ax.set_aspect("auto")  # the figure's size gives the aspect: the axes stay PLACE_AXES
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_fontsize(8)
        ax.yaxis.label.set_fontsize(8)
        self._start_dot, = ax.plot([], [], "o", ms=8, mfc="white", mec="black", zorder=5)
        self._start_tick, = ax.plot([], [], "-", color="white", lw=2.0, zorder=4)
        self._goal_star, = ax.plot([], [], "*", ms=14, mfc="gold", mec="black", zorder=5)
        self.place_field, self._place_key = field, key
        self.place_fig.set_size_inches(*place_figsize(field), forward=True)
        self.place_status.value = "click on the map to place the " + self.controls["place"].value
        self._move_markers()

    def _move_markers(self, change: Any = None) -> None:
        """Put the markers where the boxes say (the boxes' observer)."""
        if self.place_field is None:
            return
        (x, y, th), (gx, gy) = ([b.value for b in self.controls[k]] for k in ("start", "goal"))
        x0, x1, _, _ = self.place_field.extent
        r = 0.06 * (x1 - x0)  # heading tick length [m]
        self._start_dot.set_data([x], [y])
        self._start_tick.set_data([x, x + r * np.cos(th)], [y, y + r * np.sin(th)])
        self._goal_star.set_data([gx], [gy])
        self.place_canvas.draw_idle()

    def on_click(self, event: Any) -> None:
        """Place the start (x, y; θ kept) or the goal where the place map was clicked.

        The canvas' ``button_press_event`` handler: ``event.inaxes``, ``event.xdata`` and
        ``event.ydata`` [m] are those of a :class:`matplotlib.backend_bases.MouseEvent`. The
        toggle ``controls["place"]`` says which; it then moves on to the other. A click off
        the map (outside the axes, or on the axes but not on the map) changes nothing and
        says so in red under the map.
        """
        c, field = self.controls, self.place_field
        which = c["place"].value
        if (field is None or event.inaxes is not self.place_ax or event.xdata is None
                or event.ydata is None or not np.isfinite([event.xdata, event.ydata]).all()):
            self.place_status.value = _ERROR.format(
                f"that click is off the map: click on the map to place the {which}")
            return
        n = _decimals(field)
        x, y = round(float(event.xdata), n), round(float(event.ydata), n)
        try:
            check_point(which, (x, y), field)
        except ValueError as exc:
            self.place_status.value = _ERROR.format(html.escape(str(exc)))
            return
        c[which][0].value, c[which][1].value = x, y
        nxt = "goal" if which == "start" else "start"
        c["place"].value = nxt
        self.place_status.value = (f"{which} placed at ({x:g}, {y:g}); the next click places "
                                   f"the {nxt}")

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
            self.status.value = _ERROR.format(html.escape(str(exc)))
            return
        self.exploration, self._busy = exp, True
        c["step"].max = max(1, len(exp.decisions))
        c["step"].value = exp.most_informative_step()
        self._busy = False
        self._show(self.out_run, draw_run(exp))
        row = summary_frame(exp).set_index("quantity").T.rename_axis(columns=None)
        self.summary.value = row.to_html(index=False)
        self.draw_step()
        key = (c["map"].value, c["csv"].value)
        if key != self._place_key:  # e.g. a survey CSV: the place map shows the run's map
            self._draw_place_map(exp.field, key)
        self.status.value = f"{len(exp.frame)} steps in {time.perf_counter() - t0:.1f} s"
        if len(exp.frame):
            first, last = exp.frame.iloc[0], exp.frame.iloc[-1]
            self.status.value += (f": truth from ({first.x:.3f}, {first.y:.3f}) to "
                                  f"({last.x:.3f}, {last.y:.3f})")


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
