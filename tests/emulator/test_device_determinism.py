"""Determinism: one seed, one result, whatever the transport or the host latency before a
command (a rest shorter than the 10 s rest quantum)."""

from __future__ import annotations

import pytest

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.simulate import InProcessHost
from protocol.framing import Frame


def _run(seed: int, *, idle_before_cal: int = 0, idle_before_move: int = 0,
         transport: str = "messages") -> tuple[p.MoveResult, p.MoveResult, tuple[float, ...]]:
    """Calibrate, straight 1 m, turn 90 deg; returns both results and the true pose change."""
    dev = Device(EmulatorConfig(seed=seed, transport=transport))
    host = InProcessHost(dev)
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.run(1 + idle_before_cal)
    results: list[p.MoveResult] = []

    def until_final(rid: int) -> None:
        for _ in range(5000):
            for m in host.step():
                if isinstance(m, p.MoveResult):
                    results.append(m)
                if isinstance(m, p.Ack) and m.request_id == rid and p.ResultCode(m.result).final:
                    return
        raise AssertionError("never finished")

    until_final(host.command(p.CmdCalibrate, duration_ms=500))
    host.run(idle_before_move)
    x0, y0, th0 = dev.plant.robot.pose
    until_final(host.command(p.CmdStraight, distance_mm=1000, speed_mm_s=400))
    until_final(host.command(p.CmdTurn, angle_mdeg=90_000, speed_mm_s=300))
    x, y, th = dev.plant.robot.pose
    return results[0], results[1], (x - x0, y - y0, th - th0)


def test_same_seed_same_result_different_seed_different_result() -> None:
    a = _run(11)
    assert _run(11) == a
    assert _run(12) != a


@pytest.mark.slow
def test_idle_time_under_the_rest_quantum_does_not_change_the_result() -> None:
    """Host latency (well under 10 s of device time) never changes a run (REST_QUANTUM_S)."""
    base = _run(21)
    assert _run(21, idle_before_move=437) == base  # 4.37 s at rest after calibrating
    assert _run(21, idle_before_cal=834, idle_before_move=55) == base
    # rests of 11 s and 19 s both count as one quantum (10 s)
    assert _run(21, idle_before_move=1100) == _run(21, idle_before_move=1900)


@pytest.mark.slow
def test_a_long_wait_after_calibrating_costs_drift_and_warm_up() -> None:
    """The slow states evolve between moves (issue 15 item 6; they were put back to the
    calibration's values before): a move 60 s after its calibration differs."""
    base = _run(21)
    late = _run(21, idle_before_move=6000)
    assert late != base
    assert late[0].distance_mm == base[0].distance_mm  # the encoders do not care


def test_the_wire_transport_gives_the_same_physics() -> None:
    assert _run(31, transport="wire") == _run(31)


def test_bytes_through_the_uart_give_the_same_result_as_submitted_messages() -> None:
    """The same session driven with encoded frames (heartbeats included)."""
    dev = Device(EmulatorConfig(seed=41))
    enc, dec = p.FrameEncoder(), p.StreamDecoder()
    got: list[p.Message] = []

    def period(msg: p.Message | None = None) -> None:
        if msg is not None:
            dev.receive(enc.encode(msg))
        if dev.tick // 100 % 10 == 0:
            dev.receive(enc.encode(p.Heartbeat(dev.time_ms, dev.time_ms, 0, 0)))
        dev.advance()
        got.extend(f.msg for f in dec.feed(dev.take_tx(1 << 16)) if isinstance(f, Frame))

    period(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    period(p.CmdCalibrate(request_id=1, duration_ms=500))
    for _ in range(60):
        period()
    period(p.CmdStraight(request_id=2, distance_mm=1000, speed_mm_s=400))
    for _ in range(600):
        period()
    wire = next(m for m in got if isinstance(m, p.MoveResult))

    dev2 = Device(EmulatorConfig(seed=41, transport="messages"))
    host = InProcessHost(dev2)
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.step()
    host.send(p.CmdCalibrate(request_id=1, duration_ms=500))
    host.run(61)
    host.send(p.CmdStraight(request_id=2, distance_mm=1000, speed_mm_s=400))
    msgs = host.run(600)
    assert next(m for m in msgs if isinstance(m, p.MoveResult)) == wire
