"""The replay screen: a recording played into the same plots as the live dashboard, with pause,
speeds from 0.1x to 10x, single steps, a seek bar and a go-to-time dialog."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import ClassVar

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Input, Label, Static

from groundstation.recording.clock import ReplayClock
from groundstation.ui.backend import LinkSnapshot
from groundstation.ui.formatting import fmt_duration
from groundstation.ui.replay_player import ReplayPlayer
from groundstation.ui.screens.base import GsScreen, PlotsBody
from groundstation.ui.widgets.event_log import EventLogView
from groundstation.ui.widgets.plots import PathPlot, TimePlots
from groundstation.ui.widgets.seek_bar import SEEK_BINDINGS, SeekBar
from groundstation.ui.widgets.stable_footer import StableFooter
from groundstation.ui.widgets.status_bar import StatusBar

SPAN_S = 20.0
PATH_HISTORY_S = 60.0


def parse_time(text: str) -> float | None:
    """'12.5', '1:05', '1:05.5' -> seconds; None if it is not a time."""
    text = text.strip()
    m = re.fullmatch(r"(?:(\d+):)?(\d+(?:\.\d*)?)", text)
    if not m:
        return None
    minutes = int(m.group(1)) if m.group(1) else 0
    return minutes * 60 + float(m.group(2))


class GotoTimeScreen(ModalScreen[float | None]):
    """Ask for a time in the recording (seconds from its start, or m:ss)."""

    DEFAULT_CSS = """
    GotoTimeScreen { align: center middle; }
    GotoTimeScreen > Vertical {
        width: 44; height: auto; padding: 1 2; background: $panel; border: round $accent;
    }
    GotoTimeScreen #goto-error { color: $error; height: auto; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, duration: float) -> None:
        super().__init__()
        self.duration = duration

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(f"Go to time (0 … {fmt_duration(self.duration)}, s or m:ss)")
            yield Input(id="goto-time", placeholder="e.g. 12.5 or 1:05", compact=True,
                        restrict=r"[0-9:.]*")
            yield Static(id="goto-error")

    @on(Input.Submitted)
    def _submitted(self, event: Input.Submitted) -> None:
        t = parse_time(event.value)
        if t is None or t > self.duration + 1e-9:
            self.query_one("#goto-error", Static).update(
                f"not a time within 0 … {fmt_duration(self.duration)}")
            return
        self.dismiss(t)

    def action_cancel(self) -> None:
        self.dismiss(None)


class ReplayScreen(GsScreen):
    DEFAULT_CSS = """
    ReplayScreen #replay-log { height: 1fr; min-height: 3; }
    ReplayScreen #replay-info { height: auto; padding: 0 1; background: $surface; }
    ReplayScreen #transport { height: 2; background: $panel; }
    ReplayScreen #transport-text { height: 1; padding: 0 1; }
    ReplayScreen #empty { height: 1fr; content-align: center middle; color: $text-muted; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("p", "toggle", "Play/pause"),
        Binding("full_stop", "step(1)", "Step"),
        Binding("comma", "step(-1)", "Back", show=False),
        Binding("plus,equals_sign", "faster", "Faster"),
        Binding("minus", "slower", "Slower"),
        *SEEK_BINDINGS,
        Binding("t", "goto", "Go to"),
        Binding("ctrl+o", "app.open_replay", "Open"),
    ]

    def __init__(self) -> None:
        super().__init__(name="replay")
        self.player: ReplayPlayer | None = None
        self._shown_version: int | None = None
        self._shown_log = -1

    def compose(self) -> ComposeResult:
        yield StatusBar()
        yield PlotsBody(Static(id="replay-info"), EventLogView(None, id="replay-log"))
        with Vertical(id="transport"):
            yield SeekBar(id="seek")
            yield Static(id="transport-text")
        yield StableFooter()

    # --- loading ----------------------------------------------------------------------------

    def load(self, player: ReplayPlayer) -> None:
        self.player = player
        data = player.data
        bar = self.query_one(SeekBar)
        bar.start, bar.end, bar.position = data.start, data.end, data.start
        self._show_info()
        self._shown_version = None
        self._shown_log = -1
        self.refresh_view()

    def extended(self) -> None:
        """The player now holds the whole recording (its first part was shown)."""
        if self.player is None:
            return
        self.query_one(SeekBar).end = self.player.data.end
        self._show_info()
        self._shown_version = None
        self._shown_log = -1
        self.refresh_view()

    def _show_info(self) -> None:
        assert self.player is not None
        data = self.player.data
        info = Text()
        info.append(data.path.name, "bold")
        info.append(f"\n{data.device or 'unknown device'} · {data.frames} frames"
                    f" · {fmt_duration(data.duration)} device time"
                    f" · {fmt_duration(data.host_duration)} recorded (host clock)", "dim")
        if data.bad_frames:
            info.append(f" · {data.bad_frames} bad", "yellow")
        if data.note:
            info.append(f"\n⚠ {data.note}", "yellow")
        if not data.loaded:
            info.append("\nreading the rest of the file…", "dim")
        self.query_one("#replay-info", Static).update(info)

    # --- refresh ----------------------------------------------------------------------------

    def replay_clock_text(self) -> str:
        p = self.player
        if p is None:
            return "no recording (ctrl+o opens one)"
        c = p.clock
        state = "■" if c.at_end else ("⏸" if c.paused else "▶")
        return (f"{state} {c.speed:g}x  {fmt_duration(c.position - c.start)} / "
                f"{fmt_duration(c.end - c.start)}")

    def tick(self, snap: LinkSnapshot) -> None:
        bar = self.status_bar
        if bar is not None:
            bar.show(snap, replay=self.replay_clock_text())
        self.refresh_view()

    def refresh_view(self) -> None:
        p = self.player
        text = self.query_one("#transport-text", Static)
        if p is None:
            text.update(Text("no recording loaded: ctrl+o opens one from logs/", style="dim"))
            return
        p.poll()
        if p.version == self._shown_version:
            return
        self._shown_version = p.version
        pos = p.position
        c = p.clock
        self.query_one(SeekBar).position = pos
        line = Text()
        if c.at_end:
            line.append("■ at end ", "bold magenta")
        else:
            line.append("⏸ paused " if c.paused else "▶ playing", "bold magenta")
        line.append(f"  {c.speed:g}x  ", "bold")
        line.append(f"{fmt_duration(pos - c.start)} / {fmt_duration(c.end - c.start)}")
        line.append(f"  device t {pos:.2f} s", "dim")
        text.update(line, layout=False)
        xlim = (pos - SPAN_S, pos)
        self.query_one(TimePlots).show(p.window(*xlim), xlim)
        move = p.current_move()
        t0 = move.time_s - 0.5 if move is not None else pos - PATH_HISTORY_S
        self.query_one(PathPlot).show(p.window(t0, pos), move.intended if move else None)
        entries = p.log_until(pos)
        if len(entries) != self._shown_log:
            log = self.query_one(EventLogView)
            if len(entries) > self._shown_log >= 0:
                for e in entries[self._shown_log:]:
                    log.write_entry(e)
            else:
                log.show_entries(entries)
            self._shown_log = len(entries)

    # --- actions ----------------------------------------------------------------------------

    def _changed(self) -> None:
        self.refresh_view()
        bar = self.status_bar
        if bar is not None:
            bar.show(self.gs.snapshot, replay=self.replay_clock_text())

    def _clock_changed(self, change: Callable[[ReplayClock], object]) -> None:
        """Play, pause or change speed: the transport line shows the clock's new state."""
        if self.player is not None:
            change(self.player.clock)
            self._shown_version = None
            self._changed()

    def action_toggle(self) -> None:
        self._clock_changed(lambda clock: clock.toggle())

    def action_step(self, n: int) -> None:
        if self.player is not None:
            self.player.step(n)
            self._changed()

    def action_faster(self) -> None:
        self._clock_changed(lambda clock: clock.faster())

    def action_slower(self) -> None:
        self._clock_changed(lambda clock: clock.slower())

    def action_nudge(self, seconds: float) -> None:
        if self.player is not None:
            self.player.seek(self.player.position + seconds)
            self._changed()

    def action_jump(self, frac: float) -> None:
        if self.player is not None:
            c = self.player.clock
            self.player.seek(c.start + frac * (c.end - c.start))
            self._changed()

    def action_goto(self) -> None:
        if self.player is None:
            return
        c = self.player.clock

        def done(t: float | None) -> None:
            if t is not None and self.player is not None:
                self.player.seek(c.start + t)
                self._changed()

        self.app.push_screen(GotoTimeScreen(c.end - c.start), done)

    @on(SeekBar.Seek)
    def _seek(self, event: SeekBar.Seek) -> None:
        if self.player is not None:
            self.player.seek(event.time)
            self._changed()

