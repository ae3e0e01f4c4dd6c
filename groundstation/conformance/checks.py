"""The conformance checks, one function each, in the order they run.

A check raises :class:`CheckFailed` with what it saw, or :class:`CheckSkipped` when the device
lacks what it needs; returning normally is a pass, with an optional detail string. All timing is
judged in device time (``time_ms``), so the checks hold on an accelerated emulator too.
"""

from __future__ import annotations

import statistics
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import pairwise

import protocol as p
from groundstation.conformance.dut import DeviceUnderTest, Received
from groundstation.link.handshake import HELLO_INTERVAL_S
from protocol.constants import PROTOCOL_MINOR
from protocol.framing import encode_raw_frame
from protocol.messages import clock_ms
from protocol.timing import (
    LOCKSTEP_HOST_GONE_MS,
    LOCKSTEP_WINDOW_MS,
    U32_HALF,
    u32_after,
    u32_diff,
)
from protocol.versions import MINORS, schema_hash_at

R = p.ResultCode


class CheckFailed(Exception):
    """The device did not behave as SPEC.md requires."""


class CheckSkipped(Exception):
    """The check cannot run on this device (it lacks a capability or a precondition)."""


@dataclass
class Context:
    """What the checks share: the device, its identity and its parameters."""

    dut: DeviceUnderTest
    timeout: float  # wall-clock seconds allowed for one reply
    move_timeout: float  # wall-clock seconds allowed for one short move
    info: p.DeviceInfo | None = None
    params: dict[str, p.ParamValue] = field(default_factory=dict)


@dataclass(frozen=True)
class Check:
    name: str
    spec: str
    doc: str
    run: Callable[[Context], str | None]
    moves: bool = False  # drives the robot, so it needs a calibrated gyro first
    fresh: bool = False  # judges the device as opened: nothing may be sent to it before


CHECKS: list[Check] = []


CheckFn = Callable[[Context], str | None]


def check(name: str, spec: str, *, moves: bool = False,
          fresh: bool = False) -> Callable[[CheckFn], CheckFn]:
    """Register a check under ``name``, citing the SPEC.md sections it tests."""

    def wrap(fn: Callable[[Context], str | None]) -> Callable[[Context], str | None]:
        CHECKS.append(Check(name, spec, (fn.__doc__ or "").strip(), fn, moves, fresh))
        return fn

    return wrap


# --- helpers ---------------------------------------------------------------------------------


def _name(code: int) -> str:
    try:
        return R(code).name
    except ValueError:
        return str(code)


def _expect(ack: p.Ack | None, want: p.ResultCode, what: str) -> p.Ack:
    if ack is None:
        raise CheckFailed(f"{what}: no ACK")
    if ack.result != want:
        raise CheckFailed(f"{what}: ACK {_name(ack.result)}, expected {want.name}")
    return ack


def command(ctx: Context, msg_cls: type[p.Message], **fields: int) -> tuple[int, int, p.Ack | None]:
    """Send a command with a fresh request id; (request_id, history index, first ACK)."""
    rid = ctx.dut.request_id()
    start = ctx.dut.count
    ctx.dut.send(msg_cls(request_id=rid, **fields))
    return rid, start, ctx.dut.wait_ack(rid, ctx.timeout, start)


def final_ack(ctx: Context, rid: int, start: int, timeout: float | None = None) -> p.Ack | None:
    return ctx.dut.wait_ack(rid, ctx.move_timeout if timeout is None else timeout, start,
                            final=True)


def param(ctx: Context, name: str) -> int:
    if name not in ctx.params:
        raise CheckSkipped(f"device has no parameter {name}")
    return ctx.params[name].value


def settle(ctx: Context) -> None:
    """Bring the device back to rest and out of estop/failsafe between checks."""
    ctx.dut.beating(True)
    for cls in (p.CmdClearEstop, p.CmdStop):
        rid = ctx.dut.request_id()
        start = ctx.dut.count
        ctx.dut.send(cls(request_id=rid))
        ctx.dut.wait_ack(rid, ctx.timeout, start)
    ctx.dut.wait_msg(p.Telemetry, ctx.move_timeout,
                     where=lambda m: m.cmd_left_mm_s == 0 and m.cmd_right_mm_s == 0
                     and m.meas_left_mm_s == 0 and m.meas_right_mm_s == 0)


def _status_after(ctx: Context, start: int) -> p.DeviceStatus:
    msg = ctx.dut.wait_msg(p.DeviceStatus, 2.5 * ctx.timeout + 1.5, start)
    if not isinstance(msg, p.DeviceStatus):
        raise CheckFailed("no DEVICE_STATUS within 1 s of device time")
    return msg


def _expect_counted(ctx: Context, counter: str, before: int, n: int) -> None:
    """The next DEVICE_STATUS's ``counter`` is ``n`` more than ``before``."""
    after = getattr(_status_after(ctx, ctx.dut.count), counter)
    if after - before != n:
        raise CheckFailed(f"{counter} went {before} -> {after}, expected +{n}")


# --- the checks ------------------------------------------------------------------------------


def _device_info(ctx: Context) -> p.DeviceInfo:
    """HELLO, again every 250 ms until answered, as a host does (SPEC §6): one lost HELLO must
    not fail a check, and an accelerated device holds at t = 0 until a host frame arrives."""
    start = ctx.dut.count
    deadline = time.monotonic() + ctx.timeout
    info = None
    while not isinstance(info, p.DeviceInfo) and (left := deadline - time.monotonic()) > 0:
        ctx.dut.hello()
        info = ctx.dut.wait_msg(p.DeviceInfo, min(HELLO_INTERVAL_S, left), start)
    if not isinstance(info, p.DeviceInfo):
        raise CheckFailed(f"no DEVICE_INFO answered HELLO within {ctx.timeout:g} s")
    return info


HOLD_LISTEN_S = 1.0
"""How long the first check listens, sending nothing, before its HELLO."""
HOLD_RATE = 2.0
HOLD_SLACK_MS = 500
"""Before any host frame the device clock may advance at most ``HOLD_RATE`` times our own
clock plus ``HOLD_SLACK_MS`` (frames buffered before we opened the port, scheduling jitter): a
device at 1x is well inside it even on a loaded host; a free-running accelerated one (10 s in
our 1 s at 10x, hundreds at max) is far outside."""


LOCKSTEP_SILENT_S = 0.6
"""How long lockstep-advertised stays silent: well inside the 1 s 'host gone' rule (SPEC §7),
with room for a loaded host's late wake-up."""
LOCKSTEP_RUN_ON_MS = 250
"""Device time a held device may add once we are silent: its 100 ms window past our last echo,
plus the frames in flight and a period's boundary. A device not held adds 600 ms at 1x."""

@check("hold-at-start", "§7", fresh=True)
def hold_at_start(ctx: Context) -> str:
    """Before any host frame an accelerated device (LOCKSTEP) is held at t = 0: its clock does
    not outrun ours while we send nothing. Runs first, on the port as opened."""
    dut = ctx.dut
    opened = time.monotonic()
    base: list[int] = []  # the first device time seen
    worst = [0, 0.0]  # the largest advance seen, and our time it took

    def outruns(r: Received) -> bool:
        t = None if r.msg is None else clock_ms(r.msg)
        if t is None:
            return False
        if not base or not u32_after(t, base[0]):
            base[:] = [t]  # the first, or the clock went back (a reboot): from here on
            return False
        advance = u32_diff(t, base[0])
        ours = max(0.0, r.host_time - opened)
        if advance > worst[0]:
            worst[:] = [advance, ours]
        return advance > HOLD_RATE * ours * 1000 + HOLD_SLACK_MS

    fast = dut.wait_for(outruns, HOLD_LISTEN_S, start=0)
    listened = time.monotonic() - opened
    frames = sum(1 for r in dut.since(0) if r.msg is not None)
    info = ctx.info = _device_info(ctx)
    seen = (f"{frames} frames, the device clock +{worst[0]} ms in {listened:.1f} s of ours"
            if frames else f"nothing sent in {listened:.1f} s")
    if not info.capabilities & p.Capability.LOCKSTEP:
        return f"no LOCKSTEP: not accelerated, so not held (a board at 1x passes); {seen}"
    _need_1_1(ctx, "the hold at t = 0")
    if fast is not None:
        raise CheckFailed(
            f"LOCKSTEP advertised, but before any host frame the device clock ran "
            f"+{worst[0]} ms in {worst[1]:.2f} s of ours (more than {HOLD_RATE:g}x + "
            f"{HOLD_SLACK_MS} ms): an accelerated device must hold at t = 0 until the first "
            "valid host frame (it holds only after boot: restart a device a host has used)")
    return f"held: {seen}"


@check("handshake", "§6")
def handshake(ctx: Context) -> str:
    """HELLO is answered by DEVICE_INFO of major version 1 with our schema hash."""
    info = ctx.info = _device_info(ctx)
    if info.proto_major != 1:
        raise CheckFailed(f"device reports protocol major {info.proto_major}")
    if info.schema_hash != p.SCHEMA_HASH and not (
            info.proto_minor in MINORS and info.proto_minor < PROTOCOL_MINOR
            and info.schema_hash == schema_hash_at(info.proto_minor)):
        raise CheckFailed(f"schema hash 0x{info.schema_hash:08X} != 0x{p.SCHEMA_HASH:08X}, and "
                          f"not the hash of protocol 1.{info.proto_minor}'s table either")
    ctx.dut.beating(True)
    return (f"{info.firmware_name} {info.fw_major}.{info.fw_minor}.{info.fw_patch} on "
            f"{info.board}, protocol {info.proto_major}.{info.proto_minor}")


@check("handshake-any-version", "§6")
def handshake_any_version(ctx: Context) -> str:
    """A HELLO announcing another version is still answered (so mismatches can be reported)."""
    start = ctx.dut.count
    ctx.dut.send(p.Hello(9, 3, 0x12345678, "conformance-v9"))
    if not isinstance(ctx.dut.wait_msg(p.DeviceInfo, ctx.timeout, start), p.DeviceInfo):
        raise CheckFailed("HELLO announcing version 9 got no DEVICE_INFO")
    ctx.dut.hello()
    return "answered"


@check("heartbeat", "§7")
def heartbeat(ctx: Context) -> str:
    """The device sends HEARTBEAT every 100 ms of its time and echoes our clock."""
    start = ctx.dut.count
    beats: list[p.Heartbeat] = []
    for _ in range(8):
        hb = ctx.dut.wait_msg(p.Heartbeat, ctx.timeout, start)
        if not isinstance(hb, p.Heartbeat):
            raise CheckFailed(f"only {len(beats)} heartbeats")
        beats.append(hb)
        start = next(r.index for r in ctx.dut.since(start) if r.msg is hb) + 1
    gaps = [b.time_ms - a.time_ms for a, b in pairwise(beats)]
    median = statistics.median(gaps)
    if not 80 <= median <= 120:
        raise CheckFailed(f"heartbeat period {median} ms (device time), expected 100")
    if beats[-1].echo_time_ms == 0:
        raise CheckFailed("echo_time_ms stays 0 although we send heartbeats")
    # §7 (1.1, issue 14's item 7): the device echoes the latest HEARTBEAT.time_ms it got from
    # us. Over 700 ms of its time we sent several (every 100 ms of ours, and every 50 ms of
    # its time we see), so the echo moves on, to a time we sent (the first beats may still
    # echo a host before us).
    echoes = [b.echo_time_ms for b in beats]
    if echoes[-1] not in set(ctx.dut.heartbeat_times):
        raise CheckFailed(f"echo_time_ms {echoes[-1]} is no HEARTBEAT.time_ms we sent")
    if len(set(echoes)) == 1:
        raise CheckFailed(f"echo_time_ms stays {echoes[0]} over 8 heartbeats although we sent "
                          "newer ones: it must echo the latest host HEARTBEAT.time_ms")
    return f"period {median:.0f} ms, echo follows our heartbeats"


@check("param-list", "§13")
def param_list(ctx: Context) -> str:
    """PARAM_LIST sends every parameter once, then ACK COMPLETED."""
    rid = ctx.dut.request_id()
    start = ctx.dut.count
    ctx.dut.send(p.ParamList(rid))
    ack = _expect(ctx.dut.wait_ack(rid, 3 * ctx.timeout + 1, start, final=True), R.COMPLETED,
                  "PARAM_LIST")
    values = [r.msg for r in ctx.dut.since(start)
              if isinstance(r.msg, p.ParamValue) and r.msg.request_id == rid]
    if not values:
        raise CheckFailed("no PARAM_VALUE before the ACK")
    count = values[0].count
    ids = {v.param_id for v in values}
    if len(ids) != count:
        raise CheckFailed(f"{len(ids)} distinct parameters for count {count}")
    ctx.params = {v.name: v for v in values}
    missing = sorted(set(p.PARAMS_BY_NAME) - set(ctx.params))
    if missing:
        raise CheckFailed(f"missing parameters: {', '.join(missing)}")
    for v in values:
        if not v.min <= v.value <= v.max:
            raise CheckFailed(f"{v.name}={v.value} outside its own range {v.min}..{v.max}")
    del ack
    return f"{count} parameters"


@check("param-get-set", "§13")
def param_get_set(ctx: Context) -> str:
    """GET and SET answer PARAM_VALUE then COMPLETED; bad ids, read-only and ranges refused."""
    dz = ctx.params.get("dead_zone")
    if dz is None:
        raise CheckSkipped("no dead_zone parameter")
    rid, start, ack = command(ctx, p.ParamGet, param_id=dz.param_id)
    _expect(ack, R.COMPLETED, "PARAM_GET")
    if not any(isinstance(r.msg, p.ParamValue) and r.msg.request_id == rid
               for r in ctx.dut.since(start)):
        raise CheckFailed("PARAM_GET: no PARAM_VALUE")
    rid, start, ack = command(ctx, p.ParamSet, param_id=dz.param_id, value=dz.value)
    _expect(ack, R.COMPLETED, "PARAM_SET in range")
    _, _, ack = command(ctx, p.ParamSet, param_id=dz.param_id, value=dz.max + 1)
    ack = _expect(ack, R.INVALID_ARGUMENT, "PARAM_SET above max")
    if ack.field != 2 or ack.detail != dz.max:
        raise CheckFailed(f"PARAM_SET above max: field {ack.field} detail {ack.detail}, "
                          f"expected field 2 detail {dz.max}")
    ro = next((v for v in ctx.params.values() if v.read_only), None)
    if ro is not None:
        _, _, ack = command(ctx, p.ParamSet, param_id=ro.param_id, value=ro.value)
        _expect(ack, R.READ_ONLY, f"PARAM_SET {ro.name}")
    unused = next(i for i in range(250, 0, -1) if i not in {v.param_id for v in
                                                             ctx.params.values()})
    _, _, ack = command(ctx, p.ParamGet, param_id=unused)
    _expect(ack, R.UNKNOWN_PARAM, f"PARAM_GET {unused}")
    return "get, set, range, read-only and unknown id"


def _round(n: int, d: int) -> int:
    """n / d rounded half away from zero (SPEC §13's ⌊x⌉), in integers."""
    q, r = divmod(abs(n), abs(d))
    q += 2 * r >= abs(d)
    return -q if (n < 0) != (d < 0) else q


def derived_gains(kp: int, ti: int, td: int) -> dict[str, int]:
    """pid_a, pid_b, pid_c as §13 derives them from raw kp, ti, td (T = 10 ms)."""
    period_ms = 10
    q16 = kp << 16
    prop = _round(q16, 1000)
    i = _round(q16 * period_ms, 1000 * ti) if ti else 0
    d = _round(q16 * td, 1000 * period_ms)

    def raw(gain: int) -> int:
        return max(-(1 << 31), min((1 << 31) - 1, _round(gain * 1000, 1 << 16)))

    return {"pid_a": raw(prop + i + d), "pid_b": raw(prop + 2 * d), "pid_c": raw(d)}


def _param_value(ctx: Context, name: str) -> int:
    rid, start, ack = command(ctx, p.ParamGet, param_id=ctx.params[name].param_id)
    _expect(ack, R.COMPLETED, f"PARAM_GET {name}")
    value = next((r.msg for r in ctx.dut.since(start)
                  if isinstance(r.msg, p.ParamValue) and r.msg.request_id == rid), None)
    if value is None:
        raise CheckFailed(f"PARAM_GET {name}: no PARAM_VALUE")
    return value.value


@check("derived-params", "§13")
def derived_params(ctx: Context) -> str:
    """pid_a, pid_b, pid_c are derived from kp, ti, td exactly as §13 says, also after a
    change of kp."""
    names = ("kp", "ti", "td", "pid_a", "pid_b", "pid_c")
    if any(n not in ctx.params for n in names):
        raise CheckSkipped("the device lacks kp, ti, td or pid_a/b/c")

    def compare(values: dict[str, int], when: str) -> None:
        want = derived_gains(values["kp"], values["ti"], values["td"])
        got = {n: values[n] for n in want}
        if got != want:
            raise CheckFailed(f"{when}: {got}, but kp {values['kp']}, ti {values['ti']}, td "
                              f"{values['td']} give {want}")

    compare({n: ctx.params[n].value for n in names}, "listed")
    kp = ctx.params["kp"]
    new = kp.value + 1000 if kp.value + 1000 <= kp.max else kp.value - 1000
    _, _, ack = command(ctx, p.ParamSet, param_id=kp.param_id, value=new)
    _expect(ack, R.COMPLETED, f"PARAM_SET kp {new}")
    try:
        compare({n: _param_value(ctx, n) for n in names}, f"after kp = {new}")
    finally:
        command(ctx, p.ParamSet, param_id=kp.param_id, value=kp.value)
    return "as listed, and after a change of kp"


@check("short-commands", "§8")
def short_commands(ctx: Context) -> str:
    """Stop while idle, pose reset and telemetry rate complete at once."""
    for cls, fields in ((p.CmdStop, {}), (p.CmdResetPose, {}), (p.CmdSetTelemetryRate,
                                                          {"rate_hz": 100})):
        _, _, ack = command(ctx, cls, **fields)
        _expect(ack, R.COMPLETED, cls.DEF.name)
    return "CMD_STOP, CMD_RESET_POSE, CMD_SET_TELEMETRY_RATE"


@check("not-calibrated", "§8")
def not_calibrated(ctx: Context) -> str:
    """Before any calibration, a gyro move is refused NOT_CALIBRATED."""
    st = _status_after(ctx, ctx.dut.count)
    if st.flags & p.StatusFlags.CALIBRATED:
        raise CheckSkipped("the device was already calibrated before the suite ran")
    if not st.flags & p.StatusFlags.GYRO_ENABLED:
        raise CheckSkipped("gyro_enabled is 0 on this device")
    _, _, ack = command(ctx, p.CmdStraight, distance_mm=100, speed_mm_s=100)
    _expect(ack, R.NOT_CALIBRATED, "gyro move before calibration")
    return "refused"


@check("unsupported", "§8")
def unsupported(ctx: Context) -> str:
    """A device without a capability refuses the command that needs it with UNSUPPORTED."""
    caps = ctx.info.capabilities if ctx.info is not None else 0
    if caps & p.Capability.POLYGON_CLOSURE:
        raise CheckSkipped("the device has every capability a v1 command needs")
    _, _, ack = command(ctx, p.CmdPolygon, sides=3, side_mm=100, speed_mm_s=100, closure=1,
                        clockwise=0)
    _expect(ack, R.UNSUPPORTED, "polygon closure without POLYGON_CLOSURE")
    return "refused"


@check("calibrate", "§9")
def calibrate(ctx: Context) -> str:
    """CMD_CALIBRATE at rest: ACCEPTED, then COMPLETED, and the CALIBRATED flag is set."""
    rid, start, ack = command(ctx, p.CmdCalibrate, duration_ms=500)
    _expect(ack, R.ACCEPTED, "CMD_CALIBRATE")
    _expect(final_ack(ctx, rid, start), R.COMPLETED, "CMD_CALIBRATE final")
    st = _status_after(ctx, ctx.dut.count)
    if not st.flags & p.StatusFlags.CALIBRATED:
        raise CheckFailed("CALIBRATED flag not set after calibration")
    return f"null {st.gyro_null_counts} counts"


def _run_move(ctx: Context, msg_cls: type[p.Message], **fields: int) -> tuple[p.Ack, p.MoveResult,
                                                                              list]:
    rid, start, ack = command(ctx, msg_cls, **fields)
    _expect(ack, R.ACCEPTED, msg_cls.DEF.name)
    fin = _expect(final_ack(ctx, rid, start), R.COMPLETED, f"{msg_cls.DEF.name} final")
    seen = ctx.dut.since(start)
    results = [r.msg for r in seen if isinstance(r.msg, p.MoveResult) and r.msg.request_id == rid]
    if len(results) != 1:
        raise CheckFailed(f"{len(results)} MOVE_RESULT for one move")
    order = [r.index for r in seen if r.msg is results[0] or r.msg is fin]
    if order != sorted(order) or seen[[r.msg for r in seen].index(results[0])].index > max(order):
        raise CheckFailed("MOVE_RESULT must come before the final ACK")
    return fin, results[0], seen


@check("straight", "§8, §9", moves=True)
def straight(ctx: Context) -> str:
    """A short straight move: ACCEPTED, progress, MOVE_RESULT, COMPLETED, about the distance."""
    _, result, seen = _run_move(ctx, p.CmdStraight, distance_mm=400, speed_mm_s=200)
    if not any(isinstance(r.msg, p.MoveProgress) for r in seen):
        raise CheckFailed("no MOVE_PROGRESS during the move")
    progress = [r.msg for r in seen if isinstance(r.msg, p.Ack) and r.msg.result == R.IN_PROGRESS]
    if not progress:
        raise CheckFailed("no ACK IN_PROGRESS during a move of over a second")
    if any(not 0 <= a.progress <= 100 for a in progress):
        raise CheckFailed("IN_PROGRESS progress outside 0..100 %")
    if not any(isinstance(r.msg, p.Telemetry) and r.msg.cmd_left_mm_s > 0 for r in seen):
        raise CheckFailed("no TELEMETRY showing the wheels commanded")
    if abs(result.distance_mm - 400) > 20:
        raise CheckFailed(f"travelled {result.distance_mm} mm of 400")
    return f"{result.distance_mm} mm, heading error {result.heading_error_mdeg} mdeg"


@check("turn", "§9", moves=True)
def turn(ctx: Context) -> str:
    """A fixed-angle turn completes within the turn tolerance."""
    _, result, _ = _run_move(ctx, p.CmdTurn, angle_mdeg=45_000, speed_mm_s=200)
    tol = ctx.params["turn_tolerance"].value if "turn_tolerance" in ctx.params else 1000
    if abs(result.heading_error_mdeg) > tol + 100:
        raise CheckFailed(f"heading error {result.heading_error_mdeg} mdeg > tolerance {tol}")
    return f"yaw {result.yaw_mdeg} mdeg for 45000"


@check("polygon", "§9", moves=True)
def polygon(ctx: Context) -> str:
    """A small triangle with closure completes all six segments."""
    _, result, _ = _run_move(ctx, p.CmdPolygon, sides=3, side_mm=150, speed_mm_s=250, closure=1,
                             clockwise=0)
    if result.segments_done != 6:
        raise CheckFailed(f"{result.segments_done} segments done of 6")
    return f"gap ({result.x_mm}, {result.y_mm}) mm"


@check("busy-and-stop", "§8", moves=True)
def busy_and_stop(ctx: Context) -> str:
    """A second move while moving is REJECTED_BUSY; CMD_STOP ends the move ABORTED_STOP."""
    rid, start, ack = command(ctx, p.CmdStraight, distance_mm=2_000, speed_mm_s=200)
    _expect(ack, R.ACCEPTED, "first move")
    _, _, ack2 = command(ctx, p.CmdStraight, distance_mm=100, speed_mm_s=100)
    _expect(ack2, R.REJECTED_BUSY, "second move")
    _, _, ack3 = command(ctx, p.CmdCalibrate, duration_ms=200)
    _expect(ack3, R.REJECTED_BUSY, "calibration while moving")
    _, _, stop = command(ctx, p.CmdStop)
    _expect(stop, R.COMPLETED, "CMD_STOP")
    _expect(final_ack(ctx, rid, start), R.ABORTED_STOP, "stopped move")
    return "REJECTED_BUSY, ABORTED_STOP"


@check("estop", "§8", moves=True)
def estop(ctx: Context) -> str:
    """CMD_ESTOP cuts the wheels, latches, refuses moves until CMD_CLEAR_ESTOP."""
    rid, start, ack = command(ctx, p.CmdStraight, distance_mm=2_000, speed_mm_s=200)
    _expect(ack, R.ACCEPTED, "move")
    _, e_start, e = command(ctx, p.CmdEstop)
    _expect(e, R.COMPLETED, "CMD_ESTOP")
    _expect(final_ack(ctx, rid, start), R.ABORTED_ESTOP, "move under estop")
    cut = ctx.dut.wait_msg(p.Telemetry, ctx.timeout, e_start,
                           lambda m: m.cmd_left_mm_s == 0 and m.cmd_right_mm_s == 0)
    if cut is None:
        raise CheckFailed("wheel commands not zero after the emergency stop")
    _, _, denied = command(ctx, p.CmdStraight, distance_mm=100, speed_mm_s=100)
    _expect(denied, R.DENIED_ESTOP, "move while latched")
    _, _, clear = command(ctx, p.CmdClearEstop)
    _expect(clear, R.COMPLETED, "CMD_CLEAR_ESTOP")
    return "cut, latched, DENIED_ESTOP, cleared"


@check("invalid-arguments", "§8")
def invalid_arguments(ctx: Context) -> str:
    """Every out-of-range field is refused INVALID_ARGUMENT naming the field."""
    cases: list[tuple[type[p.Message], dict[str, int], int]] = []
    for cls in (p.CmdStraight, p.CmdTurn, p.CmdPolygon, p.CmdCalibrate, p.CmdSetTelemetryRate):
        good = {"CMD_STRAIGHT": {"distance_mm": 100, "speed_mm_s": 100},
                "CMD_TURN": {"angle_mdeg": 1000, "speed_mm_s": 100},
                "CMD_POLYGON": {"sides": 3, "side_mm": 100, "speed_mm_s": 100, "closure": 0,
                                "clockwise": 0},
                "CMD_CALIBRATE": {"duration_ms": 500},
                "CMD_SET_TELEMETRY_RATE": {"rate_hz": 100}}[cls.DEF.name]
        for index, f in enumerate(cls.DEF.fields[1:], start=1):
            lo, hi = f.range
            tlo, thi = f.type_range
            for bad in (lo - 1, hi + 1):
                if tlo <= bad <= thi:
                    cases.append((cls, {**good, f.name: bad}, index))
    if "max_speed" in ctx.params:
        cases.append((p.CmdStraight, {"distance_mm": 100,
                                      "speed_mm_s": ctx.params["max_speed"].value + 1}, 2))
    for cls, fields, index in cases:
        _, _, ack = command(ctx, cls, **fields)
        ack = _expect(ack, R.INVALID_ARGUMENT, f"{cls.DEF.name} {fields}")
        if ack.field != index:
            raise CheckFailed(f"{cls.DEF.name} {fields}: field {ack.field}, expected {index}")
    return f"{len(cases)} out-of-range commands refused"


@check("duplicates", "§8", moves=True)
def duplicates(ctx: Context) -> str:
    """A retransmitted command is answered but executed once."""
    before = _status_after(ctx, ctx.dut.count).duplicates
    rid = ctx.dut.request_id()
    start = ctx.dut.count
    msg = p.CmdStraight(request_id=rid, distance_mm=150, speed_mm_s=250)
    ctx.dut.send(msg)
    ctx.dut.send(msg, flags=p.FrameFlags.RETRANSMIT)
    ctx.dut.send(msg, flags=p.FrameFlags.RETRANSMIT)
    _expect(final_ack(ctx, rid, start), R.COMPLETED, "duplicated move")
    results = [r.msg for r in ctx.dut.since(start)
               if isinstance(r.msg, p.MoveResult) and r.msg.request_id == rid]
    if len(results) != 1:
        raise CheckFailed(f"{len(results)} MOVE_RESULTs: the command ran more than once")
    if abs(results[0].distance_mm - 150) > 20:
        raise CheckFailed(f"travelled {results[0].distance_mm} mm for one 150 mm move")
    # Repeating it after completion re-sends the final ACK and does not move again.
    again = ctx.dut.count
    ctx.dut.send(msg, flags=p.FrameFlags.RETRANSMIT)
    ack = ctx.dut.wait_ack(rid, ctx.timeout, again)
    _expect(ack, R.COMPLETED, "repeat after completion")
    _expect_counted(ctx, "duplicates", before, 3)
    return "3 repeats answered, executed once"


def _still_answers(ctx: Context, what: str) -> None:
    pdef = next(iter(ctx.params.values()), None)
    _, _, ack = command(ctx, p.ParamGet, param_id=pdef.param_id if pdef else 1)
    if ack is None:
        raise CheckFailed(f"no answer after {what}")


@check("unknown-ids", "§4, §5")
def unknown_ids(ctx: Context) -> str:
    """Unknown message ids are counted and skipped; the device keeps answering."""
    before = _status_after(ctx, ctx.dut.count).unknown_ids
    for msg_id in (0x7E, 0x7F, 0xFE):
        ctx.dut.send_raw(encode_raw_frame(1, msg_id, 0, 0, b"\x01\x02\x03"))
    _still_answers(ctx, "unknown ids")
    _expect_counted(ctx, "unknown_ids", before, 3)
    return "3 counted"


@check("corruption", "§4")
def corruption(ctx: Context) -> str:
    """Bad CRCs, bad COBS and garbage between frames are counted; the device keeps answering."""
    st = _status_after(ctx, ctx.dut.count)
    ctx.dut.send_raw(encode_raw_frame(1, p.Heartbeat.MSG_ID, 0, 0, bytes(10), crc_xor=0x0101))
    ctx.dut.send_raw(b"\x05\x11\x22\x00")  # COBS promising more bytes than follow
    ctx.dut.send_raw(bytes(range(1, 200)) + b"\x00")  # garbage: a COBS run past its end
    _still_answers(ctx, "corrupt frames")
    after = _status_after(ctx, ctx.dut.count)
    if after.crc_errors - st.crc_errors < 1 or after.framing_errors - st.framing_errors < 2:
        raise CheckFailed(f"crc_errors +{after.crc_errors - st.crc_errors}, framing_errors "
                          f"+{after.framing_errors - st.framing_errors}")
    return "counted and skipped"


@check("frame-size", "§3, §4")
def frame_size(ctx: Context) -> str:
    """A maximum-size frame (extra trailing bytes) is accepted; an oversized run is skipped."""
    pdef = next(iter(ctx.params.values()), None)
    if pdef is None:
        raise CheckSkipped("no parameters known")
    rid = ctx.dut.request_id()
    payload = struct.pack("<HB", rid, pdef.param_id) + b"\xa5" * (247 - 3)
    start = ctx.dut.count
    ctx.dut.send_raw(encode_raw_frame(1, p.ParamGet.MSG_ID, 0, 0, payload))
    ack = ctx.dut.wait_ack(rid, ctx.timeout, start)
    _expect(ack, R.COMPLETED, "247-byte PARAM_GET")
    before = _status_after(ctx, ctx.dut.count).length_errors
    ctx.dut.send_raw(b"\x42" * 400 + b"\x00")
    _still_answers(ctx, "an oversized run")
    _expect_counted(ctx, "length_errors", before, 1)
    return "256-byte frame accepted, oversized run counted once"


@check("sequence-wrap", "§3")
def sequence_wrap(ctx: Context) -> str:
    """Our sequence numbers wrap without gaps counted; the device's wrap too."""
    before = _status_after(ctx, ctx.dut.count).seq_gaps
    for _ in range(300):
        ctx.dut.send(p.Heartbeat(0, ctx.dut.device_time_ms, 0, 0))
    after = _status_after(ctx, ctx.dut.count).seq_gaps
    if after != before:
        raise CheckFailed(f"device counted {after - before} gaps over a clean wrap")
    seqs = [r.item.seq for r in ctx.dut.since(0) if r.msg is not None]
    wraps = sum(1 for a, b in pairwise(seqs) if a == 255 and b == 0)
    if wraps == 0:
        raise CheckFailed("the device's sequence number never wrapped 255 -> 0")
    return f"device wrapped {wraps} times"


@check("failsafe", "§7", moves=True)
def failsafe(ctx: Context) -> str:
    """Silence stops a move within failsafe_timeout (device time); a heartbeat recovers."""
    timeout_ms = param(ctx, "failsafe_timeout")
    rid, start, ack = command(ctx, p.CmdStraight, distance_mm=5_000, speed_mm_s=200)
    _expect(ack, R.ACCEPTED, "move")
    ctx.dut.wait_msg(p.Telemetry, ctx.timeout, start, lambda m: m.cmd_left_mm_s > 0)
    ctx.dut.beating(False)
    silent_from = ctx.dut.device_time_ms
    fin = final_ack(ctx, rid, start, timeout=ctx.move_timeout)
    _expect(fin, R.ABORTED_FAILSAFE, "move during silence")
    ev = ctx.dut.wait_msg(p.Event, ctx.timeout, start,
                          lambda m: m.code == p.EventCode.FAILSAFE_ENTERED)
    if not isinstance(ev, p.Event):
        raise CheckFailed("no EVENT FAILSAFE_ENTERED")
    delay = ev.time_ms - silent_from
    if not timeout_ms - 50 <= delay <= timeout_ms + 150:
        raise CheckFailed(f"failsafe after {delay} ms of silence, timeout is {timeout_ms} ms")
    stopped = ctx.dut.wait_msg(p.Telemetry, ctx.timeout, start,
                               lambda m: m.cmd_left_mm_s == 0 and m.cmd_right_mm_s == 0)
    if stopped is None:
        raise CheckFailed("wheels still commanded in failsafe")
    # Still silent: a device in lockstep is held by our stale echo from the moment this
    # command shows us alive again, and its ACK leaves once it counts us gone once more.
    rid, start = ctx.dut.request_id(), ctx.dut.count
    ctx.dut.send(p.CmdStraight(request_id=rid, distance_mm=100, speed_mm_s=100))
    denied = ctx.dut.wait_ack(rid, ctx.timeout + LOCKSTEP_HOST_GONE_MS / 1e3, start)
    _expect(denied, R.DENIED_FAILSAFE, "move before any heartbeat")
    cleared_from = ctx.dut.count
    ctx.dut.beating(True)
    if ctx.dut.wait_msg(p.Event, ctx.timeout + 1, cleared_from,
                        lambda m: m.code == p.EventCode.FAILSAFE_CLEARED) is None:
        raise CheckFailed("heartbeats did not clear failsafe")
    return f"entered after {delay} ms (timeout {timeout_ms} ms), cleared by heartbeat"


def _telemetry_period(ctx: Context, n: int = 12) -> float | None:
    start = ctx.dut.count
    times: list[int] = []
    while len(times) < n:
        t = ctx.dut.wait_msg(p.Telemetry, ctx.timeout, start)
        if t is None:
            return None
        times.append(t.time_ms)
        start = next(r.index for r in ctx.dut.since(start) if r.msg is t) + 1
    return statistics.median(b - a for a, b in pairwise(times))


@check("telemetry-rate", "§10")
def telemetry_rate(ctx: Context) -> str:
    """Telemetry follows CMD_SET_TELEMETRY_RATE: 50 Hz, 10 Hz, off, then back."""
    original = ctx.params["telemetry_rate"].value if "telemetry_rate" in ctx.params else 100
    seen = []
    for rate in (50, 10):
        _, _, ack = command(ctx, p.CmdSetTelemetryRate, rate_hz=rate)
        _expect(ack, R.COMPLETED, f"rate {rate}")
        ctx.dut.wait_msg(p.Telemetry, ctx.timeout)  # one frame already queued at the old rate
        period = _telemetry_period(ctx)
        if period is None or abs(period - 1000 / rate) > 2:
            raise CheckFailed(f"rate {rate} Hz: period {period} ms")
        seen.append(f"{rate} Hz -> {period:.0f} ms")
    _, _, ack = command(ctx, p.CmdSetTelemetryRate, rate_hz=0)
    _expect(ack, R.COMPLETED, "rate 0")
    mark = ctx.dut.count
    hb = None
    for _ in range(6):  # 500 ms of device time by its heartbeats
        hb = ctx.dut.wait_msg(p.Heartbeat, ctx.timeout, mark if hb is None else None)
    late = [r for r in ctx.dut.since(mark) if isinstance(r.msg, p.Telemetry)]
    if len(late) > 1:
        raise CheckFailed(f"{len(late)} TELEMETRY frames at rate 0")
    _, _, ack = command(ctx, p.CmdSetTelemetryRate, rate_hz=max(original, 1))
    _expect(ack, R.COMPLETED, "restore rate")
    return ", ".join(seen) + ", 0 Hz -> none"


@check("version-mismatch", "§4, §5")
def version_mismatch(ctx: Context) -> str:
    """A frame of another major version is counted as a version error, not answered."""
    before = _status_after(ctx, ctx.dut.count).version_errors
    rid = ctx.dut.request_id()
    start = ctx.dut.count
    ctx.dut.send_raw(p.encode_frame(p.CmdStop(rid), 0, version=2))
    if ctx.dut.wait_ack(rid, ctx.timeout / 2, start) is not None:
        raise CheckFailed("the device executed a version-2 frame")
    _still_answers(ctx, "a version-2 frame")
    after = _status_after(ctx, ctx.dut.count).version_errors
    if after - before != 1:
        raise CheckFailed(f"version_errors +{after - before}, expected +1")
    return "counted, not executed"


# --- protocol 1.1 (issue 14) ------------------------------------------------------------------


def _minor(ctx: Context) -> int:
    return ctx.info.proto_minor if ctx.info is not None else 0


def _need_1_1(ctx: Context, what: str) -> None:
    if _minor(ctx) < 1:
        raise CheckSkipped(f"{what} is a protocol 1.1 rule; the device speaks 1.{_minor(ctx)}")


@check("unknown-id-sequence", "§3, §4")
def unknown_id_sequence(ctx: Context) -> str:
    """A CRC-valid frame of an unknown id is not a loss: its sequence number counts as seen."""
    _need_1_1(ctx, "an unknown id's sequence number counting as seen")
    before = _status_after(ctx, ctx.dut.count)
    with ctx.dut.write_lock:  # no heartbeat between: the sequence numbers are ours to set
        ctx.dut.send(p.Heartbeat(0, ctx.dut.device_time_ms, 0, 0))
        for msg_id in (0x7E, 0x7F):
            ctx.dut.send_raw(encode_raw_frame(1, msg_id, ctx.dut.next_seq(), 0, b"\x01\x02"))
        ctx.dut.send(p.Heartbeat(0, ctx.dut.device_time_ms, 0, 0))
    _still_answers(ctx, "unknown ids")
    after = _status_after(ctx, ctx.dut.count)
    if after.unknown_ids - before.unknown_ids != 2:
        raise CheckFailed(f"unknown_ids +{after.unknown_ids - before.unknown_ids}, expected +2")
    if after.seq_gaps != before.seq_gaps:
        raise CheckFailed(f"seq_gaps +{after.seq_gaps - before.seq_gaps} for 2 frames of "
                          "unknown ids that were sent, not lost")
    return "2 unknown ids counted, no sequence gap"


@check("lockstep-advertised", "§7")
def lockstep_advertised(ctx: Context) -> str:
    """LOCKSTEP is advertised only when it is in force: a device that advertises it stops
    within its window once we go silent (before the 1 s after which it counts us as gone)."""
    _need_1_1(ctx, "advertising LOCKSTEP only when in force")
    caps = ctx.info.capabilities if ctx.info is not None else 0
    first = ctx.dut.wait_msg(p.Telemetry, ctx.timeout)
    if not isinstance(first, p.Telemetry):
        raise CheckFailed("no TELEMETRY")
    t0 = time.monotonic()
    last = ctx.dut.wait_msg(p.Telemetry, ctx.timeout + 2, where=lambda m: (
        time.monotonic() - t0 >= 1.0 or u32_diff(m.time_ms, first.time_ms) >= 5000))
    if not isinstance(last, p.Telemetry):
        raise CheckFailed("TELEMETRY stopped")
    rate = u32_diff(last.time_ms, first.time_ms) / 1e3 / (time.monotonic() - t0)
    clock = f"clock {rate:.2f}x real time"
    if not caps & p.Capability.LOCKSTEP:
        return f"{clock}, LOCKSTEP off"
    # Silent for SILENT_S of wall time: a device in lockstep runs at most its window past our
    # last echo and waits there; one that only advertises it runs on at its own pace (at 1x,
    # SILENT_S of device time). The rate alone cannot tell them apart: an emulated chip at
    # --speedup max may run slower than real time and still be held by our heartbeats.
    ctx.dut.beating(False)
    try:
        start = ctx.dut.device_time_ms

        def ran_on(r: Received) -> bool:
            t = clock_ms(r.msg) if r.msg is not None else None
            return t is not None and LOCKSTEP_RUN_ON_MS < u32_diff(t, start) < U32_HALF

        escaped = ctx.dut.wait_for(ran_on, LOCKSTEP_SILENT_S)
        ran = u32_diff(ctx.dut.device_time_ms, start)
    finally:
        ctx.dut.beating(True)
    if escaped is not None:
        raise CheckFailed(f"LOCKSTEP advertised, but silent for {LOCKSTEP_SILENT_S:.1f} s the "
                          f"device clock ran on {ran} ms (held: at most its "
                          f"{LOCKSTEP_WINDOW_MS} ms window, {LOCKSTEP_RUN_ON_MS} ms allowed); "
                          f"{clock}")
    return f"{clock}, LOCKSTEP on and held {ran} ms after our last heartbeat"


def _wait_stalled(ctx: Context, quiet_s: float = 0.05, limit_s: float = 0.5) -> None:
    """Until no device frame with a later time has come for ``quiet_s`` (a device in lockstep
    at its window's edge), at most ``limit_s``: well inside the 1 s 'host gone' rule."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        def later(r: Received, held: int = ctx.dut.device_time_ms) -> bool:
            return r.msg is not None and clock_ms(r.msg) not in (None, held)

        if ctx.dut.wait_for(later, quiet_s) is None:
            return


@check("ack-deadline", "§8")
def ack_deadline(ctx: Context) -> str:
    """ACK.time_ms shows each command handled within one servo period of its arrival."""
    _need_1_1(ctx, "ACK.time_ms")
    lockstep = bool(ctx.info is not None and ctx.info.capabilities & p.Capability.LOCKSTEP)
    pdef = next(iter(ctx.params.values()), None)
    delays: list[int] = []
    for _ in range(7):
        if lockstep:
            # An accelerated device runs up to 100 ms ahead of our echo: silent, it waits at
            # the window's edge, so the device time seen is the time at which our frame
            # arrives (well inside the 1 s after which it would count us as gone).
            ctx.dut.beating(False)
            _wait_stalled(ctx)
        else:
            ctx.dut.wait_msg(p.Telemetry, ctx.timeout)  # send just after a fresh device time
        seen = ctx.dut.device_time_ms
        rid, start, ack = command(ctx, p.ParamGet, param_id=pdef.param_id if pdef else 1)
        ctx.dut.beating(True)
        if ack is None:
            ack = ctx.dut.wait_ack(rid, ctx.timeout, start)
        if ack is None:
            raise CheckFailed("PARAM_GET: no ACK")
        if ack.time_ms == 0:
            raise CheckFailed("ACK.time_ms is 0 from a 1.1 device")
        delays.append(u32_diff(ack.time_ms, seen))
    if any(d >= U32_HALF for d in delays):
        raise CheckFailed("ACK.time_ms earlier than the device time seen before the command")
    median = statistics.median(delays)
    # 10 ms of deadline, 30 ms for the age of the time seen, the command's way to the UART
    # (an adapter's or the emulator's line entry: up to a period) and its wire time (§8)
    if median > 40:
        raise CheckFailed(f"ACK.time_ms a median {median:.0f} ms after the device time seen "
                          "when sending: later than one servo period after arrival")
    return f"handled {median:.0f} ms (median) after the device time seen, {len(delays)} ACKs"


@check("param-list-accepted", "§8, §10, §13")
def param_list_accepted(ctx: Context) -> str:
    """PARAM_LIST is ACCEPTED at once, then its values paced without a TX overflow."""
    _need_1_1(ctx, "PARAM_LIST as a long command")
    before = _status_after(ctx, ctx.dut.count)
    rid, start, ack = command(ctx, p.ParamList)
    first = _expect(ack, R.ACCEPTED, "PARAM_LIST's first ACK")
    _expect(ctx.dut.wait_ack(rid, 3 * ctx.timeout + 2, start, final=True), R.COMPLETED,
            "PARAM_LIST")
    seen = ctx.dut.since(start)
    order = [r.msg for r in seen if (isinstance(r.msg, (p.Ack, p.ParamValue))
                                     and r.msg.request_id == rid)]
    if order[0] is not first:
        raise CheckFailed("a PARAM_VALUE came before ACCEPTED")
    values = [m for m in order if isinstance(m, p.ParamValue)]
    after = _status_after(ctx, ctx.dut.count)
    if after.tx_overflows != before.tx_overflows:
        raise CheckFailed(f"tx_overflows +{after.tx_overflows - before.tx_overflows} while "
                          "sending the list on a clean line: it is not paced")
    return f"ACCEPTED, {len(values)} values, COMPLETED, no TX overflow"


@check("result-recovery", "§8", moves=True)
def result_recovery(ctx: Context) -> str:
    """A retransmitted move that ended gets MOVE_RESULT and its final ACK again, flagged."""
    _need_1_1(ctx, "re-sending MOVE_RESULT")
    rid = ctx.dut.request_id()
    start = ctx.dut.count
    msg = p.CmdStraight(request_id=rid, distance_mm=120, speed_mm_s=250)
    ctx.dut.send(msg)
    _expect(final_ack(ctx, rid, start), R.COMPLETED, "move")
    results = [r.msg for r in ctx.dut.since(start)
               if isinstance(r.msg, p.MoveResult) and r.msg.request_id == rid]
    if len(results) != 1:
        raise CheckFailed(f"{len(results)} MOVE_RESULTs for one move")
    again = ctx.dut.count
    ctx.dut.send(msg, flags=p.FrameFlags.RETRANSMIT)
    ack = _expect(ctx.dut.wait_ack(rid, ctx.timeout, again), R.COMPLETED, "retransmission")
    answer = [r for r in ctx.dut.since(again)
              if isinstance(r.msg, (p.MoveResult, p.Ack)) and r.msg.request_id == rid]
    kinds = [type(r.msg).__name__ for r in answer[:2]]
    if kinds != ["MoveResult", "Ack"]:
        raise CheckFailed(f"the retransmission got {kinds}, expected MOVE_RESULT then ACK")
    if answer[0].msg != results[0]:
        raise CheckFailed("the MOVE_RESULT re-sent differs from the original")
    if not all(r.item.flags & p.FrameFlags.RETRANSMIT for r in answer[:2]):
        raise CheckFailed("the answer from memory lacks flag RETRANSMIT")
    del ack
    return "MOVE_RESULT and final ACK re-sent, flagged RETRANSMIT"


def _memory_answer(ctx: Context, rid: int, start: int, what: str) -> p.Ack:
    """The ACK flagged RETRANSMIT that answers a retransmission of ``rid`` (sent at ``start``)."""
    r = ctx.dut.wait_for(lambda r: isinstance(r.msg, p.Ack) and r.msg.request_id == rid
                         and bool(r.item.flags & p.FrameFlags.RETRANSMIT), ctx.timeout, start)
    if r is None or not isinstance(r.msg, p.Ack):
        raise CheckFailed(f"{what}: no ACK flagged RETRANSMIT answered it from memory")
    return r.msg


@check("running-retransmission", "§8", moves=True)
def running_retransmission(ctx: Context) -> str:
    """A retransmitted running move is answered from memory: its latest ACK (ACCEPTED, then
    IN_PROGRESS), flagged RETRANSMIT, and not started again."""
    _need_1_1(ctx, "the answer to a retransmitted running move")
    rid = ctx.dut.request_id()
    start = ctx.dut.count
    msg = p.CmdStraight(request_id=rid, distance_mm=2_000, speed_mm_s=200)
    ctx.dut.send(msg)
    _expect(ctx.dut.wait_ack(rid, ctx.timeout, start), R.ACCEPTED, "move")
    again = ctx.dut.count
    ctx.dut.send(msg, flags=p.FrameFlags.RETRANSMIT)
    first = _memory_answer(ctx, rid, again, "a retransmission just after ACCEPTED")
    if first.result not in (R.ACCEPTED, R.IN_PROGRESS):
        raise CheckFailed(f"a retransmission of a running move got {_name(first.result)}, "
                          "expected its latest ACK (ACCEPTED or IN_PROGRESS)")
    live = ctx.dut.wait_msg(p.Ack, ctx.timeout + 1.5, again, lambda m: (
        isinstance(m, p.Ack) and m.request_id == rid and m.result == R.IN_PROGRESS))
    if not isinstance(live, p.Ack):
        raise CheckFailed("no IN_PROGRESS within a second of device time (§8)")
    again = ctx.dut.count
    ctx.dut.send(msg, flags=p.FrameFlags.RETRANSMIT)
    later = _memory_answer(ctx, rid, again, "a retransmission after IN_PROGRESS")
    if later.result != R.IN_PROGRESS or later.progress < live.progress:
        raise CheckFailed(f"after IN_PROGRESS {live.progress} %, a retransmission got "
                          f"{_name(later.result)} {later.progress} %: expected the latest "
                          "IN_PROGRESS")
    busy = [r for r in ctx.dut.since(start) if isinstance(r.msg, p.Ack)
            and r.msg.request_id == rid and r.msg.result == R.REJECTED_BUSY]
    _, _, stop = command(ctx, p.CmdStop)
    _expect(stop, R.COMPLETED, "CMD_STOP")
    _expect(final_ack(ctx, rid, start), R.ABORTED_STOP, "the move, stopped")
    if busy:
        raise CheckFailed("a retransmission was executed again (REJECTED_BUSY)")
    return (f"{_name(first.result)}, then IN_PROGRESS {later.progress} %, both flagged "
            "RETRANSMIT")


@check("zero-ids", "§8, §13")
def zero_ids(ctx: Context) -> str:
    """request_id 0 and param_id 0 are refused INVALID_ARGUMENT naming the field (detail 1)."""
    start = ctx.dut.count
    ctx.dut.send(p.CmdStop(request_id=0))
    ack = _expect(ctx.dut.wait_ack(0, ctx.timeout, start), R.INVALID_ARGUMENT, "request_id 0")
    if (ack.field, ack.detail) != (0, 1):
        raise CheckFailed(f"request_id 0: field {ack.field} detail {ack.detail}, expected 0, 1")
    _, _, ack = command(ctx, p.ParamGet, param_id=0)
    ack = _expect(ack, R.INVALID_ARGUMENT, "PARAM_GET param_id 0")
    if (ack.field, ack.detail) != (1, 1):
        raise CheckFailed(f"param_id 0: field {ack.field} detail {ack.detail}, expected 1, 1")
    return "INVALID_ARGUMENT field 0 / field 1, detail 1"


@check("foreign-hello", "§4, §6")
def foreign_hello(ctx: Context) -> str:
    """A HELLO framed in major version 2 is answered DEVICE_INFO and counted a version error."""
    before = _status_after(ctx, ctx.dut.count).version_errors
    start = ctx.dut.count
    ctx.dut.send_raw(p.encode_frame(p.Hello(2, 0, 0, "conformance-v2"), 0, version=2))
    info = ctx.dut.wait_msg(p.DeviceInfo, ctx.timeout, start)
    if not isinstance(info, p.DeviceInfo):
        raise CheckFailed("a version-2 HELLO got no DEVICE_INFO (§6 step 2)")
    after = _status_after(ctx, ctx.dut.count).version_errors
    if after - before != 1:
        raise CheckFailed(f"version_errors +{after - before} for a version-2 HELLO, expected +1")
    return "answered, counted as a version error"
