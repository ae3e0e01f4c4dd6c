"""The emulated device: the firmware and the plant stepped together on one simulated clock.

This is the API the serial runtime drives (and that tests and ``simulate`` use in-process)::

    dev = Device(EmulatorConfig(seed=1))
    dev.receive(data)            # bytes out of the UART RX FIFO (decoded at the next period)
    dev.note_uart_overruns(n)    # bytes the UART lost (counted in DEVICE_STATUS)
    dev.advance()                # one 10 ms servo period: firmware, then 100 ticks of plant
    out = dev.take_tx(n)         # the UART drains up to n bytes of the firmware's TX buffer
    dev.tx_pending               # bytes still waiting there
    dev.host_echo_time_ms        # latest HEARTBEAT.echo_time_ms from the host (lockstep pacing)
    dev.tick, dev.time_ms        # the clock (100 us ticks, ms since boot)
    dev.truth                    # ground truth (DeviceTruth)

    dev = Device(EmulatorConfig(transport="messages"))   # in-process, no encoding
    dev.submit(CmdStraight(...)) # as if that frame had been decoded
    dev.drain_messages()         # the messages the firmware emitted since the last call

Determinism. Everything random comes from ``config.seed``. At each accepted move or
calibration the plant's process noise (gyro noise, ADC noise) restarts from
``numpy.random.SeedSequence([seed, epoch])`` (:func:`~firmware_emulator.hardware.epoch_rng`),
``epoch`` counting accepted moves and calibrations since boot. The firmware's move references
are taken relative to the 64-bit yaw accumulator and the total encoder counts at the move's
start. Hence a run depends only on the seed and the sequence of commands, not on the wall
clock's speed.

Slow states between activities. The gyro's bias drift and the board's warm-up evolve in time,
also while the robot waits between a calibration and a move (so a stale calibration costs what
it costs, issue 15). But the exact tick a host's command arrives at depends on the host's
timing (under lockstep by up to about 0.1 s of device time), and a run must not. So the rest
between the end of one activity (move or calibration) and the start of the next counts in
whole multiples of :data:`REST_QUANTUM_S` (10 s): at the epoch the drift continues from its
value at the end of the last activity by one exact Gauss-Markov step over the counted rest
(one normal from the epoch's generator) and the thermal clock from its value then plus the
counted rest. During an activity both evolve with the ticks. A rest shorter than 10 s (every
wait of the ground station's own sequences) thus counts as none, and 65 s counts as 60 s:
physically a small error (at most 10 s of a 600 s warm-up and of a 2000 s drift), chosen so
that host latency can never change a run unless a rest ends within that latency of a multiple
of 10 s.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, NamedTuple

from protocol import FrameEncoder, Message, MoveKind, MoveState, SimTruth, StreamDecoder
from protocol.framing import Frame

from .config import EmulatorConfig
from .errors import DeviceError
from .firmware.core import TICKS_PER_PERIOD, Firmware
from .firmware.parameters import ParamStore

if TYPE_CHECKING:
    from .native import NativeFirmware
from .hardware import Plant, PlantBlock, PlantParams, PlantTruth, epoch_rng

_MDEG_PER_RAD = 180e3 / math.pi
REST_QUANTUM_S = 10
"""Rest between activities counts for the slow states in whole multiples of this (seconds)."""
_REST_QUANTUM_TICKS = REST_QUANTUM_S * 10_000
BUSY_STATES = frozenset({MoveState.CALIBRATING, MoveState.STRAIGHT, MoveState.TURN,
                         MoveState.POLYGON, MoveState.STOPPING})
"""States in which the model's Firmware.moving is true (a move or a calibration runs): how a
device whose firmware reports only its state (native, the LPC2294) tells an activity's end."""


class DeviceTruth(NamedTuple):
    """Ground truth now: world pose (the plant's frame), the same in the odom frame of the last
    pose reset (what SIM_TRUTH sends), and rates. Never visible to the firmware."""

    x_m: float
    y_m: float
    theta_rad: float
    odom_x_m: float
    odom_y_m: float
    odom_theta_rad: float
    yaw_rate_rad_s: float
    gyro_bias_rad_s: float
    left_m_s: float
    right_m_s: float
    tick: int


class _MotorLink:
    """The firmware's motor-controller port: frames start at the current servo tick."""

    __slots__ = ("_device",)

    def __init__(self, device: Device) -> None:
        self._device = device

    def command(self, left_mm_s: int, right_mm_s: int) -> None:
        dev = self._device
        dev.plant.command_wheels(left_mm_s, right_mm_s, dev.tick)

    def cut(self) -> None:
        self._device.plant.emergency_cut()


class PlantSide:
    """The plant's side of an emulated device, shared by :class:`Device` and the LPC2294
    emulator's ``ArmDevice``: the plant, the odom frame of the last pose reset, the ground
    truth in it and the epoch rule (see the module docstring). One copy, so that both devices
    give a seed the same plant whatever runs the firmware."""

    seed: int
    plant: Plant
    epoch: int

    def _init_plant_side(self, cfg: EmulatorConfig) -> None:
        self.seed = cfg.seed
        self.plant = Plant(_with_seed(cfg))
        self.epoch = 0
        # (tick, drift deg/s, thermal tick) where the last activity ended (boot counts as one)
        self._rest_from = (0, self.plant.gyro.drift_dps, 0)
        self._was_moving = False
        self._anchor = (0.0, 0.0, 0.0, 1.0, 0.0)  # x, y, theta, cos, sin of the odom frame

    @property
    def truth(self) -> DeviceTruth:
        t: PlantTruth = self.plant.truth
        ox, oy, oth = self._to_odom(t.x_m, t.y_m, t.theta_rad)
        return DeviceTruth(t.x_m, t.y_m, t.theta_rad, ox, oy, oth, t.yaw_rate_rad_s,
                           t.gyro_bias_rad_s, t.ground_left_m_s, t.ground_right_m_s, t.tick)

    def _to_odom(self, x: float, y: float, theta: float) -> tuple[float, float, float]:
        ax, ay, ath, c, s = self._anchor
        dx, dy = x - ax, y - ay
        return c * dx + s * dy, -s * dx + c * dy, theta - ath

    def _anchor_odom_frame(self) -> None:
        x, y, theta = self.plant.robot.pose
        self._anchor = (x, y, theta, math.cos(theta), math.sin(theta))

    def _sim_truth_fields(self, t: PlantTruth) -> tuple[int, int, int, int, int, int, int]:
        """SIM_TRUTH's fields after its time_ms, in wire units, from the plant's truth ``t``."""
        ox, oy, oth = self._to_odom(t.x_m, t.y_m, t.theta_rad)
        return (_i32(ox * 1e6), _i32(oy * 1e6), _i32(oth * _MDEG_PER_RAD),
                _i32(t.yaw_rate_rad_s * _MDEG_PER_RAD), _i32(t.gyro_bias_rad_s * _MDEG_PER_RAD),
                _i16(t.ground_left_m_s * 1e3), _i16(t.ground_right_m_s * 1e3))

    def _note_activity(self, tick: int, moving: bool, drift_dps: float,
                       thermal_tick: int) -> None:
        """After the servo period at ``tick``: the firmware runs a move or calibration or not
        (``moving``); when an activity has just ended, its rest starts with the slow states
        at the period's start (``drift_dps``, ``thermal_tick``)."""
        if self._was_moving and not moving:
            self._rest_from = (tick, drift_dps, thermal_tick)
        self._was_moving = moving

    def _epoch_now(self, epoch: int, tick: int) -> None:
        """Restart the plant's process noise from (seed, ``epoch``) and carry the slow states
        over the rest counted up to ``tick``, the period's start (see the module docstring)."""
        rng = epoch_rng(self.seed, epoch)
        plant = self.plant
        plant.new_epoch(rng, redraw_drift=False)
        tick0, drift0, thermal0 = self._rest_from
        rest = (tick - tick0) // _REST_QUANTUM_TICKS * _REST_QUANTUM_TICKS
        gp = plant.gyro.params
        phi = math.exp(-rest * gp.tick_s / gp.drift_tau_s)
        z = float(rng.standard_normal())
        plant.gyro.set_drift_dps(phi * drift0 + gp.drift_sigma_dps * math.sqrt(1 - phi * phi) * z)
        plant.set_thermal_tick(thermal0 + rest)
        self._was_moving = True  # the activity starts now (ends when the firmware is idle)


class Device(PlantSide):
    """The emulated control module and robot (see the module docstring for the contract)."""

    def __init__(self, config: EmulatorConfig | None = None) -> None:
        cfg = config if config is not None else EmulatorConfig()
        self.config = cfg
        self._init_plant_side(cfg)
        self.tick = 0
        self._block: PlantBlock | None = None
        self._wire_decoder: StreamDecoder | None = None
        self._host_encoder: FrameEncoder | None = None
        if cfg.firmware == "native":
            from .native import NativeFirmware  # ctypes and the C build only when asked for
            cls: type[Firmware] | type[NativeFirmware] = NativeFirmware
        else:
            cls = Firmware
        self.firmware: Firmware | NativeFirmware = cls(
            ParamStore(cfg.params), _MotorLink(self), transport=cfg.transport,
            tx_buffer_bytes=cfg.tx_buffer_bytes, serial_number=cfg.serial_number,
            capabilities=cfg.capabilities, protocol_minor=cfg.protocol_minor,
            on_epoch=self._new_epoch, on_pose_reset=self._anchor_odom_frame, truth=self._sim_truth)

    # ---- clock -----------------------------------------------------------------------------

    @property
    def time_ms(self) -> int:
        """Device time since boot in ms (unwrapped; the wire carries it modulo 2**32)."""
        return self.tick // 10

    def advance(self, periods: int = 1) -> None:
        """Run ``periods`` servo periods: each the firmware's period, then 100 plant ticks."""
        fw = self.firmware
        plant = self.plant
        for _ in range(periods):
            fw.period(self.tick, self._block)
            self._note_activity(self.tick, fw.moving, plant.gyro.drift_dps, plant.thermal_tick)
            self._block = plant.step(TICKS_PER_PERIOD)
            self.tick += TICKS_PER_PERIOD

    # ---- serial side -----------------------------------------------------------------------

    def receive(self, data: bytes) -> None:
        """Bytes out of the UART RX FIFO; parsed at the next servo period."""
        self.firmware.rx_bytes(data)

    def note_uart_overruns(self, n: int) -> None:
        """The runtime's UART model lost ``n`` received bytes (FIFO full)."""
        self.firmware.note_uart_overruns(n)

    def take_tx(self, max_bytes: int) -> bytes:
        """The UART takes up to ``max_bytes`` bytes from the firmware's TX buffer."""
        self._require_wire("take_tx")
        return self.firmware.take_tx(max_bytes)

    @property
    def tx_pending(self) -> int:
        """Bytes waiting in the firmware's TX buffer (0 with the messages transport)."""
        return self.firmware.tx_pending

    @property
    def host_echo_time_ms(self) -> int | None:
        """Latest HEARTBEAT.echo_time_ms from the host, None before any host heartbeat."""
        return self.firmware.host_echo_time_ms

    # ---- in-process side -------------------------------------------------------------------

    def submit(self, msg: Message) -> None:
        """As if ``msg`` had arrived in a valid frame; handled at the next servo period.

        The native firmware takes bytes only: the message is framed (numbered by the device's
        own host-side encoder) and received as the UART would deliver it."""
        if self.config.firmware == "native" and self.config.transport == "wire":
            if self._host_encoder is None:
                self._host_encoder = FrameEncoder()
            self.receive(self._host_encoder.encode(msg))
            return
        self.firmware.rx_message(msg)

    def drain_messages(self) -> list[Message]:
        """Messages the firmware emitted since the last call, in order.

        With the wire transport this drains the whole TX buffer and decodes it (handy in tests;
        the frames then count as sent).
        """
        fw = self.firmware
        if fw.transport == "messages":
            return fw.drain_messages()
        if self._wire_decoder is None:
            self._wire_decoder = StreamDecoder()
        data = fw.take_tx(fw.tx_pending)
        return [item.msg for item in self._wire_decoder.feed(data) if isinstance(item, Frame)]

    def _require_wire(self, what: str) -> None:
        if self.firmware.transport != "wire":
            raise DeviceError(f"{what} needs the wire transport (config.transport='wire')")

    # ---- ground truth and epochs --------------------------------------------------------

    def _sim_truth(self, time_ms: int) -> SimTruth:
        # after the period that just ended (what the firmware sensed last)
        return SimTruth(time_ms, *self._sim_truth_fields(self.plant.truth))

    def _new_epoch(self, kind: MoveKind) -> None:
        del kind  # moves and calibrations start an epoch alike
        self.epoch += 1
        self._epoch_now(self.epoch, self.tick)


def _with_seed(cfg: EmulatorConfig) -> PlantParams:
    return replace(cfg.plant, seed=cfg.seed)


def _i32(v: float) -> int:
    return max(-(1 << 31), min((1 << 31) - 1, round(v)))


def _i16(v: float) -> int:
    return max(-(1 << 15), min((1 << 15) - 1, round(v)))
