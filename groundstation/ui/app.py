"""The ground station's terminal UI: :class:`GroundStationApp` and :func:`run_app`.

Threads: the link layer reads the port on its own threads; this app never blocks its event loop
on it. A timer (15 Hz) polls a cheap snapshot, the new log entries and the telemetry mirror, and
asks the visible screen to redraw what changed. Connecting, commands, parameters, recording and
loading a replay run in Textual thread workers that post their results back as messages. Any
error from the link ends up in the event log and a notification, never in a traceback.

Emergency stop: ``space`` (or ``!``) on every screen. :meth:`GroundStationApp.on_event` takes
the key before any widget or screen can, because a focused text field would otherwise swallow
printable keys even from a priority binding.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import shlex
import signal
import threading
import time
from collections.abc import Callable, Iterable
from functools import partial
from pathlib import Path
from typing import ClassVar, TypeVar

from textual import events, on, work
from textual.app import App, SystemCommand
from textual.binding import Binding, BindingType
from textual.command import CommandPalette
from textual.css.query import NoMatches
from textual.message import Message as TextualMessage
from textual.screen import Screen
from textual.widget import AwaitMount

from groundstation.errors import CommandRefused, GroundStationError
from groundstation.store import LogEntry
from groundstation.ui.backend import (
    Backend,
    CommandOutcome,
    Health,
    LinkSnapshot,
    ParamInfo,
)
from groundstation.ui.intended import IntendedPath, Pose, intended_path
from groundstation.ui.keys import ESTOP_KEYS, OPEN_REPLAY, RECORD, SCALE_CAL, SCREENS
from groundstation.ui.messages import (
    CommandFinished,
    CommandProgress,
    Connected,
    ConnectFailed,
    ParamRefused,
    ParamsLoaded,
    ParamUpdated,
    RecordingChanged,
    ReplayFailed,
    ReplayLoaded,
)
from groundstation.ui.replay_data import ReplayData, load_replay
from groundstation.ui.replay_player import ReplayPlayer
from groundstation.ui.screens.base import GsScreen
from groundstation.ui.screens.dashboard import DashboardScreen
from groundstation.ui.screens.dialogs import HelpScreen, OpenRecordingScreen
from groundstation.ui.screens.link import LinkScreen
from groundstation.ui.screens.log import LogScreen
from groundstation.ui.screens.params import DERIVING, ParamsScreen
from groundstation.ui.screens.replay import ReplayScreen
from groundstation.ui.screens.scalecal import ScaleCalibrationScreen
from groundstation.ui.series import TelemetrySource
from groundstation.ui.validation import PLACEHOLDER_REQUEST_ID, SpeedLimits
from groundstation.ui.widgets.command_panel import (
    CommandPanel,
    CommandRefusedLocally,
    CommandRequested,
    FieldInput,
)
from groundstation.ui.widgets.event_log import EventLogModel
from protocol import (
    PARAMS_BY_ID,
    CmdClearEstop,
    CmdEstop,
    CmdPolygon,
    CmdResetPose,
    CmdStop,
    CmdStraight,
    CmdTurn,
    Message,
    ResultCode,
    Severity,
    StatusFlags,
)
from protocol.heap import freeze_long_lived

REFRESH_HZ = 10.0
FIRST_PART_WAIT_S = 2.0  # the most the loading thread waits for the first part to show
MOVES = (CmdStraight, CmdTurn, CmdPolygon)
GYRO_PARAM = 8  # gyro_enabled (protocol/params.py)
_T = TypeVar("_T")


class GroundStationApp(App[int]):
    """The operator's UI over a :class:`~groundstation.ui.backend.Backend`."""

    TITLE = "Gyrobot ground station"
    MODES: ClassVar[dict[str, str | Callable[[], Screen]]] = {
        "dashboard": DashboardScreen,
        "link": LinkScreen,
        "params": ParamsScreen,
        "log": LogScreen,
        "replay": ReplayScreen,
    }
    DEFAULT_MODE = "dashboard"
    _resuming_built = False  # inside switch_mode to a screen built before (no delay_update)
    # Keys that move focus or act on the dashboard are *app* priority bindings: the app runs
    # them while it routes keys, so in a burst (a paste, tmux send-keys "Tab 2 Enter") the keys
    # after them already see the new focus. As screen bindings they would run later, in the
    # screen's queue, and the keys in between would go to the screen and be lost. Printable
    # ones are still filtered out while a text field has focus, so typing is unaffected.
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "estop", "E-STOP", priority=True, key_display="SPACE"),
        Binding("exclamation_mark", "estop", "E-STOP", priority=True, show=False),
        Binding("tab", "focus_move(1)", "Next field", priority=True, show=False),
        Binding("shift+tab", "focus_move(-1)", "Previous field", priority=True, show=False),
        Binding("escape", "leave_field", "Leave field", priority=True, show=False),
        Binding("s", "dash('stop')", "Stop", priority=True),
        Binding("c", "dash('calibrate')", "Calib", priority=True),
        # not in the footer: at 80 columns it would push "^r Rec" out; the panel's
        # "Scale k" button shows the key instead
        Binding(SCALE_CAL, "dash('calibrate_scale')", "Scale cal", priority=True,
                show=False),
        Binding("g", "dash('toggle_gyro')", "Gyro", priority=True),
        Binding("x", "dash('clear_estop')", "Clr E-stop", priority=True),
        Binding("z", "dash('reset_pose')", "Zero pose", priority=True, show=False),
        Binding("1", "dash('straight')", "Straight", priority=True, show=False),
        Binding("2", "dash('turn')", "Turn", priority=True, show=False),
        Binding("3", "dash('polygon')", "Polygon", priority=True, show=False),
        Binding("left_square_bracket", "dash('zoom_in')", "Zoom in", priority=True,
                show=False),
        Binding("right_square_bracket", "dash('zoom_out')", "Zoom out", priority=True,
                show=False),
        Binding("f1,question_mark", "help", "Help", key_display="F1"),
        *(Binding(key, f"show('{mode}')", title, show=False)
          for mode, (key, title) in SCREENS.items()),
        Binding(RECORD, "toggle_recording", "Rec", priority=True),
        Binding(OPEN_REPLAY, "open_replay", "Replay", show=False),
    ]

    def __init__(self, backend: Backend | None, *, log_dir: Path | str = "logs",
                 refresh_hz: float = REFRESH_HZ, replay: Path | str | None = None,
                 replay_clock: Callable[[], float] = time.monotonic,
                 wall_clock: Callable[[], float] = time.time, connect: bool = True) -> None:
        super().__init__()
        self.backend = backend
        self.log_dir = Path(log_dir)
        self.refresh_hz = refresh_hz
        self.replay_clock = replay_clock
        self.wall_clock = wall_clock
        self._auto_connect = connect
        self._initial_replay = Path(replay) if replay is not None else None
        self.log_model = EventLogModel()
        self.snapshot = LinkSnapshot(health=Health.IDLE if backend else Health.CLOSED,
                                     reason=backend.description if backend else "no link")
        self.live_source: TelemetrySource | None = None
        self.connected = False
        self.params: list[ParamInfo] = []
        self.speed_limits = SpeedLimits()
        self.intended: IntendedPath | None = None
        self.path_since: float | None = None
        self.views: dict[str, GsScreen] = {}
        self.replay_player: ReplayPlayer | None = None
        self._active_move: str | None = None
        self._last_health: Health | None = None
        self._reopen_attempts = 0  # automatic reopen attempts in the current outage
        self._toasts: dict[str, float] = {}  # text -> monotonic time it stops showing
        self._device_time_seen: float | None = None  # last device time while the link was up
        self._device_time_before_outage: float | None = None  # checked after a reconnect
        self._params_before_outage: list[ParamInfo] = []
        #: "opening s.mcap 42 %" while a recording loads (the status bar shows it)
        self.replay_loading = ""
        #: The recording (or its first part) the replay screen last drew: when the operator
        #: saw it (the open-time benchmark reads it).
        self.replay_drawn: ReplayData | None = None
        self._next_reopen = 0.0
        self._tick_errors = 0
        self.ticks = 0

    # --- lifecycle --------------------------------------------------------------------------

    def on_mount(self) -> None:
        freeze_long_lived()  # the app's widgets and imports: out of the link threads' pauses
        self.set_interval(1.0 / self.refresh_hz, self._tick, name="ui-tick")
        # A closed terminal (SIGHUP) or a kill (SIGTERM) must still end the link properly:
        # exit the app, and run_app's finally closes the link and stops the embedded emulator.
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGHUP, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                loop.add_signal_handler(sig, self.exit, 0)
        if self.backend is None:
            self.log_ui(Severity.INFO, "ui", "no link: replay only (ctrl+o opens a recording)")
        elif self._auto_connect:
            self.action_reconnect()
        if self._initial_replay is not None:
            self.open_replay(self._initial_replay)

    async def action_quit(self) -> None:
        """Quit: stop a running move, finish the recording, close the link, then exit.

        Closing the link first also ends the workers still waiting on a command (they get
        LinkClosed), which would otherwise keep the process alive until the move ended.
        """
        await self.shutdown_link()
        self.exit(0)

    async def shutdown_link(self) -> None:
        backend = self.backend
        if backend is None:
            return
        if self._active_move is not None and self.connected:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(asyncio.to_thread(
                    backend.execute, CmdStop(request_id=PLACEHOLDER_REQUEST_ID)), 1.0)
        with contextlib.suppress(Exception):
            await asyncio.wait_for(asyncio.to_thread(backend.close), 5.0)
        self.connected = False

    def on_unmount(self) -> None:
        with contextlib.suppress(Exception):
            loop = asyncio.get_running_loop()
            for sig in (signal.SIGHUP, signal.SIGTERM):
                loop.remove_signal_handler(sig)

    def log_ui(self, severity: Severity, source: str, text: str) -> None:
        """Add an entry of the UI's own (commands, refusals, recording) to the event log."""
        self.log_model.add(LogEntry(self.wall_clock(), severity, source, text,
                                    self.snapshot.device_time_s))

    def _report(self, text: str, *, severity: Severity = Severity.ERROR) -> None:
        self.log_ui(severity, "ui", text)
        self.toast(text, severity="error" if severity >= Severity.ERROR else "warning",
                   timeout=6)

    def toast(self, text: str, *, severity: str = "information", timeout: float = 5) -> None:
        """``notify`` once: the same text again while the first is still showing would only
        stack an identical toast over it (and over the plots)."""
        now = time.monotonic()
        if self._toasts.get(text, 0.0) > now:
            return
        self._toasts = {t: end for t, end in self._toasts.items() if end > now}
        self._toasts[text] = now + timeout
        self.notify(text, severity=severity, timeout=timeout)

    # --- the tick ---------------------------------------------------------------------------

    def _tick(self) -> None:
        self.ticks += 1
        backend = self.backend
        if backend is not None:
            try:
                if self.live_source is not None:
                    self.live_source.poll()
                snap = backend.snapshot()
                entries = backend.drain_log()
            except Exception as exc:  # the link must never take the UI down
                self._tick_errors += 1
                if self._tick_errors <= 3:
                    self._report(f"link error: {exc!r}")
                return
            self.snapshot = snap
            self._check_reboot(snap)
            for entry in entries:
                self.log_model.add(entry)
                if entry.source == "recording":  # a failed write: the operator must know
                    self.notify(entry.text, severity="warning", timeout=10)
            self._watch_health(snap)
            self._maybe_reopen(snap)
        for screen in self.screen_stack:
            if isinstance(screen, GsScreen) and screen.is_mounted:
                try:
                    screen.tick(self.snapshot)
                except NoMatches:
                    pass  # a screen being built or torn down: the next tick catches up
                except Exception as exc:  # a drawing bug must not take the UI down
                    self._tick_errors += 1
                    if self._tick_errors <= 3:
                        self._report(f"display error: {exc!r}")

    def _watch_health(self, snap: LinkSnapshot) -> None:
        last, self._last_health = self._last_health, snap.health
        if last is None or last == snap.health:
            return
        if snap.health in (Health.LOST, Health.FAILED) and self._device_time_seen is not None:
            if self._device_time_before_outage is None:
                self._params_before_outage = list(self.params)
            self._device_time_before_outage = self._device_time_seen
        if snap.health == Health.LOST:
            self.toast("Link lost: nothing valid for 500 ms (the robot enters failsafe)",
                       severity="error", timeout=6)
        elif snap.health == Health.FAILED and self._reopen_attempts <= 1:  # once per outage
            self.toast(f"Link failed: {snap.reason}", severity="error", timeout=8)
        elif snap.health == Health.OK and last == Health.LOST:
            self.toast("Link recovered", timeout=3)

    def _check_reboot(self, snap: LinkSnapshot) -> None:
        """After an outage, a device whose clock is behind where it was has rebooted: its gyro
        is uncalibrated and its parameters are back at their defaults. Say so once."""
        if snap.health not in (Health.OK, Health.DEGRADED) or snap.device_time_s is None:
            return
        before = self._device_time_before_outage
        self._device_time_seen = snap.device_time_s
        if before is None:
            return
        self._device_time_before_outage = None
        if snap.device_time_s >= before:
            return
        changed = [p for p in self._params_before_outage if not p.read_only
                   and (d := PARAMS_BY_ID.get(p.param_id)) is not None and p.value != d.default]
        text = ("device rebooted: parameters are at their defaults and the gyro is "
                f"uncalibrated (device clock {snap.device_time_s:.1f} s, {before:.1f} s before "
                "the outage)")
        if changed:
            text += "; set before: " + ", ".join(f"{p.name} {p.shown}" for p in changed)
        self.log_ui(Severity.WARNING, "link", text)
        self.toast("Device rebooted: parameters are at their defaults, gyro uncalibrated",
                   severity="warning", timeout=8)

    def _maybe_reopen(self, snap: LinkSnapshot) -> None:
        """A real port that failed (unplugged, or not there yet) is tried again every
        ``backend.reopen_s``, logged once per outage; ctrl+l still reconnects at once."""
        backend = self.backend
        if backend is None or not backend.reopen_s or snap.health != Health.FAILED:
            return
        interval = backend.reopen_s
        now = time.monotonic()
        if self._reopen_attempts == 0:
            self._next_reopen = now + interval
            self._reopen_attempts = 1
            self.log_ui(Severity.WARNING, "link", f"port failed: reopening {backend.description} "
                                                  f"every {interval:g} s (ctrl+l: now)")
            return
        if now < self._next_reopen:
            return
        self._next_reopen = now + interval
        self._reopen_attempts += 1
        self._connect_worker()

    def show_move_progress(self, panel: CommandPanel, snap: LinkSnapshot) -> None:
        if self._active_move is not None and snap.move is not None:
            panel.show_progress(self._active_move, snap.move, None)

    # --- connecting -------------------------------------------------------------------------

    def action_reconnect(self) -> None:
        if self.backend is None:
            return
        self.connected = False
        self._reopen_attempts = 0  # the operator's own attempt reports its outcome
        self.snapshot = LinkSnapshot(health=Health.CONNECTING, reason=self.backend.description)
        self.log_ui(Severity.INFO, "link", f"connecting: {self.backend.description}")
        self._connect_worker()

    @work(thread=True, exclusive=True, group="connect", exit_on_error=False)
    def _connect_worker(self) -> None:
        backend = self.backend
        assert backend is not None
        self._post_outcome(backend.connect, Connected, ConnectFailed, "unexpected error")

    def _post_outcome(self, job: Callable[[], _T], done: Callable[[_T], TextualMessage],
                      failed: Callable[[str], TextualMessage], context: str) -> None:
        """A worker's top level: post ``done(job())``, or ``failed(reason)`` when it raises (an
        unexpected error's reason starts with ``context``)."""
        try:
            result = job()
        except GroundStationError as exc:
            self.post_message(failed(str(exc)))
            return
        except Exception as exc:  # a worker's top level: every failure must reach the operator
            self.post_message(failed(f"{context}: {exc!r}"))
            return
        self.post_message(done(result))

    @on(Connected)
    def _connected(self, message: Connected) -> None:
        assert self.backend is not None
        self.connected = True
        self.live_source = self.backend.telemetry()
        ident = message.identity
        if self._reopen_attempts > 1:
            self.log_ui(Severity.INFO, "link", f"port reopened after {self._reopen_attempts - 1} "
                                               "attempt(s)")
        self._reopen_attempts = 0
        self.log_ui(Severity.INFO, "link", f"connected: {ident.firmware} {ident.version} on "
                                           f"{ident.port}, protocol {ident.proto}")
        if ident.warning:
            self._report(ident.warning, severity=Severity.WARNING)
        self.action_load_params()
        self._tick()

    @on(ConnectFailed)
    def _connect_failed(self, message: ConnectFailed) -> None:
        self.connected = False
        self.snapshot = LinkSnapshot(health=Health.FAILED, reason=message.reason)
        if self._reopen_attempts <= 1:  # automatic retries after the first stay quiet
            self._report(f"cannot connect: {message.reason} (F3, ctrl+l retries)")
        self._tick()

    # --- commands ---------------------------------------------------------------------------

    @on(CommandRequested)
    def _command_requested(self, message: CommandRequested) -> None:
        self.send_command(message.command, message.label)

    @on(CommandRefusedLocally)
    def _refused_locally(self, message: CommandRefusedLocally) -> None:
        self.log_ui(Severity.WARNING, "ui", f"not sent: {message.refusal}")
        self.notify(f"Not sent: {message.refusal.reason}", severity="warning", timeout=5)

    def _panel(self) -> CommandPanel | None:
        view = self.views.get("dashboard")
        if view is None:
            return None
        try:
            return view.query_one(CommandPanel)
        except NoMatches:  # the dashboard is being built or torn down
            return None

    def send_command(self, command: Message, label: str, *, group: str = "commands") -> bool:
        """Send ``command`` in a worker; False (and logged) when there is no link."""
        panel = self._panel()
        if self.backend is None or not self.connected:
            text = f"{label}: not sent, no link ({self.snapshot.reason or 'not connected'})"
            self.log_ui(Severity.ERROR, "command", text)
            self.notify(text, severity="error", timeout=5)
            if panel is not None:
                panel.show_outcome(CommandOutcome(command.DEF.name, False, text))
            return False
        if isinstance(command, MOVES):
            self._plan_path(command)
            self._active_move = label
        self.log_ui(Severity.INFO, "command", f"sending {label}")
        if panel is not None:
            panel.show_sending(label)
        self.run_worker(partial(self._command_worker, command, label), thread=True,
                        group=group, exit_on_error=False, name=f"cmd {label}")
        return True

    def _plan_path(self, command: Message) -> None:
        source = self.live_source
        t = source.latest_time() if source is not None else None
        if source is None or t is None:
            return
        tel = source.window(t - 1.0, t).telemetry
        if not len(tel):
            return
        pose = Pose(float(tel["x"][-1]), float(tel["y"][-1]), float(tel["theta"][-1]))
        self.intended = intended_path(command, pose)
        self.path_since = t

    def _command_worker(self, command: Message, label: str) -> None:
        backend = self.backend
        assert backend is not None

        def progress(code: ResultCode, percent: int) -> None:
            self.post_message(CommandProgress(label, code, percent))

        try:
            outcome = backend.execute(command, progress)
        except Exception as exc:  # the backend promises not to raise; be safe anyway
            outcome = CommandOutcome(command.DEF.name, False, f"{label}: {exc!r}")
        self.post_message(CommandFinished(command, label, outcome))

    @on(CommandProgress)
    def _command_progress(self, message: CommandProgress) -> None:
        if message.code == ResultCode.ACCEPTED:
            self.log_ui(Severity.INFO, "command", f"{message.label}: ACCEPTED")
        panel = self._panel()
        if panel is not None and message.label == self._active_move:
            panel.show_progress(message.label, self.snapshot.move, message.percent)

    @on(CommandFinished)
    def _command_finished(self, message: CommandFinished) -> None:
        outcome = message.outcome
        if message.label == self._active_move:
            self._active_move = None
        text = f"{message.label}: {outcome.text.split(': ', 1)[-1]}"
        if outcome.field is not None:
            text += f" [field {outcome.field}]"
        if outcome.ok:
            self.log_ui(Severity.INFO, "command", text)
        else:
            self.log_ui(Severity.WARNING, "command", text)
            self.notify(text, severity="warning", timeout=5)
        panel = self._panel()
        if panel is not None:
            panel.show_outcome(CommandOutcome(outcome.command, outcome.ok, text, outcome.result,
                                              outcome.request_id, outcome.field,
                                              outcome.detail, outcome.move_result))

    # --- actions: the robot -----------------------------------------------------------------

    async def on_event(self, event: events.Event) -> None:
        # The emergency stop outranks everything, including a focused text field.
        if isinstance(event, events.Key) and event.key in ESTOP_KEYS:
            event.stop()
            event.prevent_default()
            self.action_estop()
            return
        await super().on_event(event)

    def action_estop(self) -> None:
        self.log_ui(Severity.WARNING, "ui", "EMERGENCY STOP pressed")
        if self.send_command(CmdEstop(request_id=PLACEHOLDER_REQUEST_ID), "EMERGENCY STOP",
                             group="estop"):
            self.notify("EMERGENCY STOP sent (x clears it)", severity="error", timeout=4)

    def action_stop(self) -> None:
        self.send_command(CmdStop(request_id=PLACEHOLDER_REQUEST_ID), "stop", group="stop")

    def action_calibrate(self) -> None:
        panel = self._panel()
        cmd = panel.calibrate_command() if panel is not None else None
        if cmd is not None:
            self.send_command(cmd, "calibrate 2 s")

    def action_calibrate_scale(self) -> None:
        """The gyro scale calibration dialog (the CLI's ``calibrate scale``)."""
        if isinstance(self.screen, ScaleCalibrationScreen):
            return
        if self.backend is None or not self.connected:
            self._report("scale calibration needs a link")
            return
        identity = self.snapshot.identity
        self.push_screen(ScaleCalibrationScreen(
            self.speed_limits, truth=identity is not None and identity.is_emulator))

    def procedure_running(self, label: str | None) -> None:
        """A procedure of several moves (the scale calibration) started (``label``) or ended
        (None): the dashboard shows its moves' progress, and quitting stops the robot first."""
        self._active_move = label

    def action_clear_estop(self) -> None:
        self.send_command(CmdClearEstop(request_id=PLACEHOLDER_REQUEST_ID), "clear e-stop")

    def action_reset_pose(self) -> None:
        if self.send_command(CmdResetPose(request_id=PLACEHOLDER_REQUEST_ID), "zero pose"):
            self.intended = None
            self.path_since = None

    def action_toggle_gyro(self) -> None:
        on_now = bool(self.snapshot.flags & StatusFlags.GYRO_ENABLED)
        self.set_param(GYRO_PARAM, 0 if on_now else 1, "gyro_enabled")

    # --- parameters -------------------------------------------------------------------------

    def action_load_params(self) -> None:
        if self.backend is not None and self.connected:
            self._params_worker()

    @work(thread=True, exclusive=True, group="params", exit_on_error=False)
    def _params_worker(self) -> None:
        assert self.backend is not None
        try:
            params = self.backend.list_params()
        except Exception as exc:  # a worker's top level: every failure must reach the operator
            self.post_message(ParamRefused(0, f"cannot read parameters: {exc}"))
            return
        self.post_message(ParamsLoaded(params))

    def set_param(self, param_id: int, raw: int, name: str) -> None:
        if self.backend is None or not self.connected:
            self._report(f"{name}: not set, no link")
            return
        self.log_ui(Severity.INFO, "command", f"setting {name} = {raw} (raw)")
        self.run_worker(partial(self._set_param_worker, param_id, raw, name), thread=True,
                        group="set-param", exit_on_error=False)

    def _set_param_worker(self, param_id: int, raw: int, name: str) -> None:
        assert self.backend is not None
        try:
            param = self.backend.set_param(param_id, raw)
        except CommandRefused as exc:
            reason = f"{name} refused by the device: {exc.result.name}"
            if exc.result == ResultCode.INVALID_ARGUMENT:
                reason += f" (limit {exc.detail})"
            self.post_message(ParamRefused(param_id, reason))
            return
        except Exception as exc:  # a worker's top level: every failure must reach the operator
            self.post_message(ParamRefused(param_id, f"{name} not set: {exc}"))
            return
        self.post_message(ParamUpdated(param))

    def _update_limits(self) -> None:
        by_name = {p.name: p for p in self.params}
        lo, hi = by_name.get("min_speed"), by_name.get("max_speed")
        if lo is not None and hi is not None:
            self.speed_limits = SpeedLimits(lo.value, hi.value, True)
            panel = self._panel()
            if panel is not None:
                panel.limits = self.speed_limits

    @on(ParamsLoaded)
    def _params_loaded(self, message: ParamsLoaded) -> None:
        self.params = message.params
        self._update_limits()
        view = self.views.get("params")
        if isinstance(view, ParamsScreen):
            view.show_params(self.params)

    @on(ParamUpdated)
    def _param_updated(self, message: ParamUpdated) -> None:
        p = message.param
        self.params = [p if q.param_id == p.param_id else q for q in self.params] or [p]
        self._update_limits()
        self.log_ui(Severity.INFO, "command", f"{p.name} = {p.shown} {p.unit}".rstrip())
        view = self.views.get("params")
        if isinstance(view, ParamsScreen):
            view.update_param(p)
        if p.name in DERIVING:  # pid_a/b/c changed on the device too: read them again
            self.action_load_params()

    @on(ParamRefused)
    def _param_refused(self, message: ParamRefused) -> None:
        self.log_ui(Severity.WARNING, "command", message.reason)
        if message.param_id == 0 and self.snapshot.health not in (Health.OK, Health.DEGRADED):
            return  # a read cut short by the link failing: the link's own toast says it
        self.toast(message.reason, severity="warning", timeout=5)
        view = self.views.get("params")
        if isinstance(view, ParamsScreen):
            view.show_refusal(message.reason)

    # --- recording --------------------------------------------------------------------------

    def action_toggle_recording(self) -> None:
        if self.backend is None or not self.connected:
            self._report("recording needs a link")
            return
        rec = self.snapshot.recording
        self._recording_worker(start=not (rec is not None and rec.active))

    @work(thread=True, exclusive=True, group="recording", exit_on_error=False)
    def _recording_worker(self, start: bool) -> None:
        assert self.backend is not None
        try:
            if start:
                status = self.backend.start_recording(self.log_dir)
            else:
                status = self.backend.stop_recording()
        except Exception as exc:  # a worker's top level: every failure must reach the operator
            self.post_message(RecordingChanged(None, f"recording failed: {exc}"))
            return
        self.post_message(RecordingChanged(status))

    @on(RecordingChanged)
    def _recording_changed(self, message: RecordingChanged) -> None:
        if message.error:
            self._report(message.error)
            return
        status = message.status
        if status is None:
            return
        if status.active:
            self.log_ui(Severity.INFO, "ui", f"recording to {status.path}")
            self.notify(f"Recording to {status.path}", timeout=3)
        else:
            if status.error:
                self.log_ui(Severity.WARNING, "ui", f"recording stopped: {status.path} is "
                            f"incomplete ({status.error})")
                self.notify(f"Saved {status.path} up to the failed write", severity="warning",
                            timeout=6)
            else:
                self.log_ui(Severity.INFO, "ui", f"recording stopped: {status.path}")
                self.notify(f"Saved {status.path}", timeout=4)
        self._tick()

    # --- replay -----------------------------------------------------------------------------

    def action_open_replay(self) -> None:
        def chosen(path: Path | None) -> None:
            if path is not None:
                self.open_replay(path)

        self.push_screen(OpenRecordingScreen(self.log_dir), chosen)

    def open_replay(self, path: Path) -> None:
        self.log_ui(Severity.INFO, "replay", f"opening {path}")
        self.replay_loading = f"opening {path.name}"
        self._replay_worker(path)

    @work(thread=True, exclusive=True, group="replay", exit_on_error=False)
    def _replay_worker(self, path: Path) -> None:
        def progress(fraction: float) -> None:  # read by the status bar on the next tick
            self.replay_loading = f"opening {path.name} {fraction * 100:3.0f} %"

        def first_part(data: ReplayData) -> None:
            # open the screen on it, and read on only once it is drawn: two threads busy in
            # Python take turns by the interpreter's 5 ms switch interval, and the screen's
            # many small steps each waited for one (3 s to show a 3-minute file, under load)
            shown = threading.Event()
            self.post_message(ReplayLoaded(data, shown))
            shown.wait(FIRST_PART_WAIT_S)

        self._post_outcome(lambda: load_replay(path, progress, first_part), ReplayLoaded,
                           ReplayFailed, str(path))

    @on(ReplayLoaded)
    async def _replay_loaded(self, message: ReplayLoaded) -> None:
        data = message.data
        player = self.replay_player
        view = self.views.get("replay")
        if (data.loaded and player is not None and not player.data.loaded
                and player.data.path == data.path):
            # the whole of the recording whose first part is on screen: keep the position
            player.extend(data)
            if isinstance(view, ReplayScreen):
                view.extended()
        else:
            self.replay_player = player = ReplayPlayer(data, clock=self.replay_clock)
            await self.switch_mode("replay")
            view = self.views.get("replay")
            if isinstance(view, ReplayScreen):
                view.load(player)
        self.call_after_refresh(self._replay_drawn, data, message.shown)
        if not data.loaded:
            return  # the status bar goes on showing the progress
        self.replay_loading = ""
        self.log_ui(Severity.INFO, "replay", f"loaded {data.path.name}: {data.frames} frames, "
                                             f"{data.duration:.1f} s of device time")
        if data.note:
            self.log_ui(Severity.WARNING, "replay", data.note)

    def _replay_drawn(self, data: ReplayData, shown: threading.Event | None) -> None:
        self.replay_drawn = data
        if shown is not None:
            shown.set()

    @on(ReplayFailed)
    def _replay_failed(self, message: ReplayFailed) -> None:
        self.replay_loading = ""
        self._report(f"cannot replay: {message.reason}")

    # --- screens ----------------------------------------------------------------------------

    async def action_show(self, mode: str) -> None:
        if self.current_mode != mode:
            await self.switch_mode(mode)

    def switch_mode(self, mode: str) -> AwaitMount:
        # Textual holds every switch's first frame back 50 ms (delay_update) to mask a screen
        # being built; a screen built before, resumed as it was, has nothing to mask, and the
        # 50 ms were half of a switch's keystroke-to-screen time (issue 17)
        self._resuming_built = mode != self.current_mode and mode in self.views
        try:
            return super().switch_mode(mode)
        finally:
            self._resuming_built = False

    def delay_update(self, delay: float = 0.05) -> None:
        if not self._resuming_built:
            super().delay_update(delay)

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "dash":
            return isinstance(self.screen, DashboardScreen)
        if action == "leave_field":
            return isinstance(self.screen, DashboardScreen) and isinstance(self.focused,
                                                                           FieldInput)
        if action == "focus_move":
            return not isinstance(self.screen, CommandPalette)
        return True

    def action_focus_move(self, step: int) -> None:
        if step > 0:
            self.screen.focus_next()
        else:
            self.screen.focus_previous()

    def action_leave_field(self) -> None:
        self.screen.set_focus(None)

    def action_dash(self, name: str) -> None:
        screen = self.screen
        if not isinstance(screen, DashboardScreen):
            return
        if name in ("straight", "turn", "polygon"):
            screen.action_select(name)
        elif name in ("zoom_in", "zoom_out"):
            screen.action_span(-1 if name == "zoom_in" else 1)
        else:
            getattr(self, f"action_{name}")()

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        yield from super().get_system_commands(screen)
        yield SystemCommand("EMERGENCY STOP", "Wheels to zero at once, latched (SPACE)",
                            self.action_estop)
        yield SystemCommand("Stop", "Ramp down and end the move (s)", self.action_stop)
        yield SystemCommand("Calibrate gyro", "2 s at rest (c)", self.action_calibrate)
        yield SystemCommand("Calibrate gyro scale", f"Full turns, then the end heading error "
                            f"({SCALE_CAL})", self.action_calibrate_scale)
        yield SystemCommand("Gyro on/off", "Toggle gyro_enabled (g)", self.action_toggle_gyro)
        yield SystemCommand("Clear emergency stop", "Release a latched e-stop (x)",
                            self.action_clear_estop)
        yield SystemCommand("Zero pose", "Reset odometry and yaw at rest (z)",
                            self.action_reset_pose)
        yield SystemCommand("Start/stop recording", f"MCAP into {self.log_dir}/ (ctrl+r)",
                            self.action_toggle_recording)
        yield SystemCommand("Open recording", "Replay an MCAP file (ctrl+o)",
                            self.action_open_replay)
        yield SystemCommand("Reconnect", "Open the link again (ctrl+l on the link screen)",
                            self.action_reconnect)
        yield SystemCommand("Reload parameters", "PARAM_LIST", self.action_load_params)
        for mode, (key, title) in SCREENS.items():
            yield SystemCommand(f"Show {title}", f"{title} screen ({key})",
                                partial(self.run_action, f"show('{mode}')"))
        yield SystemCommand("Help", "Every key (F1)", self.action_help)
        for kind in ("straight", "turn", "polygon"):
            yield SystemCommand(f"Send {kind} form", f"Validate and send the {kind} form",
                                partial(self._send_form, kind))
        replay = self.views.get("replay")
        if isinstance(replay, ReplayScreen) and replay.player is not None:
            for title, action in (("Replay: play/pause", "toggle"),
                                  ("Replay: step", "step(1)"),
                                  ("Replay: step back", "step(-1)"),
                                  ("Replay: faster", "faster"), ("Replay: slower", "slower"),
                                  ("Replay: go to time", "goto")):
                yield SystemCommand(title, "replay screen",
                                    partial(replay.run_action, action))

    def _send_form(self, kind: str) -> None:
        panel = self._panel()
        if panel is not None:
            panel.select(kind)
            panel.submit()


def run_app(args: argparse.Namespace) -> int:
    """Open the UI on ``args.port`` (None: the embedded emulator) and run until quit."""
    from groundstation.ui.link_backend import LinkBackend

    backend = LinkBackend(getattr(args, "port", None), getattr(args, "baud", None) or 115200,
                          speedup=getattr(args, "speedup", None) or 1,
                          seed=getattr(args, "seed", None) or 0,
                          emulator_args=shlex.split(getattr(args, "emulator_args", "") or ""))
    app = GroundStationApp(backend, log_dir=getattr(args, "log_dir", None) or "logs",
                           replay=getattr(args, "replay", None))
    try:
        app.run()
    finally:
        backend.close()
    return app.return_code or 0
