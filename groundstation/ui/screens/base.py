"""What every screen of the app shares: the status bar, the footer and the tick hook."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from textual import events
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widget import Widget

from groundstation.ui.backend import LinkSnapshot
from groundstation.ui.compositor import UpdateCompositor
from groundstation.ui.widgets.plots import PathPlot, TimePlots
from groundstation.ui.widgets.status_bar import StatusBar

if TYPE_CHECKING:  # pragma: no cover
    from groundstation.ui.app import GroundStationApp


class PlotsBody(Horizontal):
    """The live and the replay view's body: the time plots, and beside them the XY path above
    the ``side`` widgets."""

    DEFAULT_CSS = """
    PlotsBody { height: 1fr; }
    PlotsBody #plots { width: 1fr; }
    PlotsBody #side { width: 40%; min-width: 32; max-width: 56; }
    PlotsBody #path { height: 1fr; min-height: 5; }
    """

    def __init__(self, *side: Widget) -> None:
        super().__init__(TimePlots(id="plots"), Vertical(PathPlot(id="path"), *side, id="side"),
                         id="body")


class GsScreen(Screen[None]):
    """A screen the app refreshes on its timer with :meth:`tick`."""

    AUTO_FOCUS = ""  # nothing focused: letter keys act at once; Tab moves into the fields

    def __init__(self, name: str | None = None, id: str | None = None,  # noqa: A002
                 classes: str | None = None) -> None:
        super().__init__(name, id, classes)
        # a frame renders only the rows of each widget that changed (see UpdateCompositor)
        self._compositor = UpdateCompositor()

    @property
    def gs(self) -> GroundStationApp:
        return cast("GroundStationApp", self.app)

    _status_bar: StatusBar | None = None

    @property
    def status_bar(self) -> StatusBar | None:
        """The screen's status bar (looked up once: a DOM query per tick is not free)."""
        if self._status_bar is None:
            bars = self.query(StatusBar)
            self._status_bar = bars.first() if bars else None
        return self._status_bar

    def tick(self, snap: LinkSnapshot) -> None:
        """Called at the UI's refresh rate while this screen is shown."""
        bar = self.status_bar
        if bar is not None:
            bar.show(snap)

    def on_mount(self) -> None:
        self.gs.views[self.name or type(self).__name__] = self

    _styled_with: tuple[object, ...] | None = None  # _style_inputs() when last suspended

    def _style_inputs(self) -> tuple[object, ...]:
        """What a screen's styles depend on besides its own nodes (whose class changes restyle
        them at once, shown or not): the app's CSS and theme, and the terminal's focus."""
        app = self.app
        return (app._css_update_count, app.theme, app.app_focus)

    def _on_screen_suspend(self) -> None:
        # (Textual calls each class's own handler: Screen's runs after this one)
        self._styled_with = self._style_inputs()

    def _on_screen_resume(self, event: events.ScreenResume) -> None:
        """Resume without restyling every node when nothing they depend on has changed.

        Textual restyles the whole resumed screen on every mode switch; with a few hundred
        nodes that was most of a switch's keystroke-to-screen time (issue 17). Screen's own
        handler then runs with ``refresh_styles=False``: layout on a new size and the repaint
        stay as they were.
        """
        if event.refresh_styles and self._styled_with == self._style_inputs():
            event.prevent_default()  # stops the dispatch before Screen's handler
            Screen._on_screen_resume(self, events.ScreenResume(refresh_styles=False))
        self.tick(self.gs.snapshot)

    def action_blur(self) -> None:
        self.set_focus(None)
