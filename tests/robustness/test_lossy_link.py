"""Over the emulator's fault-injecting pty link (1 % byte drops, 0.1 % bit flips both ways):
100 commands each complete exactly once or fail with a clear error, and the counters account
for every lost frame."""

from __future__ import annotations

import contextlib
import threading

import pytest
from lossy import LOSSY_HELLO_ATTEMPTS

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.firmware.dedup import DuplicateTable
from firmware_emulator.server import EmulatorServer, FaultConfig
from groundstation.errors import CommandError
from groundstation.link import Link, LinkListener
from groundstation.link.transport import SerialTransport
from protocol import DeviceStatus, Frame, ResultCode


class FrameLog(LinkListener):
    """Every frame the host decoded, in order, for sequence accounting."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.frames: list[Frame] = []

    def on_frame(self, frame: Frame, t_ns: int) -> None:
        with self.lock:
            self.frames.append(frame)


class CountingTable(DuplicateTable):
    """The firmware's duplicate table, counting executions: ``remember`` runs once per command
    the firmware actually executes."""

    def __init__(self) -> None:
        super().__init__()
        self.executions: dict[int, int] = {}

    def remember(self, key: tuple[int, int]) -> None:
        self.executions[key[0]] = self.executions.get(key[0], 0) + 1
        super().remember(key)


def test_hundred_commands_over_a_lossy_link() -> None:
    faults = FaultConfig(drop=0.01, flip=0.001, seed=2026)
    # counts executions inside the Python model's duplicate table
    server = EmulatorServer(EmulatorConfig(firmware="model"), speedup="max", faults=faults)
    table = CountingTable()
    server.device.firmware.dedup = table
    executions = table.executions
    address = server.start()
    log = FrameLog()
    link = Link(SerialTransport(address), listeners=[log], handshake_attempts=LOSSY_HELLO_ATTEMPTS)
    outcomes: dict[int, str] = {}
    try:
        link.open()
        link.calibrate(0.5).wait(60, check=True)
        handles = []
        for i in range(100):
            # nine parameter writes, then a small turn: both kinds of command, 100 in all
            h = link.turn(2.0, 0.2) if i % 10 == 9 else link.param_set_raw("dead_zone", 10 + i)
            try:
                result = h.wait(60)
                outcomes[h.request_id] = ResultCode(result.result).name
            except CommandError as exc:
                # a clear, typed error naming the command: acceptable, never a silent loss
                assert str(exc) and h.request_id
                outcomes[h.request_id] = f"{type(exc).__name__}: {exc}"
            handles.append(h)
        stats = link.stats.snapshot()
    finally:
        link.close()
        server.stop()

    assert len(outcomes) == 100
    completed = [rid for rid, o in outcomes.items() if o == "COMPLETED"]
    failures = {rid: o for rid, o in outcomes.items() if o != "COMPLETED"}
    assert len(completed) >= 90, failures
    assert all(o.startswith(("CommandTimeout", "CommandLost")) for o in failures.values())
    for rid in completed:
        assert executions.get(rid) == 1, f"request {rid} executed {executions.get(rid)} times"
    assert all(n == 1 for n in executions.values()), "some command ran twice"
    assert stats["tx"]["retransmits"] > 0  # the link really lost commands or ACKs

    # Device -> host accounting between two intact DEVICE_STATUS frames: every frame the device
    # says it sent was either received or is counted as a sequence gap.
    with log.lock:
        frames = list(log.frames)
    statuses = [i for i, f in enumerate(frames) if isinstance(f.msg, DeviceStatus)]
    assert len(statuses) >= 2
    a, b = statuses[0], statuses[-1]
    received = b - a
    gaps = sum(((frames[k + 1].seq - frames[k].seq) & 0xFF) - 1 for k in range(a, b))
    sent = frames[b].msg.frames_tx - frames[a].msg.frames_tx
    assert received + gaps == sent
    assert gaps > 0
    rx = stats["rx"]
    # every corrupted frame the decoder rejected is also one of the frames missing by sequence
    assert rx["crc_errors"] + rx["framing_errors"] + rx["length_errors"] <= rx["seq_gaps"] + 2


@pytest.mark.parametrize("direction", ["to-device", "to-host"])
def test_losses_are_counted_on_the_side_that_receives(direction: str) -> None:
    faults = FaultConfig(drop=0.02, seed=5, direction=direction)
    server = EmulatorServer(speedup="max", faults=faults)
    address = server.start()
    link = Link(SerialTransport(address), handshake_attempts=LOSSY_HELLO_ATTEMPTS)
    try:
        link.open()
        for _ in range(20):
            with contextlib.suppress(CommandError):  # a clear timeout is a fine outcome here
                link.param_get("kp").wait(30)
        assert link.wait_for(lambda: link.store.status is not None, 5)
        status = link.store.status
        host = link.stats.snapshot()["rx"]
    finally:
        link.close()
        server.stop()
    device_losses = status.seq_gaps + status.crc_errors + status.framing_errors
    host_losses = host["seq_gaps"]
    if direction == "to-device":
        assert device_losses > 0
    else:
        assert host_losses > 0 and device_losses == 0
