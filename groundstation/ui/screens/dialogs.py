"""Dialogs: help (every key, generated from the key map) and opening a recording."""

from __future__ import annotations

import os
from pathlib import Path
from typing import ClassVar

from rich.table import Table
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Input, Label, OptionList, Static
from textual.widgets.option_list import Option

from groundstation.ui.formatting import fmt_bytes
from groundstation.ui.keys import ESTOP_LABEL, HELP, OPEN_REPLAY, QUIT, RECORD, SCALE_CAL, SCREENS

HELP_SECTIONS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("Everywhere", (
        (f"{ESTOP_LABEL} or !", "EMERGENCY STOP (works on every screen, even while typing)"),
        (f"{HELP} or ?", "this help"),
        *((key, f"{title} screen") for key, title in SCREENS.values()),
        (RECORD, "start / stop recording into logs/"),
        (OPEN_REPLAY, "open a recording for replay"),
        ("ctrl+p", "command palette: every action by name"),
        (QUIT, "quit (finishes the recording)"),
    )),
    ("Dashboard", (
        ("1 2 3", "straight / turn / polygon form"),
        ("tab", "into the form fields; enter sends; escape leaves a field"),
        ("s", "stop (ramps down, ends the move)"),
        ("c", "calibrate the gyro (robot at rest, 2 s)"),
        (SCALE_CAL, "calibrate the gyro scale (full turns, then the end heading error)"),
        ("g", "gyro on / off (gyro_enabled)"),
        ("x", "clear a latched emergency stop"),
        ("z", "zero the pose (at rest)"),
        ("[ ]", "shorter / longer time window"),
    )),
    ("Parameters", (
        ("↑ ↓, enter or e", "choose a parameter, edit it; enter applies"),
        ("ctrl+g", "read all parameters again"),
    )),
    ("Link", (("ctrl+l", "reconnect"),)),
    ("Replay", (
        ("p", "play / pause"),
        (". ,", "step one telemetry sample forward / back"),
        ("+ -", "faster / slower (0.1x … 10x)"),
        ("← → (shift)", "seek 1 s (10 s); click or drag the seek bar"),
        ("home end", "start / end"),
        ("t", "go to a time"),
    )),
)


class HelpScreen(ModalScreen[None]):
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll {
        width: 86; max-width: 95%; height: 90%; padding: 0 1;
        background: $panel; border: round $accent;
    }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape,f1,q,question_mark", "dismiss", "Close"),
    ]

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Static(Text.assemble(("Gyrobot ground station", "bold"),
                                       ("  keys (also in the footer and the command palette: "
                                        "ctrl+p)", "dim")))
            yield Static(self._content())

    @staticmethod
    def _content() -> Table:
        table = Table(box=None, show_header=False, expand=True, pad_edge=False)
        table.add_column(style="bold cyan", no_wrap=True)
        table.add_column()
        for i, (title, rows) in enumerate(HELP_SECTIONS):
            if i:
                table.add_row("", "")
            table.add_row(Text(title, style="bold underline"), "")
            for key, what in rows:
                style = "bold white on red" if "EMERGENCY" in what else ""
                table.add_row(key, Text(what, style=style))
        return table

    def action_dismiss(self) -> None:
        self.dismiss(None)


def list_recordings(directory: Path) -> list[Path]:
    """MCAP files under ``directory``, newest first."""
    try:
        files = [p for p in directory.glob("*.mcap") if p.is_file()]
    except OSError:
        return []
    return sorted(files, key=lambda p: p.stat().st_mtime, reverse=True)


class OpenRecordingScreen(ModalScreen[Path | None]):
    """Pick a recording from the log directory, or type a path."""

    DEFAULT_CSS = """
    OpenRecordingScreen { align: center middle; }
    OpenRecordingScreen > Vertical {
        width: 80; max-width: 95%; height: auto; max-height: 90%; padding: 0 1;
        background: $panel; border: round $accent;
    }
    OpenRecordingScreen OptionList { height: auto; max-height: 14; }
    OpenRecordingScreen #open-error { color: $error; height: auto; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, directory: Path) -> None:
        super().__init__()
        self.directory = directory
        self.files = list_recordings(directory)

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(f"Open a recording ({self.directory}/, newest first)")
            options = [Option(f"{p.name}  {fmt_bytes(p.stat().st_size)}", id=str(i))
                       for i, p in enumerate(self.files)]
            yield OptionList(*options, id="open-list")
            yield Input(placeholder="or type a path and press enter", id="open-path",
                        compact=True)
            yield Static("" if self.files else "no recordings yet (ctrl+r records)",
                         id="open-error")

    def on_mount(self) -> None:
        if self.files:
            self.query_one(OptionList).focus()
        else:
            self.query_one(Input).focus()

    @on(OptionList.OptionSelected)
    def _picked(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(self.files[int(event.option.id or 0)])

    @on(Input.Submitted)
    def _typed(self, event: Input.Submitted) -> None:
        path = Path(os.path.expanduser(event.value.strip()))
        if not path.is_file():
            self.query_one("#open-error", Static).update(f"{path}: no such file")
            return
        self.dismiss(path)

    def action_cancel(self) -> None:
        self.dismiss(None)
