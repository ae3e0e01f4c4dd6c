"""``simulate``: rerun the paper's experiments in-process, as fast as the CPU allows.

Each run boots a :class:`~firmware_emulator.device.Device` with the wire transport and no UART
(the firmware's bytes go straight to the host and back), plays the host's part with the
protocol's host session (:class:`InProcessHost`: the handshake, a HEARTBEAT every 100 ms of
device time so failsafe never triggers, CMD_CALIBRATE at rest unless the gyro is off), sends
one move and returns a JSON-able dict of the TRUE results measured on the plant, next to what
the firmware believed (MOVE_RESULT).

All true quantities are in the frame of the robot at the move's start: x along the start
heading, y to its left (REP-103). The straight run's lateral deviation is y at each metre of
along-track distance, as the paper marked it on the floor every metre.

CLI (mounted by the runtime's ``firmware-emulator`` CLI, or ``python -m
firmware_emulator.simulate``)::

    firmware-emulator simulate straight --distance 10 --speed 0.48 --json [--no-gyro] [--seed N]
    firmware-emulator simulate turn --angle 90 --speed 0.32 --json
    firmware-emulator simulate polygon --sides 4 --side 1 --speed 0.32 [--no-closure] --json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, replace
from typing import Any

from protocol import (
    PARAMS,
    Ack,
    CmdCalibrate,
    CmdPolygon,
    CmdStraight,
    CmdTurn,
    DeviceInfo,
    Message,
    MoveResult,
    ResultCode,
)
from protocol.framing import Frame
from protocol.host import (
    CommandHandle,
    HandshakeError,
    HandshakeFailed,
    HostSession,
    InvalidCommand,
    SessionOptions,
)
from protocol.procedures import DEFAULT_CALIBRATION_S
from protocol.scalecal import new_gyro_scale_ppm

from .config import EmulatorConfig, add_error_model_args, config_from_args
from .device import Device
from .errors import SimulationError

DEFAULT_CALIBRATE_MS = round(DEFAULT_CALIBRATION_S * 1000)
"""Calibration at rest before each run: the one default of every client
(:data:`protocol.procedures.DEFAULT_CALIBRATION_S`, justified there)."""
TRACK_POINTS = 400
"""Polygon tracks are downsampled to about this many points."""
_RAD2DEG = 180.0 / math.pi


IN_PROCESS_OPTIONS = SessionOptions(
    host_name="simulate",
    command_options={"max_retries": 0, "probe_after": math.inf, "lost_after": math.inf})
"""The in-process host's session settings. The link loses nothing, so no retransmissions and
no probes (they would only add frames the device's tests count); a command the device does
not answer ends in CommandTimeout after 250 ms of device time, and run_until_final's budget of
periods bounds a long one."""


class InProcessHost:
    """The host side of an in-process session: the protocol's host session
    (:class:`protocol.host.HostSession`) on the device's clock, and the device it drives.

    Each :meth:`step` runs the session's timers at the device's time (its heartbeats: every
    100 ms of device time, from the first step), hands the session's outbox to the device,
    runs one servo period and feeds the device's output back to the session: bytes through
    ``feed(bytes, t)`` with the wire transport, the decoded messages with ``transport=
    "messages"``. Commands get the session's request ids and are tracked by its command
    manager (final ACKs, long commands). Also a convenient driver for tests: :meth:`send`
    queues any frame untracked, and ``heartbeats`` may be switched off and on.

    The session is the protocol package's, not the ground station's (the layers are protocol
    <- emulator and protocol <- ground station)."""

    def __init__(self, device: Device, *, heartbeats: bool = True,
                 options: SessionOptions = IN_PROCESS_OPTIONS) -> None:
        self.device = device
        self.session = HostSession(port="in-process", now=self._now(), options=options)
        self._wire = device.firmware.transport == "wire"
        self._handles: dict[int, CommandHandle] = {}
        self._refused: HandshakeError | None = None
        self.heartbeats = heartbeats

    def _now(self) -> float:
        return self.device.tick * 1e-4  # the session's time is the device's (s)

    @property
    def heartbeats(self) -> bool:
        """Whether the session sends its heartbeats (on without a handshake, for tests that
        send their own HELLO)."""
        return self.session.heartbeat.enabled

    @heartbeats.setter
    def heartbeats(self, on: bool) -> None:
        self.session.heartbeat.enabled = on

    def handshake(self) -> DeviceInfo:
        """SPEC §6 through the session: HELLO until DEVICE_INFO (heartbeats start then)."""
        session = self.session
        self._refused = None
        session.start_handshake(self._now())
        for _ in range(100):
            self.step()
            if not session.handshaking:
                break
        if self._refused is not None:
            raise SimulationError(str(self._refused))
        if session.device_info is None:
            raise SimulationError("the device did not answer HELLO in 1 s")
        return session.device_info

    def send(self, msg: Message, flags: int = 0) -> None:
        """Queue a frame as it is (not tracked); the device gets it at the next step."""
        self.session.send(msg, flags)

    def next_request_id(self) -> int:
        """The session's next request id (for a command sent by hand with :meth:`send`)."""
        return self.session.request_id()

    def command(self, cls: type[Message], **fields: Any) -> int:
        """Send a command with the next request_id; returns that id."""
        return self.submit(cls(request_id=0, **fields))

    def submit(self, msg: Message) -> int:
        """Send a command message with the next request_id (replacing its own); returns it.

        A command outside the message table's ranges goes untracked, as it is: the device's
        own checks are what a test of it wants to see."""
        try:
            handle = self.session.submit(msg, self._now())
        except InvalidCommand:
            rid = self.next_request_id()
            self.send(msg._replace(request_id=rid))
            return rid
        self._handles[handle.request_id] = handle
        return handle.request_id

    def step(self) -> list[Message]:
        """One servo period (with a heartbeat when one is due); the messages it produced."""
        dev = self.device
        session = self.session
        events = session.poll(self._now())
        for out in session.frames_to_send():
            if self._wire:
                dev.receive(out.wire)
            elif out.msg is not None:  # the messages transport takes no delimiters
                dev.submit(out.msg)
        dev.advance()
        now = self._now()
        if self._wire:
            events += session.feed(dev.take_tx(dev.tx_pending), now)
        else:
            events += session.receive_messages(dev.drain_messages(), now)
        for ev in events:
            if isinstance(ev, HandshakeFailed):
                self._refused = ev.error
        return [ev.msg for ev in events if isinstance(ev, Frame)]

    def run(self, periods: int) -> list[Message]:
        """``periods`` servo periods; all the messages they produced."""
        out: list[Message] = []
        for _ in range(periods):
            out += self.step()
        return out

    def run_until_final(self, request_id: int, max_periods: int,
                        on_period: Callable[[], object] | None = None,
                        ) -> tuple[Ack, MoveResult | None]:
        """Step until the final ACK of a command sent with :meth:`submit` or :meth:`command`;
        returns it and the MOVE_RESULT (from the session's command manager)."""
        handle = self._handles.get(request_id)
        if handle is None:
            raise SimulationError(f"request {request_id} was not submitted through this host")
        for _ in range(max_periods):
            self.step()
            if on_period is not None:
                on_period()
            if handle.done():
                del self._handles[request_id]
                if handle.final is None:
                    raise SimulationError(f"request {request_id}: {handle.error}")
                return handle.final, handle.move_result
        raise SimulationError(f"request {request_id} did not finish in {max_periods} periods")


class _Track:
    """True poses in the move-start frame, one per servo period."""

    def __init__(self, device: Device) -> None:
        self.robot = device.plant.robot
        x0, y0, th0 = self.robot.pose
        self.origin = (x0, y0, th0, math.cos(th0), math.sin(th0))
        self.points: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)]

    def __call__(self) -> None:
        x, y, th = self.robot.pose
        x0, y0, th0, c, s = self.origin
        dx, dy = x - x0, y - y0
        self.points.append((c * dx + s * dy, -s * dx + c * dy, th - th0))

    @property
    def final(self) -> tuple[float, float, float]:
        return self.points[-1]


def _prepare(config: EmulatorConfig | None, seed: int, gyro: bool) -> EmulatorConfig:
    cfg = config if config is not None else EmulatorConfig()
    params = dict(cfg.params)
    params["gyro_enabled"] = 1 if gyro else 0
    params.setdefault("telemetry_rate", 0)  # the host reads the plant directly: no telemetry
    return replace(cfg, seed=seed, transport="wire", params=params)


def _boot(cfg: EmulatorConfig, gyro: bool, calibrate_ms: int) -> tuple[Device, InProcessHost]:
    dev = Device(cfg)
    host = InProcessHost(dev, heartbeats=False)
    host.handshake()
    if gyro:
        rid = host.command(CmdCalibrate, duration_ms=calibrate_ms)
        ack, _ = host.run_until_final(rid, calibrate_ms // 10 + 100)
        if ack.result != ResultCode.COMPLETED:
            raise SimulationError(f"calibration ended {ResultCode(ack.result).name}")
    return dev, host


def _run_move(dev: Device, host: InProcessHost, cls: type[Message], budget_s: float,
              **si: Any) -> tuple[Ack, MoveResult, _Track, int]:
    """Run a move given in SI units (the message table converts them)."""
    track = _Track(dev)
    start_tick = dev.tick
    rid = host.submit(cls.from_si(request_id=0, **si))
    ack, result = host.run_until_final(rid, int(budget_s * 100) + 1000, track)
    if result is None:
        raise SimulationError(f"{cls.__name__} ended {ResultCode(ack.result).name} "
                              "without MOVE_RESULT")
    return ack, result, track, dev.tick - start_tick


def _result_dict(result: MoveResult) -> dict[str, Any]:
    out: dict[str, Any] = dict(result.as_dict())
    out["result_name"] = ResultCode(result.result).name
    return out


def _common(dev: Device, cfg: EmulatorConfig, kind: str, seed: int, gyro: bool,
            calibrate_ms: int, ticks: int, result: MoveResult,
            track: _Track) -> dict[str, Any]:
    fw = dev.firmware
    x, y, th = track.final
    return {
        "kind": kind,
        "seed": seed,
        "gyro": gyro,
        "calibrate_ms": calibrate_ms if gyro else 0,
        "duration_s": round(ticks * 1e-4, 4),
        "final_pose": {"x_m": x, "y_m": y, "theta_deg": th * _RAD2DEG},
        "move_result": _result_dict(result),
        "params": {p.name: fw.params.read(p) for p in PARAMS},
        "plant": asdict(cfg.plant),
    }


def run_straight(distance_m: float, speed_m_s: float, *, gyro: bool = True, seed: int = 0,
                 config: EmulatorConfig | None = None,
                 calibrate_ms: int = DEFAULT_CALIBRATE_MS) -> dict[str, Any]:
    """A straight run; ``lateral_deviation_mm[i]`` is the true lateral offset from the start
    line at along-track distance i + 1 m (1 .. floor(|distance|))."""
    cfg = _prepare(config, seed, gyro)
    dev, host = _boot(cfg, gyro, calibrate_ms)
    budget = abs(distance_m) / max(speed_m_s, 1e-3) * 2 + 30
    _, result, track, ticks = _run_move(
        dev, host, CmdStraight, budget, distance=distance_m, speed=speed_m_s)
    marks = list(range(1, math.floor(abs(distance_m)) + 1))
    sign = -1.0 if distance_m < 0 else 1.0
    out = _common(dev, cfg, "straight", seed, gyro, calibrate_ms, ticks, result, track)
    _, _, th = track.final
    out.update({
        "distance_m": distance_m,
        "speed_m_s": speed_m_s,
        "marks_m": marks,
        "lateral_deviation_mm": _lateral_at_marks(track.points, marks, sign),
        "heading_error_deg": {"true": th * _RAD2DEG,
                              "estimated": result.heading_error_mdeg / 1000},
    })
    return out


def _lateral_at_marks(points: Sequence[tuple[float, float, float]], marks: Sequence[int],
                      sign: float) -> list[float]:
    """Lateral offset (mm) where the along-track distance first reaches each mark; a mark
    the robot stopped short of gets the lateral offset at the end."""
    out: list[float] = []
    i = 1
    for mark in marks:
        while i < len(points) and sign * points[i][0] < mark:
            i += 1
        if i >= len(points):
            out.append(points[-1][1] * 1000)
            continue
        a0, l0 = sign * points[i - 1][0], points[i - 1][1]
        a1, l1 = sign * points[i][0], points[i][1]
        f = (mark - a0) / (a1 - a0) if a1 != a0 else 1.0
        out.append((l0 + f * (l1 - l0)) * 1000)
    return out


def run_turn(angle_deg: float, speed_m_s: float = 0.32, *, gyro: bool = True, seed: int = 0,
             config: EmulatorConfig | None = None,
             calibrate_ms: int = DEFAULT_CALIBRATE_MS) -> dict[str, Any]:
    """A turn on the spot; ``actual_angle_deg`` is the true heading change."""
    cfg = _prepare(config, seed, gyro)
    dev, host = _boot(cfg, gyro, calibrate_ms)
    budget = abs(angle_deg) / 180 * math.pi * 0.2 / max(speed_m_s, 1e-3) * 2 + 30
    _, result, track, ticks = _run_move(
        dev, host, CmdTurn, budget, angle=math.radians(angle_deg), speed=speed_m_s)
    x, y, th = track.final
    out = _common(dev, cfg, "turn", seed, gyro, calibrate_ms, ticks, result, track)
    actual = th * _RAD2DEG
    out.update({
        "commanded_angle_deg": angle_deg,
        "speed_m_s": speed_m_s,
        "actual_angle_deg": actual,
        "angle_error_deg": actual - angle_deg,
        "estimated_angle_deg": result.yaw_mdeg / 1000,
        "position_drift_mm": math.hypot(x, y) * 1000,
    })
    return out


def run_scale_calibration(turns: int = 2, speed_m_s: float = 0.32, *, seed: int = 0,
                          config: EmulatorConfig | None = None,
                          calibrate_ms: int = DEFAULT_CALIBRATE_MS) -> dict[str, Any]:
    """The gyro scale calibration with the emulator's truth answering: calibrate the null,
    turn ``turns`` full turns, and compute ``gyro_scale`` from the true end heading error
    (:func:`protocol.scalecal.new_gyro_scale_ppm`). Returns the old and new scale (ppm)."""
    cfg = _prepare(config, seed, True)
    dev, host = _boot(cfg, True, calibrate_ms)
    old = dev.firmware.params["gyro_scale"]
    budget = abs(turns) * 2 * math.pi * 0.2 / max(speed_m_s, 1e-3) * 2 + 30
    _, result, track, _ = _run_move(dev, host, CmdTurn, budget, angle=turns * 2 * math.pi,
                                    speed=speed_m_s)
    true_deg = track.final[2] * _RAD2DEG
    error = (true_deg - 360.0 * turns + 180.0) % 360.0 - 180.0
    new = new_gyro_scale_ppm(old, turns, result.yaw_mdeg / 1000, error)
    return {"kind": "scale_calibration", "seed": seed, "turns": turns,
            "estimated_deg": result.yaw_mdeg / 1000, "true_deg": true_deg,
            "end_error_deg": error, "old_ppm": old, "gyro_scale_ppm": new,
            "unit_scale_truth": dev.plant.gyro.true_scale_factor}


def run_polygon(sides: int, side_m: float, speed_m_s: float = 0.32, closure: bool = True,
                clockwise: bool = False, *, gyro: bool = True, seed: int = 0,
                config: EmulatorConfig | None = None,
                calibrate_ms: int = DEFAULT_CALIBRATE_MS) -> dict[str, Any]:
    """A polygon; the closure gap is the true end pose relative to the true start pose."""
    cfg = _prepare(config, seed, gyro)
    dev, host = _boot(cfg, gyro, calibrate_ms)
    budget = sides * (side_m / max(speed_m_s, 1e-3) + 2 * math.pi * 0.2 / sides
                      / max(speed_m_s, 1e-3)) * 2 + 60
    _, result, track, ticks = _run_move(
        dev, host, CmdPolygon, budget, sides=sides, side=side_m, speed=speed_m_s,
        closure=int(closure), clockwise=int(clockwise))
    x, y, th = track.final
    full = -360.0 if clockwise else 360.0
    step = max(1, -(-len(track.points) // TRACK_POINTS))  # ceil: at most TRACK_POINTS + 1
    pts = track.points[::step]
    if pts[-1] is not track.points[-1]:
        pts.append(track.points[-1])
    out = _common(dev, cfg, "polygon", seed, gyro, calibrate_ms, ticks, result, track)
    out.update({
        "sides": sides,
        "side_m": side_m,
        "speed_m_s": speed_m_s,
        "closure": closure,
        "clockwise": clockwise,
        "closure_gap": {"position_mm": math.hypot(x, y) * 1000,
                        "x_mm": x * 1000, "y_mm": y * 1000,
                        "heading_deg": th * _RAD2DEG - full},
        "estimated_gap": {"x_mm": result.x_mm, "y_mm": result.y_mm,
                          "heading_deg": result.heading_error_mdeg / 1000},
        "track": [[round(px, 4), round(py, 4)] for px, py, _ in pts],
    })
    return out


# ---- command line --------------------------------------------------------------------------


def add_simulate_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Mount ``simulate straight|turn|polygon`` on a CLI; the handler is ``args.func`` (also
    ``args.handler``): ``sys.exit(args.func(args))``."""
    sim = subparsers.add_parser("simulate", help="rerun the paper's experiments in-process",
                                description=__doc__.split("\n\n")[0])
    kinds = sim.add_subparsers(dest="sim_kind", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--json", action="store_true", help="print the result as JSON")
        p.add_argument("--seed", type=int, default=0, help="run seed (0)")
        p.add_argument("--runs", type=int, default=1,
                       help="repeat with seeds seed .. seed+runs-1 (a list of results)")
        p.add_argument("--calibrate-ms", type=int, default=DEFAULT_CALIBRATE_MS,
                       help=f"calibration at rest before the move ({DEFAULT_CALIBRATE_MS})")
        add_error_model_args(p)
        p.set_defaults(func=simulate_main, handler=simulate_main)

    p = kinds.add_parser("straight", help="a straight run with a deviation mark every metre")
    p.add_argument("--distance", type=float, default=10.0, help="metres (10)")
    p.add_argument("--speed", type=float, default=0.48, help="m/s (0.48)")
    common(p)
    p = kinds.add_parser("turn", help="a turn on the spot")
    p.add_argument("--angle", type=float, default=90.0, help="degrees, CCW positive (90)")
    p.add_argument("--speed", type=float, default=0.32, help="wheel speed m/s (0.32)")
    common(p)
    p = kinds.add_parser("polygon", help="a regular polygon (eq. 17 closure by default)")
    p.add_argument("--sides", type=int, default=4, help="number of sides (4)")
    p.add_argument("--side", type=float, default=1.0, help="side length m (1.0)")
    p.add_argument("--speed", type=float, default=0.32, help="m/s (0.32)")
    p.add_argument("--no-closure", action="store_true", help="plain turns, errors accumulate")
    p.add_argument("--clockwise", action="store_true", help="turn right at the corners")
    common(p)
    return sim


def _run_one(args: argparse.Namespace, seed: int) -> dict[str, Any]:
    cfg = config_from_args(args, seed=seed)
    gyro = not args.em_no_gyro
    kw: dict[str, Any] = {"gyro": gyro, "seed": seed, "config": cfg,
                          "calibrate_ms": args.calibrate_ms}
    if args.sim_kind == "straight":
        return run_straight(args.distance, args.speed, **kw)
    if args.sim_kind == "turn":
        return run_turn(args.angle, args.speed, **kw)
    return run_polygon(args.sides, args.side, args.speed, not args.no_closure, args.clockwise,
                       **kw)


def _summary_line(r: dict[str, Any]) -> str:
    if r["kind"] == "straight":
        dev = r["lateral_deviation_mm"]
        last = f"{dev[-1]:+.1f} mm at {r['marks_m'][-1]} m" if dev else "no metre mark"
        return (f"straight seed={r['seed']} gyro={r['gyro']}{_cal_note(r)}: lateral {last}, "
                f"true heading error {r['heading_error_deg']['true']:+.3f} deg, "
                f"{r['duration_s']:.2f} s")
    if r["kind"] == "turn":
        return (f"turn seed={r['seed']} gyro={r['gyro']}{_cal_note(r)}: commanded "
                f"{r['commanded_angle_deg']:.1f} deg, actual {r['actual_angle_deg']:.3f} deg "
                f"(error {r['angle_error_deg']:+.3f} deg)")
    gap = r["closure_gap"]
    return (f"polygon seed={r['seed']} gyro={r['gyro']}{_cal_note(r)} closure={r['closure']}: gap "
            f"{gap['position_mm']:.1f} mm, heading {gap['heading_deg']:+.3f} deg")


def _cal_note(r: dict[str, Any]) -> str:
    """The calibration the run began with (it decides the result: issue 15)."""
    return f" (calibrated {r['calibrate_ms'] / 1000:g} s)" if r["gyro"] else ""


def simulate_main(args: argparse.Namespace) -> int:
    """Handler of ``simulate``: run, print JSON or a summary, return the exit code."""
    if args.runs < 1:
        print("simulate: --runs must be at least 1", file=sys.stderr)
        return 2
    try:
        results = [_run_one(args, args.seed + i) for i in range(args.runs)]
    except (SimulationError, ValueError) as exc:
        print(f"simulate: {exc}", file=sys.stderr)
        return 1
    if args.json:
        payload: Any = results[0] if args.runs == 1 else {"runs": results}
        json.dump(payload, sys.stdout)
        sys.stdout.write("\n")
    else:
        for r in results:
            print(_summary_line(r))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m firmware_emulator.simulate ...`` (the same as ``firmware-emulator simulate``)."""
    parser = argparse.ArgumentParser(prog="firmware-emulator")
    add_simulate_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["simulate", *(sys.argv[1:] if argv is None else argv)])
    return int(args.handler(args))


if __name__ == "__main__":
    sys.exit(main())
