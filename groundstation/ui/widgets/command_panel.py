"""The command panel: straight / turn / polygon forms, the robot's other commands, and the
outcome of the last one (acknowledged, refused with its reason, or the move's result).

The panel only builds and validates messages; it posts :class:`CommandRequested` and the app
sends it (in a worker) and reports back through :meth:`CommandPanel.show_outcome`.
"""

from __future__ import annotations

from dataclasses import dataclass

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, Checkbox, ContentSwitcher, Input, Label, Static

from groundstation.ui.backend import CommandOutcome, MoveView
from groundstation.ui.keys import ESTOP_KEYS, SCALE_CAL
from groundstation.ui.validation import (
    FORMS,
    PLACEHOLDER_REQUEST_ID,
    Refusal,
    SpeedLimits,
    build_command,
    describe,
)
from protocol import CmdCalibrate, CmdClearEstop, CmdStop
from protocol import Message as ProtocolMessage

MOVE_KINDS = ("straight", "turn", "polygon")


@dataclass
class CommandRequested(Message):
    """The operator asked for ``command`` (validated); ``label`` describes it for the log."""

    command: ProtocolMessage
    label: str


@dataclass
class CommandRefusedLocally(Message):
    """A form value was refused before sending."""

    refusal: Refusal


class FieldInput(Input):
    """A compact numeric input that never swallows the emergency-stop keys."""

    DEFAULT_CSS = """
    FieldInput { width: 1fr; }
    FieldInput.-refused { background: $error 40%; }
    """

    def __init__(self, value: str, *, id: str) -> None:  # noqa: A002
        super().__init__(value, id=id, compact=True, restrict=r"[-+0-9.eE]*",
                         select_on_focus=True)

    def check_consume_key(self, key: str, character: str | None) -> bool:
        return key not in ESTOP_KEYS and super().check_consume_key(key, character)


class CommandPanel(Vertical):
    """Forms for the moves and buttons for the rest; keys are bound on the dashboard screen."""

    DEFAULT_CSS = """
    CommandPanel { height: auto; padding: 0 1; background: $surface; }
    CommandPanel > #kind-tabs { height: 1; }
    CommandPanel #kind-tabs Button {
        min-width: 4; width: auto; padding: 0; margin-right: 1;
    }
    CommandPanel #kind-tabs Button.-selected {
        background: $accent; color: $text; text-style: bold;
    }
    CommandPanel ContentSwitcher { height: auto; }
    CommandPanel .form { height: auto; }
    CommandPanel .row { height: 1; }
    CommandPanel .row Label { width: 9; }
    CommandPanel .row .unit { width: 4; color: $text-muted; padding-left: 1; }
    CommandPanel .checks { height: 1; }
    CommandPanel Checkbox { border: none; padding: 0; height: 1; width: 1fr; background: $surface; }
    CommandPanel .buttons { height: 1; margin-top: 0; }
    CommandPanel .buttons Button { min-width: 5; width: 1fr; }
    CommandPanel .buttons Button.tight { margin-left: 1; }
    CommandPanel .buttons Button.tight:first-child { margin-left: 0; }
    CommandPanel #outcome { height: 3; }
    """

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.limits = SpeedLimits()
        self._outcome_shown = ""
        # held, not queried: an outcome can arrive while the panel's children are still being
        # mounted or already removed (a screen being built or torn down), where a query fails
        self._outcome = Static(id="outcome")

    def compose(self) -> ComposeResult:
        with Horizontal(id="kind-tabs"):
            for i, kind in enumerate(MOVE_KINDS):
                # whole titles, no padding: "1 Straight 2 Turn 3 Polygon" fits the panel at
                # 80 columns (it was cut to "1 Straigh ... 3 P")
                tab = Button(f"{i + 1} {FORMS[kind].title}", id=f"tab-{kind}",
                             compact=True, classes="-selected" if i == 0 else "")
                tab.can_focus = False  # Tab goes straight to the fields; 1 2 3 pick the form
                # exactly the label's width: Button adds 2 cells to any auto width, and CSS
                # refuses "line-pad: 0" (the style attribute takes it)
                tab.styles.line_pad = 0
                tab.styles.width = len(tab.label.plain)
                yield tab
        with ContentSwitcher(initial="form-straight"):
            for kind in MOVE_KINDS:
                spec = FORMS[kind]
                with Vertical(id=f"form-{kind}", classes="form"):
                    numbers = [f for f in spec.fields if not f.boolean]
                    for f in numbers:
                        with Horizontal(classes="row"):
                            yield Label(f.label)
                            yield FieldInput(f.default, id=f"{kind}-{f.key}")
                            yield Label(f.unit, classes="unit")
                    checks = [f for f in spec.fields if f.boolean]
                    if checks:
                        with Horizontal(classes="checks"):
                            for f in checks:
                                yield Checkbox(f.label, f.default == "1", id=f"{kind}-{f.key}",
                                               compact=True)
        with Horizontal(classes="buttons"):
            yield Button("Send ⏎", id="send", variant="primary", compact=True)
            yield Button("Stop s", id="stop", variant="warning", compact=True)
        with Horizontal(classes="buttons"):
            for label, bid in (("Calib c", "calibrate"), (f"Scale {SCALE_CAL}", "calibrate-scale"),
                               ("Gyro g", "gyro"), ("Clr x", "clear-estop")):
                button = Button(label, id=bid, compact=True, classes="tight")
                # four in 30 cells at 80 columns: without the label's padding, a cell apart,
                # each keeps its key letter (CSS refuses "line-pad: 0", the style takes it)
                button.styles.line_pad = 0
                button.styles.min_width = len(label)
                yield button
        yield self._outcome

    # --- forms ------------------------------------------------------------------------------

    @property
    def kind(self) -> str:
        current = self.query_one(ContentSwitcher).current or "form-straight"
        return current.removeprefix("form-")

    def select(self, kind: str) -> None:
        self.query_one(ContentSwitcher).current = f"form-{kind}"
        for k in MOVE_KINDS:
            self.query_one(f"#tab-{k}", Button).set_class(k == kind, "-selected")

    def values(self, kind: str) -> dict[str, str | bool]:
        out: dict[str, str | bool] = {}
        for f in FORMS[kind].fields:
            widget = self.query_one(f"#{kind}-{f.key}")
            out[f.key] = widget.value if isinstance(widget, Input | Checkbox) else ""
        return out

    def set_value(self, kind: str, key: str, value: str) -> None:
        self.query_one(f"#{kind}-{key}", Input).value = value

    def build(self, kind: str | None = None) -> ProtocolMessage | Refusal:
        kind = kind or self.kind
        for f in FORMS[kind].fields:
            if not f.boolean:
                self.query_one(f"#{kind}-{f.key}", Input).remove_class("-refused")
        result = build_command(kind, self.values(kind), self.limits)
        if isinstance(result, Refusal):
            self.query_one(f"#{kind}-{result.field}", Input).add_class("-refused")
        return result

    def submit(self) -> None:
        """Validate the current form; post the command or the refusal.

        Sent: focus leaves the form, so the dashboard keys (s to stop) work at once while the
        robot moves. Refused: the offending field gets focus with its text selected.
        """
        result = self.build()
        if isinstance(result, Refusal):
            self.show_refusal(result)
            field = self.query_one(f"#{self.kind}-{result.field}", Input)
            field.focus()
            field.select_all()
            self.post_message(CommandRefusedLocally(result))
        else:
            self.screen.set_focus(None)
            self.post_message(CommandRequested(result, describe(result)))

    def calibrate_command(self) -> ProtocolMessage:
        return CmdCalibrate(request_id=PLACEHOLDER_REQUEST_ID, duration_ms=2000)

    # --- events -----------------------------------------------------------------------------

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        bid = event.button.id or ""
        event.stop()
        if bid.startswith("tab-"):
            self.select(bid.removeprefix("tab-"))
        elif bid == "send":
            self.submit()
        elif bid == "stop":
            self.post_message(CommandRequested(CmdStop(request_id=PLACEHOLDER_REQUEST_ID),
                                               "stop"))
        elif bid == "calibrate":
            self.post_message(CommandRequested(self.calibrate_command(), "calibrate 2 s"))
        elif bid == "clear-estop":
            self.post_message(CommandRequested(
                CmdClearEstop(request_id=PLACEHOLDER_REQUEST_ID), "clear e-stop"))
        elif bid == "gyro":
            self.app.run_action("toggle_gyro")
        elif bid == "calibrate-scale":
            self.app.run_action("calibrate_scale")

    @on(Input.Submitted)
    def _submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.submit()

    # --- feedback ---------------------------------------------------------------------------

    def _show(self, text: Text) -> None:
        if text.plain == self._outcome_shown:
            return
        self._outcome_shown = text.plain
        # fixed height: no layout pass (which would re-render every widget on the screen)
        self._outcome.update(text, layout=False)

    @property
    def outcome_text(self) -> str:
        return self._outcome_shown

    def show_refusal(self, refusal: Refusal) -> None:
        self._show(Text.assemble(("✖ not sent: ", "bold red"), (refusal.reason, "red")))

    def show_sending(self, label: str) -> None:
        self._show(Text.assemble(("→ ", "bold cyan"), label))

    def show_progress(self, label: str, move: MoveView | None, percent: int | None) -> None:
        text = Text.assemble(("▶ ", "bold yellow"), label)
        if move is not None:
            width = 12
            done = round(move.progress * width)
            text.append(f"\n{'█' * done}{'░' * (width - done)} {move.progress * 100:3.0f}%",
                        "yellow")
            if move.segments > 1:
                text.append(f" seg {move.segment + 1}/{move.segments}", "dim")
            text.append(f" {move.distance_m:.2f} m {move.angle_deg:+.1f}°", "dim")
        elif percent is not None:
            text.append(f" {percent}%", "yellow")
        self._show(text)

    def show_outcome(self, outcome: CommandOutcome) -> None:
        if outcome.ok:
            text = Text.assemble(("✔ ", "bold green"), outcome.text)
        else:
            text = Text.assemble(("✖ ", "bold red"), (outcome.text, "red"))
        self._show(text)

