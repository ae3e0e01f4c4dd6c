"""The dashboard: live plots on the left, the XY path and the commands on the right, the latest
events at the bottom."""

from __future__ import annotations

import math
from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType

from groundstation.ui.backend import LinkSnapshot
from groundstation.ui.screens.base import GsScreen, PlotsBody
from groundstation.ui.series import TelemetrySource
from groundstation.ui.widgets.command_panel import CommandPanel
from groundstation.ui.widgets.event_log import EventLogView
from groundstation.ui.widgets.plots import PathPlot, TimePlots
from groundstation.ui.widgets.stable_footer import StableFooter
from groundstation.ui.widgets.status_bar import StatusBar

TIME_SPANS = (5.0, 10.0, 20.0, 30.0, 60.0, 120.0)
PATH_HISTORY_S = 60.0  # without a move sent, the XY plot shows the last minute


class DashboardScreen(GsScreen):
    DEFAULT_CSS = """
    DashboardScreen #short-log { height: 5; border-top: solid $panel-lighten-2; }
    """
    # the dashboard's keys (s c k g x z 1 2 3 [ ]) are app bindings: see GroundStationApp
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("enter", "send", "Send", show=False),
    ]

    def __init__(self) -> None:
        super().__init__(name="dashboard")
        self.span = 20.0
        self._shown: tuple[int, float, object] | None = None
        self._path_ticks = 0
        self._path_intended: object = None
        self._grid: tuple[float, int, float] | None = None  # (span, columns, origin)
        self._edge: object = None  # the time plots' right edge as last drawn
        self._partial = False  # samples past that edge, in a cell not complete yet

    def compose(self) -> ComposeResult:
        yield StatusBar()
        yield PlotsBody(CommandPanel(id="commands"))
        yield EventLogView(self.gs.log_model, id="short-log")
        yield StableFooter()

    def on_mount(self) -> None:
        self.query_one(CommandPanel).limits = self.gs.speed_limits

    # --- refresh ----------------------------------------------------------------------------

    def tick(self, snap: LinkSnapshot) -> None:
        super().tick(snap)
        self.refresh_plots()
        if snap.move is not None:
            self.gs.show_move_progress(self.query_one(CommandPanel), snap)

    def refresh_plots(self, force: bool = False) -> None:
        source = self.gs.live_source
        if source is None:
            return
        key = (source.version, self.span, self.gs.intended)
        if key == self._shown and not force:
            if self._partial:  # the samples stopped inside a cell (an outage): show them
                self._partial = False
                self._show_time_plots(source, partial=True)
            return  # nothing new: no canvas is rebuilt, nothing repaints
        self._shown = key
        t_end = self._show_time_plots(source, force=force)
        if t_end is None:
            return
        # the path moves a few dots per second: every other tick is plenty
        self._path_ticks += 1
        if force or self._path_ticks % 2 or key[2] is not self._path_intended:
            self._path_intended = key[2]
            since = self.gs.path_since
            t0 = since - 0.5 if since is not None else t_end - PATH_HISTORY_S
            self.query_one(PathPlot).show(source.window(t0, t_end), self.gs.intended)

    def _show_time_plots(self, source: TelemetrySource, *, force: bool = False,
                         partial: bool = False) -> float | None:
        """Redraw the time plots if their edge moved (or ``force``); returns the newest time.

        ``partial``: the edge one cell further, on the cell still being filled, for samples
        that will not be followed by more soon (the link stopped).
        """
        t_end = source.latest_time()
        if t_end is None:
            return None
        plots = self.query_one(TimePlots)
        columns = plots.canvas_columns
        t_right = self._scroll_edge(t_end, columns)
        step = self.span / columns if columns > 0 else 0.0
        pending = step > 0 and t_end > t_right + 1e-9
        self._partial = pending and not partial
        if partial and pending:
            t_right += step
        drawn = self._edge
        if (isinstance(drawn, tuple) and drawn[1:] == (columns, self.span)
                and t_right < drawn[0] <= t_end + step):
            t_right = drawn[0]  # a cell drawn while still filling: the edge never steps back
        edge = (t_right, columns, self.span)
        if edge != self._edge or force:  # else: samples inside the cell being filled
            self._edge = edge
            xlim = (t_right - self.span, t_right)
            plots.show(source.window(*xlim), xlim)
        return t_end

    def _scroll_edge(self, t_end: float, columns: int) -> float:
        """The time plots' right edge: ``t_end`` rounded down to a grid of whole cells.

        The window then moves a whole cell at a time and shows whole cells only, so a cell
        keeps its samples, and with them its glyph, as it scrolls left (a noisy trace no longer
        shimmers as the columns' buckets slide), and the plots are redrawn once per cell of
        time (20 s over 150 cells: 7.5 times a second), not on every tick. The newest samples
        show when their cell is complete: at most a cell's time later (or on the next tick
        without new samples, when the link stops inside a cell). The grid starts at the
        first time shown (a still picture stays exactly where it was) and again whenever the
        span or the plots' width changes.
        """
        if columns <= 0:
            return t_end
        step = self.span / columns
        grid = self._grid
        if grid is None or grid[0] != self.span or grid[1] != columns or t_end < grid[2]:
            self._grid = grid = (self.span, columns, t_end)
        origin = grid[2]
        return origin + math.floor((t_end - origin) / step + 1e-9) * step

    # --- actions ----------------------------------------------------------------------------

    def action_select(self, kind: str) -> None:
        self.query_one(CommandPanel).select(kind)

    def action_send(self) -> None:
        self.query_one(CommandPanel).submit()

    def action_span(self, step: int) -> None:
        i = min(range(len(TIME_SPANS)), key=lambda k: abs(TIME_SPANS[k] - self.span))
        self.span = TIME_SPANS[min(max(i + step, 0), len(TIME_SPANS) - 1)]
        self.notify(f"time window {self.span:g} s", timeout=1.5)
        self.refresh_plots(force=True)
