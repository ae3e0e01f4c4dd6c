"""The event log: acknowledgements, refusals, device EVENTs, failsafe, link lost and recovered.

The entries live in one :class:`EventLogModel` owned by the app; every :class:`EventLogView`
(the dashboard's short one, the full one on the log screen) shows the same list, catching up on
mount so a screen created late misses nothing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from rich.text import Text
from textual.geometry import Size
from textual.widgets import RichLog

from groundstation.store import LogEntry
from groundstation.ui.formatting import fmt_clock, fmt_duration
from protocol import Severity

SEVERITY_STYLE: dict[Severity, tuple[str, str]] = {
    Severity.DEBUG: ("debug", "dim"),
    Severity.INFO: ("info ", "green"),
    Severity.WARNING: ("WARN ", "bold yellow"),
    Severity.ERROR: ("ERROR", "bold red"),
}


def entry_text(entry: LogEntry) -> Text:
    label, style = SEVERITY_STYLE.get(entry.severity, ("info ", ""))
    text = Text(no_wrap=False)
    text.append(fmt_clock(entry.host_time), "dim")
    if entry.device_time_s is not None:
        text.append(f" {fmt_duration(entry.device_time_s):>7}", "dim")
    else:
        text.append(" " * 8)
    text.append(f" {label} ", style)
    text.append(f"{entry.source:<7} ", "cyan")
    text.append(entry.text, "bold" if entry.severity >= Severity.WARNING else "")
    return text


class EventLogModel:
    """The bounded list of entries, and the views that show them."""

    def __init__(self, maxlen: int = 5000) -> None:
        self.entries: deque[LogEntry] = deque(maxlen=maxlen)
        self._listeners: list[Callable[[LogEntry], None]] = []

    def add(self, entry: LogEntry) -> None:
        self.entries.append(entry)
        for fn in list(self._listeners):
            fn(entry)

    def subscribe(self, fn: Callable[[LogEntry], None]) -> None:
        self._listeners.append(fn)

    def unsubscribe(self, fn: Callable[[LogEntry], None]) -> None:
        if fn in self._listeners:
            self._listeners.remove(fn)


class EventLogView(RichLog):
    """A scrolling view of an :class:`EventLogModel` (or of fixed entries, for replay)."""

    DEFAULT_CSS = """
    EventLogView { background: $surface; scrollbar-size-vertical: 1; }
    """

    def __init__(self, model: EventLogModel | None = None, *, id: str | None = None,  # noqa: A002
                 classes: str | None = None) -> None:
        super().__init__(max_lines=2000, wrap=True, markup=False, highlight=False, min_width=20,
                         auto_scroll=True, id=id, classes=classes)
        self.model = model
        self.can_focus = False

    _laid_out: tuple[Size, Size, Size, Size] | None = None

    def _size_updated(self, size: Size, virtual_size: Size, container_size: Size,
                      layout: bool = True) -> bool:
        # Textual's ScrollView compares the container size a layout pass gives it with its own,
        # which leaves out the scrollbar's gutter: never equal with a scrollbar shown, so every
        # layout pass (each screen switch) repainted the scrollbar and sent a Resize. The same
        # sizes as the last pass and the same lines (a write changes the virtual size, and
        # updates the scrollbar itself): nothing to update.
        if (size, virtual_size, container_size, self.virtual_size) == self._laid_out:
            return False
        changed = super()._size_updated(size, virtual_size, container_size, layout)
        self._laid_out = (size, virtual_size, container_size, self.virtual_size)
        return changed

    def on_mount(self) -> None:
        if self.model is not None:
            for entry in self.model.entries:
                self.write(entry_text(entry))
            self.model.subscribe(self._append)

    def on_unmount(self) -> None:
        if self.model is not None:
            self.model.unsubscribe(self._append)

    def _append(self, entry: LogEntry) -> None:
        self.write(entry_text(entry))

    def write_entry(self, entry: LogEntry) -> None:
        self.write(entry_text(entry))

    def show_entries(self, entries: list[LogEntry]) -> None:
        """Replace the content with ``entries`` (replay: the events up to the position)."""
        self.clear()
        for entry in entries:
            self.write(entry_text(entry))
