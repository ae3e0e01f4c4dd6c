"""The gyro scale calibration dialog: the UI's ``groundstation calibrate scale``.

Three steps: the operator picks the turns and the speed; a worker runs the null calibration
and the turns (:func:`groundstation.moves.scale_turns`, through the backend) while the dialog
shows their progress and the UI stays live (Stop here, the emergency stop everywhere); then the
operator gives the end heading error, the dialog shows the old and the new ``gyro_scale``
(:func:`groundstation.moves.scale_from`) and writes it only when the operator confirms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, ClassVar, cast

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.screen import ModalScreen
from textual.widgets import Button, Label, Static

from groundstation.moves import SCALE_SPEED_M_S, SCALE_TURNS, ScaleTurns, scale_from
from groundstation.ui.validation import SpeedLimits
from groundstation.ui.widgets.command_panel import FieldInput
from protocol import PARAMS_BY_NAME, Severity
from protocol.procedures import DEFAULT_CALIBRATION_S
from protocol.scalecal import MAX_TURNS, ScaleCalibrationError

if TYPE_CHECKING:
    from groundstation.ui.app import GroundStationApp

GYRO_SCALE = PARAMS_BY_NAME["gyro_scale"]
#: The CLI's question, word for word (groundstation/cli/device.py), so both read the same.
QUESTION = "how far did the heading end from the start heading (deg, CCW positive)?"


@dataclass
class ScaleProgress(Message):
    fraction: float
    text: str


@dataclass
class ScaleMeasured(Message):
    measured: ScaleTurns


@dataclass
class ScaleFailed(Message):
    reason: str


def parse_turns(text: str) -> int:
    """The dialog's number of full turns; ValueError says why not (0 turns measure nothing)."""
    try:
        number = float(text.strip())
    except ValueError:
        raise ValueError(f"turns {text.strip()!r} is not a number") from None
    if not math.isfinite(number) or number != int(number) or number == 0 \
            or abs(number) > MAX_TURNS:
        raise ValueError(f"turns {text.strip()!r}: give -{MAX_TURNS}..-1 or 1..{MAX_TURNS} "
                         "full turns (negative: clockwise)")
    return int(number)


def parse_speed(text: str, limits: SpeedLimits) -> float:
    """The wheel speed of the turns in m/s, inside the device's min_speed..max_speed."""
    try:
        speed = float(text.strip())
    except ValueError:
        raise ValueError(f"speed {text.strip()!r} is not a number") from None
    lo, hi = limits.min_mm_s / 1000.0, limits.max_mm_s / 1000.0
    if not math.isfinite(speed) or not lo <= speed <= hi:
        raise ValueError(f"speed {text.strip()} m/s is outside {lo:g} … {hi:g} m/s "
                         f"(min_speed / max_speed)")
    return speed


def parse_end_error(text: str) -> float:
    """The operator's end heading error in degrees (the range is checked by scale_from)."""
    try:
        value = float(text.strip())
    except ValueError:
        raise ScaleCalibrationError(f"{text.strip()!r} is not a number of degrees") from None
    if not math.isfinite(value):
        raise ScaleCalibrationError(f"{text.strip()!r} is not a number of degrees")
    return value


def _ppm(raw: int) -> str:
    return f"{raw} ppm ({raw / 1e6:.6f})"


class ScaleCalibrationScreen(ModalScreen[int | None]):
    """Dismissed with the gyro_scale sent to the device, or None when nothing was written."""

    DEFAULT_CSS = """
    ScaleCalibrationScreen { align: center middle; }
    ScaleCalibrationScreen > Vertical {
        width: 72; max-width: 95%; height: auto; padding: 0 1;
        background: $panel; border: round $accent;
    }
    ScaleCalibrationScreen .row { height: 1; }
    ScaleCalibrationScreen .row Label { width: 14; }
    ScaleCalibrationScreen .row FieldInput { width: 12; }
    ScaleCalibrationScreen .row .unit { width: 1fr; color: $text-muted; padding-left: 1; }
    ScaleCalibrationScreen .buttons { height: 1; margin-top: 1; }
    ScaleCalibrationScreen .buttons Button { width: 1fr; min-width: 8; margin-right: 1; }
    ScaleCalibrationScreen #scale-status { height: auto; }
    ScaleCalibrationScreen #scale-error { height: auto; color: $error; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "cancel", "Cancel"),
        Binding("s", "stop", "Stop", show=False),
    ]

    def __init__(self, limits: SpeedLimits, *, truth: bool,
                 calibrate_s: float = DEFAULT_CALIBRATION_S) -> None:
        super().__init__()
        self.limits = limits
        self.truth = truth  # the device is an emulator sending SIM_TRUTH
        self.calibrate_s = calibrate_s
        #: "setup", "running", "answer", "confirm", "done"
        self.step = "setup"
        self.measured: ScaleTurns | None = None
        self.new_ppm: int | None = None
        self.refusal = ""

    @property
    def gs(self) -> GroundStationApp:
        return cast("GroundStationApp", self.app)

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label("Gyro scale calibration", classes="title")
            yield Static(f"Null at rest ({self.calibrate_s:g} s), then full turns on the spot "
                         "by the gyro; you then say how far the heading ended from the start "
                         "heading, and the new gyro_scale is written when you confirm.",
                         id="scale-intro")
            with Horizontal(classes="row"):
                yield Label("Full turns")
                yield FieldInput(str(SCALE_TURNS), id="scale-turns")
                yield Label(f"±1…{MAX_TURNS} (negative: clockwise)", classes="unit")
            with Horizontal(classes="row"):
                yield Label("Speed")
                yield FieldInput(f"{SCALE_SPEED_M_S:g}", id="scale-speed")
                yield Label("m/s", classes="unit")
            with Horizontal(classes="row", id="scale-answer-row"):
                yield Label("End error")
                yield FieldInput("", id="scale-answer")
                yield Label("deg, counter-clockwise positive  ⏎", classes="unit")
            yield Static("", id="scale-status")
            yield Static("", id="scale-error")
            with Horizontal(classes="buttons"):
                yield Button("Start ⏎", id="scale-start", variant="primary", compact=True)
                yield Button("Truth (sim)", id="scale-truth", compact=True)
                yield Button("Write ⏎", id="scale-write", variant="primary", compact=True)
                yield Button("Stop s", id="scale-stop", variant="warning", compact=True)
                yield Button("Cancel esc", id="scale-cancel", compact=True)

    def on_mount(self) -> None:
        self._show_step()
        self.query_one("#scale-error").display = False
        self.query_one("#scale-turns", FieldInput).focus()

    # --- steps --------------------------------------------------------------------------------

    def _show_step(self) -> None:
        step = self.step
        self.query_one("#scale-turns", FieldInput).disabled = step != "setup"
        self.query_one("#scale-speed", FieldInput).disabled = step != "setup"
        self.query_one("#scale-answer-row").display = step in ("answer", "confirm")
        self.query_one("#scale-answer", FieldInput).disabled = step != "answer"
        self.query_one("#scale-start").display = step == "setup"
        has_truth = (self.truth and self.measured is not None
                     and self.measured.truth_error_deg is not None)
        self.query_one("#scale-truth").display = step == "answer" and has_truth
        self.query_one("#scale-write").display = step == "confirm"
        self.query_one("#scale-stop").display = step == "running"
        self.query_one("#scale-cancel").display = step != "running"

    def _set_status(self, text: str) -> None:
        self.query_one("#scale-status", Static).update(text)

    def _refuse(self, reason: str) -> None:
        self.refusal = reason
        error = self.query_one("#scale-error", Static)
        error.update(f"✖ {reason}" if reason else "")
        error.display = bool(reason)

    def _start(self) -> None:
        try:
            turns = parse_turns(self.query_one("#scale-turns", FieldInput).value)
            speed = parse_speed(self.query_one("#scale-speed", FieldInput).value, self.limits)
        except ValueError as exc:
            self._refuse(str(exc))
            return
        if self.gs.backend is None or not self.gs.connected:
            self._refuse("no link: connect first (F3)")
            return
        self._refuse("")
        self.step = "running"
        self._show_step()
        self.set_focus(None)
        way = "counter-clockwise" if turns > 0 else "clockwise"
        self._set_status(f"▶ null {self.calibrate_s:g} s, then {abs(turns)} turn(s) {way} at "
                         f"{speed:g} m/s")
        self.gs.log_ui(Severity.INFO, "command", f"scale calibration: {turns} turn(s) at "
                                                  f"{speed:g} m/s")
        self.gs.procedure_running("scale calibration")
        self.run_worker(partial(self._turns_worker, turns, speed), thread=True,
                        exit_on_error=False, group="scale-calibration", name="scale turns")

    def _turns_worker(self, turns: int, speed: float) -> None:
        backend = self.gs.backend
        assert backend is not None

        def progress(fraction: float, text: str) -> None:
            self.post_message(ScaleProgress(fraction, text))

        try:
            measured = backend.scale_turns(turns, speed, self.calibrate_s, progress)
        except Exception as exc:  # a worker's top level: every failure must reach the operator
            self.post_message(ScaleFailed(str(exc) or repr(exc)))
            return
        self.post_message(ScaleMeasured(measured))

    @on(ScaleProgress)
    def _progress(self, message: ScaleProgress) -> None:
        if self.step == "running":
            self._set_status(f"▶ {message.text.strip()}")

    @on(ScaleFailed)
    def _failed(self, message: ScaleFailed) -> None:
        self.gs.procedure_running(None)
        self.step = "setup"
        self._show_step()
        self._set_status("")
        self._refuse(f"{message.reason}; gyro_scale not changed")
        self.gs.log_ui(Severity.WARNING, "command",
                        f"scale calibration: {message.reason}; gyro_scale not changed")

    @on(ScaleMeasured)
    def _measured(self, message: ScaleMeasured) -> None:
        self.gs.procedure_running(None)
        m = self.measured = message.measured
        self.step = "answer"
        self._show_step()
        self._set_status(f"The gyro says {m.estimated_deg:.2f} deg over {m.turns} turn(s); "
                         f"{QUESTION}\n(gyro_scale now {_ppm(m.old_ppm)})")
        answer = self.query_one("#scale-answer", FieldInput)
        answer.focus()

    def _answer(self) -> None:
        m = self.measured
        assert m is not None
        text = self.query_one("#scale-answer", FieldInput).value
        try:
            error = parse_end_error(text)
            new = scale_from(m, error)
        except ScaleCalibrationError as exc:
            self._refuse(str(exc))
            answer = self.query_one("#scale-answer", FieldInput)
            answer.focus()
            answer.select_all()
            return
        self._refuse("")
        self.new_ppm = new
        self.step = "confirm"
        self._show_step()
        self._set_status(f"The gyro said {m.estimated_deg:.2f} deg, the heading ended "
                         f"{error:+.2f} deg off:\ngyro_scale {_ppm(m.old_ppm)} → {_ppm(new)}"
                         "\nWrite it to the device?")
        self.query_one("#scale-write", Button).focus()

    def _write(self) -> None:
        new = self.new_ppm
        assert new is not None
        self.step = "done"
        self.gs.set_param(GYRO_SCALE.param_id, new, GYRO_SCALE.name)
        self.dismiss(new)

    # --- events -------------------------------------------------------------------------------

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        event.stop()
        bid = event.button.id
        if bid == "scale-start" and self.step == "setup":
            self._start()
        elif bid == "scale-truth" and self.measured is not None:
            error = self.measured.truth_error_deg
            if error is not None:
                self.query_one("#scale-answer", FieldInput).value = f"{error:.3f}"
                self._answer()
        elif bid == "scale-write" and self.step == "confirm":
            self._write()
        elif bid == "scale-stop":
            self.action_stop()
        elif bid == "scale-cancel":
            self.action_cancel()

    @on(FieldInput.Submitted)
    def _submitted(self, event: FieldInput.Submitted) -> None:
        event.stop()
        if self.step == "setup":
            self._start()
        elif self.step == "answer":
            self._answer()

    def action_stop(self) -> None:
        if self.step == "running":
            self.gs.action_stop()

    def action_cancel(self) -> None:
        if self.step == "running":  # the robot is turning: stop it; the worker ends the step
            self.gs.action_stop()
            return
        if self.step != "done":
            if self.measured is not None:
                self.gs.log_ui(Severity.INFO, "command",
                                "scale calibration cancelled: gyro_scale not changed")
            self.step = "done"
            self.dismiss(None)
