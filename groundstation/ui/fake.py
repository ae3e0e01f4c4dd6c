"""A fake :class:`~groundstation.ui.backend.Backend` with fixed, seeded data.

Used by the snapshot tests (every pixel must be the same on every run: fixed device name, fixed
counters, fixed log times, telemetry from a seeded generator) and by unit tests that check what
the UI sends (``sent``) and how it shows each outcome (``outcomes``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from groundstation.errors import CommandRefused, GroundStationError
from groundstation.moves import ScaleTurns
from groundstation.store import LogEntry
from groundstation.ui.backend import (
    CommandOutcome,
    DeviceIdentity,
    Health,
    LinkSnapshot,
    LinkStatsView,
    ParamInfo,
    ProgressCallback,
    RecordingStatus,
    StepProgress,
)
from groundstation.ui.intended import Pose, intended_path
from groundstation.ui.replay_data import RecordedMove, ReplayData
from groundstation.ui.series import ArraysSource, Columns
from protocol import (
    PARAMS,
    Capability,
    CmdClearEstop,
    CmdEstop,
    CmdStop,
    DeviceStatus,
    Message,
    MoveState,
    ResultCode,
    Severity,
    StatusFlags,
)

#: A fixed wall clock for log lines: 2024-05-04 10:00:00 UTC.
FIXED_EPOCH = 1_714_816_800.0

IDENTITY = DeviceIdentity(
    port="/dev/pts/fake", firmware="gyrobot-emu", version="1.0.0", board="LPC2294-sim",
    serial_number=4242, proto="1.0", schema_hash=0xC9AF5884,
    capabilities=(Capability.GYRO | Capability.ENCODERS | Capability.POLYGON_CLOSURE
                  | Capability.SIM_TRUTH | Capability.LOCKSTEP),
)

STATS = LinkStatsView(
    rx_frames=5321, rx_bytes=243_118, tx_frames=402, tx_bytes=6_031,
    rx_frames_per_s=161.0, rx_bytes_per_s=7_312.0, tx_frames_per_s=10.0, tx_bytes_per_s=150.0,
    crc_errors=2, framing_errors=1, length_errors=0, unknown_ids=0, version_errors=0,
    seq_gaps=3, seq_repeats=0, loss_percent=0.056, retransmits=1, command_timeouts=0,
    link_lost_events=1, rtt_last_ms=4.2, rtt_mean_ms=3.9, rtt_p99_ms=7.5,
    command_rtt_mean_ms=5.1, uptime_s=33.0,
    device=DeviceStatus(time_ms=32_900, state=0, flags=0x03, frames_rx=400, frames_tx=5330,
                        bytes_rx=6_001, bytes_tx=243_500, crc_errors=0, framing_errors=0,
                        length_errors=0, unknown_ids=0, version_errors=0, seq_gaps=2,
                        uart_overruns=0, tx_overflows=0, duplicates=1, failsafe_events=1,
                        gyro_null_counts=-1234),
)


def straight_scenario(seed: int = 0, *, rest_s: float = 2.0, distance: float = 2.0,
                      speed: float = 0.3, accel: float = 0.4, rate_hz: float = 100.0
                      ) -> tuple[Columns, Columns]:
    """Telemetry and SIM_TRUTH of a robot resting, then driving ``distance`` m straight.

    A kinematic stand-in for the emulator: trapezoidal speed, a decaying heading wobble held by
    the loop, wheel speeds lagging their commands, seeded noise. Good enough to draw; not physics.
    """
    rng = np.random.default_rng(seed)
    t_ramp = speed / accel
    d_ramp = speed * t_ramp / 2
    t_cruise = max(0.0, (distance - 2 * d_ramp) / speed)
    t_move = 2 * t_ramp + t_cruise
    total = rest_s + t_move + 1.0
    t = np.arange(0.0, total, 1.0 / rate_hz)
    tm = np.clip(t - rest_s, 0.0, t_move)
    v = np.minimum.reduce([np.full_like(tm, speed), accel * tm, accel * (t_move - tm)])
    v[(t < rest_s) | (t > rest_s + t_move)] = 0.0
    moving = v > 0
    wobble = np.where(moving, 0.6 * np.sin(2 * np.pi * tm / 2.5) * np.exp(-tm / 4.0), 0.0)
    yaw = wobble + rng.normal(0.0, 0.01, len(t))  # deg
    yaw_rate = np.gradient(yaw, t) + rng.normal(0.0, 0.05, len(t))
    du = np.where(moving, -0.01 * wobble, 0.0)  # m/s
    cmd_l, cmd_r = v - du, v + du
    lag = np.exp(-1.0 / (rate_hz * 0.05))
    meas_l, meas_r = np.empty_like(cmd_l), np.empty_like(cmd_r)
    ml = mr = 0.0
    for i in range(len(t)):  # first-order motor lag
        ml = lag * ml + (1 - lag) * cmd_l[i]
        mr = lag * mr + (1 - lag) * cmd_r[i]
        meas_l[i], meas_r[i] = ml, mr
    meas_l += np.where(moving, rng.normal(0.0, 0.004, len(t)), 0.0)
    meas_r += np.where(moving, rng.normal(0.0, 0.004, len(t)), 0.0)
    dt = 1.0 / rate_hz
    heading = np.radians(yaw)
    x = np.cumsum(v * np.cos(heading)) * dt
    y = np.cumsum(v * np.sin(heading)) * dt
    telemetry = Columns(t + 10.0, {
        "yaw": yaw, "yaw_rate": yaw_rate, "cmd_left": cmd_l, "cmd_right": cmd_r,
        "meas_left": meas_l, "meas_right": meas_r, "x": x, "y": y, "theta": yaw,
        "pid_error": -wobble,
    })
    # truth: the real robot drifts slightly to the left of what the odometry believes
    true_heading = heading + np.radians(0.8) * np.clip(tm / max(t_move, 1e-9), 0, 1)
    tx = np.cumsum(v * np.cos(true_heading)) * dt
    ty = np.cumsum(v * np.sin(true_heading)) * dt
    half = slice(None, None, 2)
    truth = Columns(t[half] + 10.0, {
        "x": tx[half], "y": ty[half], "theta": np.degrees(true_heading)[half],
        "yaw_rate": np.gradient(np.degrees(true_heading), t)[half],
    })
    return telemetry, truth


def default_params() -> list[ParamInfo]:
    return [ParamInfo(p.param_id, p.name, p.type, p.unit, p.scale_exp, p.min, p.max,
                      p.default, p.read_only, p.doc) for p in PARAMS]


def default_log() -> list[LogEntry]:
    e = FIXED_EPOCH
    return [
        LogEntry(e + 0.0, Severity.INFO, "link", "connected to gyrobot-emu 1.0.0 on "
                 "/dev/pts/fake (protocol 1.0)"),
        LogEntry(e + 0.5, Severity.INFO, "device", "CALIBRATED: gyro null -1234 counts", 0.5),
        LogEntry(e + 1.0, Severity.WARNING, "link", "link lost (no frame for 500 ms)", 1.0),
        LogEntry(e + 1.4, Severity.INFO, "link", "link recovered", 1.4),
        LogEntry(e + 12.0, Severity.INFO, "command", "straight 2 m at 0.3 m/s: ACCEPTED", 12.0),
        LogEntry(e + 21.0, Severity.INFO, "command", "straight 2 m at 0.3 m/s: COMPLETED in "
                 "8.4 s, 2.001 m, heading error +0.05°", 21.0),
    ]


class FakeBackend:
    """Fixed data; commands are recorded in ``sent`` and answered from ``outcomes``."""

    def __init__(self, *, seed: int = 0, connect_error: GroundStationError | None = None,
                 health: Health = Health.OK, recording_dir: Path | None = None) -> None:
        telemetry, truth = straight_scenario(seed)
        self._source = ArraysSource(telemetry, truth)
        self.connect_error = connect_error
        self.health = health
        self.state = MoveState.IDLE
        self.flags = StatusFlags.GYRO_ENABLED | StatusFlags.CALIBRATED
        self.sent: list[Message] = []
        self.sent_event = threading.Event()
        #: message class -> outcome factory; default: COMPLETED
        self.outcomes: dict[type[Message], Callable[[Message], CommandOutcome]] = {}
        self.params = default_params()
        self._log = default_log()
        self.recording: RecordingStatus | None = None
        self.recording_dir = recording_dir
        self.closed = False
        self.connected = False
        self._lock = threading.Lock()

    @property
    def description(self) -> str:
        return "fake backend"

    @property
    def reopen_s(self) -> float | None:
        return None

    def connect(self) -> DeviceIdentity:
        if self.connect_error is not None:
            raise self.connect_error
        self.connected = True
        return IDENTITY

    def close(self) -> None:
        self.closed = True

    def snapshot(self) -> LinkSnapshot:
        if not self.connected:
            return LinkSnapshot(health=Health.FAILED if self.connect_error else Health.CONNECTING,
                                reason=str(self.connect_error or ""))
        return LinkSnapshot(health=self.health, identity=IDENTITY, stats=STATS, state=self.state,
                            flags=self.flags, device_time_s=self._source.latest_time(),
                            recording=self.recording)

    def telemetry(self) -> ArraysSource:
        return self._source

    def drain_log(self) -> list[LogEntry]:
        with self._lock:
            out, self._log = self._log, []
        return out

    def execute(self, command: Message, on_progress: ProgressCallback | None = None
                ) -> CommandOutcome:
        with self._lock:
            self.sent.append(command)
        self.sent_event.set()
        name = command.DEF.name
        if isinstance(command, CmdEstop):
            self.state = MoveState.ESTOP
            self.flags |= StatusFlags.ESTOP
        elif isinstance(command, CmdClearEstop):
            self.state = MoveState.IDLE
            self.flags &= ~StatusFlags.ESTOP
        factory = self.outcomes.get(type(command))
        if factory is not None:
            return factory(command)
        if on_progress is not None and not isinstance(command, CmdStop | CmdEstop):
            on_progress(ResultCode.ACCEPTED, 0)
        return CommandOutcome(name, True, f"{name}: COMPLETED", ResultCode.COMPLETED, 1)

    def list_params(self) -> list[ParamInfo]:
        return list(self.params)

    def set_param(self, param_id: int, raw: int) -> ParamInfo:
        for i, p in enumerate(self.params):
            if p.param_id != param_id:
                continue
            if p.read_only:
                raise CommandRefused("PARAM_SET", 1, ResultCode.READ_ONLY, None, 0)
            if not p.min <= raw <= p.max:
                limit = p.min if raw < p.min else p.max
                raise CommandRefused("PARAM_SET", 1, ResultCode.INVALID_ARGUMENT, "value", limit)
            self.params[i] = replace(p, value=raw)
            return self.params[i]
        raise CommandRefused("PARAM_SET", 1, ResultCode.UNKNOWN_PARAM, None, 0)

    def scale_turns(self, turns: int, speed_m_s: float, calibrate_s: float,
                    on_progress: StepProgress | None = None) -> ScaleTurns:
        """A unit whose gyro reads 3 % high: it stops 3 % short of the turns it believes."""
        commanded = 360.0 * turns
        if on_progress is not None:
            on_progress(0.0, "calibrating   0%")
            on_progress(1.0, "turn 100.0%")
        report = {"result": "COMPLETED", "commanded_deg": commanded,
                  "odometry_turn_deg": commanded + 0.1,
                  "truth": {"actual_turn_deg": commanded / 1.03}}
        return ScaleTurns(turns, 1_000_000, commanded + 0.1, report)

    def start_recording(self, directory: Path) -> RecordingStatus:
        path = Path(directory) / "gyrobot-20240504-100000.mcap"
        self.recording = RecordingStatus(path, 123_456, 4_321, True)
        return self.recording

    def stop_recording(self) -> RecordingStatus | None:
        if self.recording is None:
            return None
        self.recording = replace(self.recording, active=False)
        return self.recording



def fake_replay_data(seed: int = 0) -> ReplayData:
    """A fixed "recording" of the straight scenario, as the replay loader would build it."""
    from protocol import CmdStraight

    telemetry, truth = straight_scenario(seed)
    start = float(telemetry.t[0])
    move = CmdStraight(request_id=2, distance_mm=2000, speed_mm_s=300)
    sent_at = start + 2.0
    log = (
        LogEntry(FIXED_EPOCH, Severity.INFO, "device", "HANDSHAKE: HELLO from groundstation",
                 start),
        LogEntry(FIXED_EPOCH + 1, Severity.INFO, "host", "sent straight 2 m at 0.3 m/s (#2)",
                 sent_at),
        LogEntry(FIXED_EPOCH + 1, Severity.INFO, "device",
                 "straight 2 m at 0.3 m/s (#2): ACCEPTED", sent_at + 0.01),
        LogEntry(FIXED_EPOCH + 9, Severity.INFO, "device", "move #2 COMPLETED: 2.001 m",
                 sent_at + 7.9),
    )
    return ReplayData(
        path=Path("logs/2024-05-04T10-00-00_emulator.mcap"), telemetry=telemetry, truth=truth,
        log=log, moves=(RecordedMove(sent_at, move, intended_path(move, Pose(0.0, 0.0, 0.0))),),
        start=start, end=float(telemetry.t[-1]), frames=2_004, bad_frames=1,
        device="gyrobot-fw 1.0.0", log_times=np.array([e.device_time_s for e in log]))
