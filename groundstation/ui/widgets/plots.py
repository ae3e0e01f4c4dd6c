"""The live plots: yaw, yaw rate and wheel speeds over time, and the XY path.

Both the dashboard (live) and the replay screen use these, fed a
:class:`~groundstation.ui.series.TelemetryWindow`; ground truth from SIM_TRUTH (emulator only) is
drawn as its own, labelled series so it is never mistaken for an estimate.
"""

from __future__ import annotations

import numpy as np
from textual.app import ComposeResult
from textual.containers import Vertical

from groundstation.ui.intended import IntendedPath
from groundstation.ui.series import TelemetryWindow
from groundstation.ui.widgets.braille_plot import GUTTER, BraillePlot, PlotSeries

ESTIMATE = "#4fc3f7"
TRUTH = "#9ccc65"
INTENDED = "#9e9e9e"
MARKER = "#ffee58"
CMD_LEFT = "#90caf9"
MEAS_LEFT = "#1e88e5"
CMD_RIGHT = "#ffcc80"
MEAS_RIGHT = "#f4511e"
MAX_GAP_S = 1.0  # do not join samples across a dropout longer than this


class TimePlots(Vertical):
    """Yaw, yaw rate and wheel speeds, stacked on a shared time axis."""

    DEFAULT_CSS = """
    TimePlots { height: 1fr; }
    TimePlots > BraillePlot { height: 1fr; }
    """

    def compose(self) -> ComposeResult:
        yield BraillePlot("Yaw", "deg", id="plot-yaw", show_x_axis=False, min_span=1.0,
                          empty_text="waiting for telemetry…")
        yield BraillePlot("Yaw rate", "deg/s", id="plot-rate", show_x_axis=False, min_span=2.0,
                          empty_text="waiting for telemetry…")
        yield BraillePlot("Wheels", "m/s", id="plot-wheels", min_span=0.1,
                          empty_text="waiting for telemetry…")

    @property
    def canvas_columns(self) -> int:
        """Cells across each plot's canvas (the plots share the width and the time axis)."""
        return max(0, self.size.width - GUTTER)

    def show(self, window: TelemetryWindow, xlim: tuple[float, float]) -> None:
        tel, truth = window.telemetry, window.truth
        t, tt = tel.t, truth.t
        yaw = [PlotSeries("yaw", ESTIMATE, t, tel.get("yaw"), max_gap=MAX_GAP_S)]
        rate = [PlotSeries("gyro", ESTIMATE, t, tel.get("yaw_rate"), max_gap=MAX_GAP_S)]
        if len(tt):
            yaw.insert(0, PlotSeries("truth (sim)", TRUTH, tt, truth.get("theta"),
                                     max_gap=MAX_GAP_S))
            rate.insert(0, PlotSeries("truth (sim)", TRUTH, tt, truth.get("yaw_rate"),
                                      max_gap=MAX_GAP_S))
        wheels = [
            PlotSeries("cmd L", CMD_LEFT, t, tel.get("cmd_left"), max_gap=MAX_GAP_S),
            PlotSeries("cmd R", CMD_RIGHT, t, tel.get("cmd_right"), max_gap=MAX_GAP_S),
            PlotSeries("L", MEAS_LEFT, t, tel.get("meas_left"), max_gap=MAX_GAP_S),
            PlotSeries("R", MEAS_RIGHT, t, tel.get("meas_right"), max_gap=MAX_GAP_S),
        ]
        origin = xlim[1]
        self.query_one("#plot-yaw", BraillePlot).set_series(yaw, xlim, x_origin=origin)
        self.query_one("#plot-rate", BraillePlot).set_series(rate, xlim, x_origin=origin)
        self.query_one("#plot-wheels", BraillePlot).set_series(wheels, xlim, x_origin=origin)


def _path_key(x: np.ndarray, y: np.ndarray) -> tuple[int, int]:
    """What a path's picture depends on: its points without consecutive repeats (a resting
    robot sends the same pose 100 times a second; the drawing drops repeats anyway)."""
    if len(x) > 1:
        keep = np.ones(len(x), dtype=bool)
        keep[1:] = (x[1:] != x[:-1]) | (y[1:] != y[:-1])
        x, y = x[keep], y[keep]
    return len(x), hash((x.tobytes(), y.tobytes()))


class PathPlot(BraillePlot):
    """The XY path in the odom frame (x right, y up), equal axes: odometry, truth, intended."""

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__("Path", "m", x_unit="m", equal_axes=True, min_span=0.5, id=id,
                         empty_text="no pose yet")
        self._shown_key: object = None
        self._shown_intended: IntendedPath | None = None

    def show(self, window: TelemetryWindow, intended: IntendedPath | None = None) -> None:
        tel, truth = window.telemetry, window.truth
        # the same points as last time (at rest, as the window slides): nothing to redraw
        key = (_path_key(tel.get("x"), tel.get("y")), _path_key(truth.get("x"), truth.get("y")),
               self.size)
        if (key == self._shown_key and intended is self._shown_intended
                and self._strips is not None):
            return
        self._shown_key, self._shown_intended = key, intended
        series: list[PlotSeries] = []
        if intended is not None:
            series.append(PlotSeries(intended.label, INTENDED, intended.x, intended.y,
                                     kind="path"))
        if len(truth):
            series.append(PlotSeries("truth (sim)", TRUTH, truth.get("x"), truth.get("y"),
                                     kind="path"))
        x, y = tel.get("x"), tel.get("y")
        if len(x):
            series.append(PlotSeries("odometry", ESTIMATE, x, y, kind="path"))
            series.append(PlotSeries("now", MARKER, x[-1:], y[-1:], kind="points",
                                     legend=False))
        if not len(x) and not len(truth):
            series = []
        self.set_series(series, None, None)
