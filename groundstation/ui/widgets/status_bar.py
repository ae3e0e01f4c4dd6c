"""The one-line status bar at the top of every screen: link health, robot state, recording,
device identity and the emergency-stop key, readable at a glance."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Static

from groundstation.ui.backend import Health, LinkSnapshot
from groundstation.ui.formatting import fmt_bytes, fmt_duration
from groundstation.ui.keys import ESTOP_LABEL
from protocol import MoveState, StatusFlags

HEALTH_STYLE: dict[Health, tuple[str, str]] = {
    Health.IDLE: ("○ IDLE", "dim"),
    Health.CONNECTING: ("◌ CONNECTING", "bold cyan"),
    Health.OK: ("● LINK OK", "bold green"),
    Health.DEGRADED: ("◐ DEGRADED", "bold black on yellow"),
    Health.LOST: ("✖ LINK LOST", "bold white on red"),
    Health.FAILED: ("✖ NO LINK", "bold white on red"),
    Health.CLOSED: ("○ CLOSED", "dim"),
}

STATE_STYLE: dict[MoveState, str] = {
    MoveState.IDLE: "bold",
    MoveState.CALIBRATING: "bold cyan",
    MoveState.STRAIGHT: "bold yellow",
    MoveState.TURN: "bold yellow",
    MoveState.POLYGON: "bold yellow",
    MoveState.STOPPING: "bold yellow",
    MoveState.ESTOP: "bold white on red",
    MoveState.FAILSAFE: "bold white on dark_orange3",
}


def status_text(snap: LinkSnapshot, *, replay: str = "", wide: bool = False,
                loading: str = "") -> Text:
    """The left part of the bar for ``snap`` (``replay`` replaces the live clock when set;
    ``wide``: there is room for the recording's file name; ``loading``: a recording being
    opened, with its progress)."""
    text = Text(no_wrap=True, overflow="ellipsis")
    label, style = HEALTH_STYLE[snap.health]
    text.append(f" {label} ", style)
    sep = (" │ ", "dim")
    if snap.state is not None:
        text.append(*sep)
        text.append(snap.state.name, STATE_STYLE.get(snap.state, "bold"))
        flags = snap.flags
        text.append(" gyro" if flags & StatusFlags.GYRO_ENABLED else " enc-only",
                    "green" if flags & StatusFlags.GYRO_ENABLED else "yellow")
        text.append(" cal" if flags & StatusFlags.CALIBRATED else " UNCAL",
                    "green" if flags & StatusFlags.CALIBRATED else "bold yellow")
    if snap.recording is not None and snap.recording.active:
        text.append(*sep)
        text.append("● REC ", "bold red")
        text.append(fmt_bytes(snap.recording.size_bytes))
        if wide:
            text.append(f" {snap.recording.path.name}", "dim")
    if loading:
        text.append(*sep)
        text.append(f"⧗ {loading}", "bold magenta")
    if replay:
        text.append(*sep)
        text.append("▶ REPLAY ", "bold magenta")
        text.append(replay)
    elif snap.device_time_s is not None:
        text.append(*sep)
        text.append("t " + fmt_duration(snap.device_time_s), "")
    ident = snap.identity
    if ident is not None:
        text.append(*sep)
        text.append(f"{ident.firmware} {ident.version}", "bold")
        text.append(f" proto {ident.proto}", "dim")
        if ident.is_emulator:
            text.append(" (emulator)", "dim")
        if ident.warning:
            text.append(f" ⚠ {ident.warning}", "yellow")
    if snap.reason and snap.health in (Health.LOST, Health.FAILED, Health.DEGRADED):
        text.append(*sep)
        text.append(snap.reason, "red")
    return text


class StatusBar(Horizontal):
    """Status on the left, the emergency-stop key on the right."""

    DEFAULT_CSS = """
    StatusBar {
        height: 1;
        dock: top;
        background: $panel;
    }
    StatusBar > #status-left { width: 1fr; height: 1; }
    StatusBar > #status-estop {
        width: auto;
        height: 1;
        background: $error;
        color: $text;
        text-style: bold;
        padding: 0 1;
    }
    """

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self._shown: tuple[str, int] | None = None
        self._inputs: tuple[object, ...] | None = None

    def compose(self) -> ComposeResult:
        yield Static(id="status-left")
        yield Static(f"{ESTOP_LABEL}: E-STOP", id="status-estop")

    def show(self, snap: LinkSnapshot, *, replay: str = "") -> None:
        wide = self.size.width >= 150
        loading = getattr(self.app, "replay_loading", "")
        # what status_text reads, as it shows it: the same inputs make the same bar, so the
        # text is not rebuilt on every tick (a clock at 0.1 s changes it at most every tick)
        rec = snap.recording
        inputs = (snap.health, snap.state, snap.flags, replay, wide, loading,
                  fmt_duration(snap.device_time_s) if snap.device_time_s is not None else None,
                  (fmt_bytes(rec.size_bytes), rec.path.name) if rec and rec.active else None,
                  snap.identity, snap.reason)
        if inputs == self._inputs:
            return
        self._inputs = inputs
        text = status_text(snap, replay=replay, wide=wide, loading=loading)
        key = (text.plain, hash(tuple((s.start, s.end, str(s.style)) for s in text.spans)))
        if key != self._shown:  # repaint only on change: this runs at the UI's tick rate
            self._shown = key
            # fixed height: no layout pass (a layout pass re-renders every widget)
            self.query_one("#status-left", Static).update(text, layout=False)
