"""A tiny scripted device for link-layer tests, and pty helpers.

It speaks just enough of the protocol: HELLO -> DEVICE_INFO (optionally crafted: another major
version in the frame, another schema hash), heartbeats, periodic TELEMETRY, every command with
duplicate suppression over the last 16 (request_id, command_id) pairs, long commands with
ACCEPTED / IN_PROGRESS / MOVE_PROGRESS / MOVE_RESULT / final ACK, and a few parameters. It counts
how often each command was *executed*, which is what the retry tests assert on.
"""

from __future__ import annotations

import contextlib
import os
import pty
import select
import threading
import tty
from collections import Counter, OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field

import protocol as p
from groundstation.link import Link
from groundstation.link.transport import MemoryTransport


class PtyPort:
    """The device end of a pty pair: the host opens :attr:`path` with pyserial."""

    def __init__(self) -> None:
        self.master, self.slave = pty.openpty()
        tty.setraw(self.slave)  # a fresh slave echoes and is canonical (BRIEF §4)
        self.path = os.ttyname(self.slave)

    def read(self, timeout: float) -> bytes:
        ready, _, _ = select.select([self.master], [], [], timeout)
        if not ready:
            return b""
        try:
            return os.read(self.master, 65536)
        except OSError:
            return b""

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self.master, view)
            view = view[n:]

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class MemoryPort:
    """The device end of an in-memory pair."""

    def __init__(self, transport: MemoryTransport) -> None:
        self.transport = transport
        transport.open()

    def read(self, timeout: float) -> bytes:
        try:
            return self.transport.read(timeout)
        except Exception:
            return b""

    def write(self, data: bytes) -> None:
        with contextlib.suppress(Exception):
            self.transport.write(data)

    def close(self) -> None:
        self.transport.close()


def device_info(**over: object) -> p.DeviceInfo:
    values: dict[str, object] = dict(
        proto_major=1, proto_minor=p.PROTOCOL_MINOR, schema_hash=p.SCHEMA_HASH,
        capabilities=int(p.Capability.GYRO | p.Capability.ENCODERS), fw_major=0, fw_minor=9,
        fw_patch=1, servo_period_us=10_000, serial_number=7, firmware_name="fake-fw",
        board="test-board")
    values.update(over)
    return p.DeviceInfo(**values)


@dataclass
class _Move:
    request_id: int
    command_id: int
    kind: p.MoveKind
    end_ms: int
    start_ms: int
    next_progress_ms: int = 0
    next_in_progress_ms: int = 0


@dataclass
class FakeDevice:
    port: PtyPort | MemoryPort
    info: p.DeviceInfo = field(default_factory=device_info)
    frame_version: int = 1
    move_ms: int = 600  # how long any long command runs, device time
    tick_ms: int = 10
    tick_s: float = 0.002  # wall time per tick: the fake runs about 5x real time
    telemetry_every_ms: int = 50
    drop_cmd_every: int = 0  # lose every n-th command frame that arrives (0: none)
    drop_ack_every: int = 0  # lose every n-th ACK sent (0: none)
    preamble: bytes = b""  # sent before the first answer: e.g. the tail of a frame
    wait_for_hello: bool = False  # send nothing before the first HELLO

    def __post_init__(self) -> None:
        self.enc = p.FrameEncoder()
        self.dec = p.StreamDecoder()
        self.time_ms = 0
        self.executions: Counter[tuple[int, int]] = Counter()
        self.duplicates = 0
        self.received: list[p.Frame] = []
        self.hellos = 0
        self.memory: OrderedDict[tuple[int, int], p.Ack] = OrderedDict()
        self.params = {pdef.param_id: pdef.default for pdef in p.PARAMS}
        self.calibrated = False
        self.move: _Move | None = None
        self.host_echo = 0
        self._cmd_frames = 0
        self._acks_sent = 0
        self.lost_cmds = 0
        self.lost_acks = 0
        self.silent = threading.Event()  # set: receive but send nothing (a cut link)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fake-device", daemon=True)

    # --- lifecycle ----------------------------------------------------------------------------

    def start(self) -> FakeDevice:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.port.close()

    def __enter__(self) -> FakeDevice:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- loop ---------------------------------------------------------------------------------

    def send(self, msg: p.Message) -> None:
        data = self.enc.encode(msg)
        if self.wait_for_hello and not self.hellos:
            return
        if not self.silent.is_set():
            self.port.write(data)

    def reboot(self) -> None:
        """Start again from time 0 with fresh state, as a board after a reset."""
        self._reboot = True

    def _run(self) -> None:
        next_hb = 0
        next_tel = 0
        self._reboot = False
        while not self._stop.is_set():
            if self._reboot:
                self._reboot = False
                self.time_ms = next_hb = next_tel = 0
                self.memory.clear()
                self.move = None
                self.enc = p.FrameEncoder()
            data = self.port.read(self.tick_s)
            if data:
                for item in self.dec.feed(data):
                    if isinstance(item, p.Frame):
                        self.received.append(item)
                        self._handle(item)
            self.time_ms += self.tick_ms
            if self.time_ms >= next_hb:
                next_hb += 100
                self.send(p.Heartbeat(self.time_ms, self.host_echo, 0, 0))
            if self.telemetry_every_ms and self.time_ms >= next_tel:
                next_tel += self.telemetry_every_ms
                self.send(p.Telemetry(time_ms=self.time_ms, x_mm=self.time_ms // 10))
            self._run_move()

    def _handle(self, frame: p.Frame) -> None:
        msg = frame.msg
        if isinstance(msg, p.Hello):
            self.hellos += 1
            if self.preamble:
                self.port.write(self.preamble)
                self.preamble = b""
            self.memory.clear()
            if self.frame_version != 1:
                self.port.write(p.encode_frame(self.info, 0, 0, version=self.frame_version))
            else:
                self.send(self.info)
            return
        if isinstance(msg, p.Heartbeat):
            self.host_echo = msg.time_ms
            return
        if not msg.DEF.command:
            return
        self._cmd_frames += 1
        if self.drop_cmd_every and self._cmd_frames % self.drop_cmd_every == 0:
            self.lost_cmds += 1
            return
        key = (msg.request_id, msg.MSG_ID)
        if key in self.memory:
            self.duplicates += 1
            self._send_ack(self.memory[key])
            return
        self.executions[key] += 1
        self._execute(msg)

    def _ack(self, msg: p.Message, result: p.ResultCode, progress: int = 0,
             field_index: int = 255, detail: int = 0) -> None:
        ack = p.Ack(msg.request_id, msg.MSG_ID, int(result), progress, field_index, detail)
        key = (ack.request_id, ack.command_id)
        self.memory[key] = ack
        self.memory.move_to_end(key)
        while len(self.memory) > 16:
            self.memory.popitem(last=False)
        self._send_ack(ack)

    def _send_ack(self, ack: p.Ack) -> None:
        self._acks_sent += 1
        if self.drop_ack_every and self._acks_sent % self.drop_ack_every == 0:
            self.lost_acks += 1
            return
        self.send(ack)

    def _param_value(self, request_id: int, pid: int) -> None:
        pdef = p.PARAMS_BY_ID[pid]
        self.send(p.ParamValue(request_id, pid, pdef.param_id - 1, len(p.PARAMS), int(pdef.type),
                               pdef.scale_exp, int(pdef.read_only), self.params[pid], pdef.min,
                               pdef.max, pdef.name, pdef.unit))

    def _execute(self, msg: p.Message) -> None:
        if isinstance(msg, p.CmdStraight | p.CmdTurn | p.CmdPolygon | p.CmdCalibrate):
            if self.move is not None:
                self._ack(msg, p.ResultCode.REJECTED_BUSY)
                return
            if isinstance(msg, p.CmdStraight) and msg.speed_mm_s > self.params[10]:
                self._ack(msg, p.ResultCode.INVALID_ARGUMENT, field_index=2,
                          detail=self.params[10])
                return
            kind = {p.CmdStraight: p.MoveKind.STRAIGHT, p.CmdTurn: p.MoveKind.TURN,
                    p.CmdPolygon: p.MoveKind.POLYGON,
                    p.CmdCalibrate: p.MoveKind.CALIBRATION}[type(msg)]
            self.move = _Move(msg.request_id, msg.MSG_ID, kind, self.time_ms + self.move_ms,
                              self.time_ms)
            self._move_msg = msg
            self._ack(msg, p.ResultCode.ACCEPTED)
            return
        if isinstance(msg, p.ParamList):
            for pid in self.params:
                self._param_value(msg.request_id, pid)
            self._ack(msg, p.ResultCode.COMPLETED, 100)
        elif isinstance(msg, p.ParamGet):
            if msg.param_id not in self.params:
                self._ack(msg, p.ResultCode.UNKNOWN_PARAM)
                return
            self._param_value(msg.request_id, msg.param_id)
            self._ack(msg, p.ResultCode.COMPLETED, 100)
        elif isinstance(msg, p.ParamSet):
            pdef = p.PARAMS_BY_ID.get(msg.param_id)
            if pdef is None:
                self._ack(msg, p.ResultCode.UNKNOWN_PARAM)
            elif pdef.read_only:
                self._ack(msg, p.ResultCode.READ_ONLY)
            elif not pdef.min <= msg.value <= pdef.max:
                self._ack(msg, p.ResultCode.INVALID_ARGUMENT, field_index=2,
                          detail=pdef.max if msg.value > pdef.max else pdef.min)
            else:
                if pdef.type == p.ParamType.BOOL:
                    pass
                self.params[msg.param_id] = msg.value
                self._param_value(msg.request_id, msg.param_id)
                self._ack(msg, p.ResultCode.COMPLETED, 100)
        else:
            self._ack(msg, p.ResultCode.COMPLETED, 100)

    def _run_move(self) -> None:
        move = self.move
        if move is None:
            return
        msg = self._move_msg
        now = self.time_ms
        if now >= move.end_ms:
            self.move = None
            if isinstance(msg, p.CmdCalibrate):
                self.calibrated = True
            else:
                self.send(p.MoveResult(move.request_id, int(move.kind), int(p.ResultCode.COMPLETED),
                                       now - move.start_ms, 1000, 0, 0, 1000, 0, 0, 1))
            self._ack(msg, p.ResultCode.COMPLETED, 100)
            return
        if now >= move.next_progress_ms and not isinstance(msg, p.CmdCalibrate):
            move.next_progress_ms = now + 100
            permille = 1000 * (now - move.start_ms) // max(1, move.end_ms - move.start_ms)
            self.send(p.MoveProgress(move.request_id, int(move.kind), 0, 1, permille, 0, 0))
        if now >= move.next_in_progress_ms:
            move.next_in_progress_ms = now + 500
            pct = 100 * (now - move.start_ms) // max(1, move.end_ms - move.start_ms)
            self._ack(msg, p.ResultCode.IN_PROGRESS, pct)


@contextlib.contextmanager
def linked(host: MemoryTransport, device: MemoryTransport) -> Iterator[tuple[Link, FakeDevice]]:
    """A fake device on ``device`` and a handshaken link over ``host``, closed after."""
    dev = FakeDevice(MemoryPort(device)).start()
    link = Link(host)
    link.open()
    yield link, dev
    link.close()
    dev.stop()
