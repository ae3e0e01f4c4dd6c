"""A seek bar (Textual has no slider): click or drag to a time, or use the keys when focused.

It shows ``position`` within ``[start, end]`` and posts :class:`SeekBar.Seek` with the time the
operator asked for; the owner moves the replay and sets ``position`` back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from rich.text import Text
from textual import events
from textual.binding import Binding, BindingType
from textual.message import Message
from textual.reactive import reactive
from textual.widget import Widget

#: The seek keys (``nudge(seconds)``, ``jump(fraction)``): the bar's when it has the focus, and
#: the replay screen's (which has the same two actions) when it has not.
SEEK_BINDINGS: tuple[Binding, ...] = (
    Binding("left", "nudge(-1)", "-1 s", show=False),
    Binding("right", "nudge(1)", "+1 s", show=False),
    Binding("shift+left", "nudge(-10)", "-10 s", show=False),
    Binding("shift+right", "nudge(10)", "+10 s", show=False),
    Binding("home", "jump(0)", "Start", show=False),
    Binding("end", "jump(1)", "End", show=False),
)


class SeekBar(Widget, can_focus=True):
    """``━━━━●────`` over the recording's time span."""

    DEFAULT_CSS = """
    SeekBar { height: 1; width: 1fr; }
    SeekBar:focus { background: $boost; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [*SEEK_BINDINGS]

    start: reactive[float] = reactive(0.0)
    end: reactive[float] = reactive(1.0)
    position: reactive[float] = reactive(0.0)

    @dataclass
    class Seek(Message):
        """The operator asked for ``time`` (seconds, in the bar's time base)."""

        bar: SeekBar
        time: float

        @property
        def control(self) -> SeekBar:
            return self.bar

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self._dragging = False

    # --- geometry ---------------------------------------------------------------------------

    def time_at(self, x: int) -> float:
        """The time under column ``x`` of the bar."""
        width = max(self.size.width - 1, 1)
        frac = min(max(x / width, 0.0), 1.0)
        return self.start + frac * (self.end - self.start)

    def column_of(self, t: float) -> int:
        span = self.end - self.start
        frac = 0.0 if span <= 0 else min(max((t - self.start) / span, 0.0), 1.0)
        return round(frac * max(self.size.width - 1, 0))

    def render(self) -> Text:
        width = self.size.width
        if width <= 0:
            return Text("")
        knob = self.column_of(self.position)
        text = Text(no_wrap=True)
        text.append("━" * knob, "bold magenta")
        text.append("●", "bold white")
        text.append("─" * max(width - knob - 1, 0), "dim")
        return text

    # --- input ------------------------------------------------------------------------------

    def _seek(self, t: float) -> None:
        self.post_message(self.Seek(self, min(max(t, self.start), self.end)))

    def on_mouse_down(self, event: events.MouseDown) -> None:
        self._dragging = True
        self.capture_mouse()
        self._seek(self.time_at(event.x))
        event.stop()

    def on_mouse_move(self, event: events.MouseMove) -> None:
        if self._dragging:
            offset = event.get_content_offset_capture(self)
            self._seek(self.time_at(offset.x))

    def on_mouse_up(self, event: events.MouseUp) -> None:
        if self._dragging:
            self._dragging = False
            self.release_mouse()

    def action_nudge(self, seconds: float) -> None:
        self._seek(self.position + seconds)

    def action_jump(self, frac: float) -> None:
        self._seek(self.start + frac * (self.end - self.start))
