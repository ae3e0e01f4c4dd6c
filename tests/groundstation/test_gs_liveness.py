"""Heartbeats, lockstep pacing, link-lost detection and recovery, reboot detection."""

from __future__ import annotations

from gs_fakedevice import FakeDevice, MemoryPort

from groundstation.link import Link, LinkState, MemoryTransport
from groundstation.link.heartbeat import HeartbeatService
from protocol import Heartbeat, Hello


class _Clock:
    def __init__(self) -> None:
        self.t = 50.0

    def __call__(self) -> float:
        return self.t


def _service() -> tuple[HeartbeatService, list[Heartbeat], _Clock]:
    sent: list[Heartbeat] = []
    clock = _Clock()
    hb = HeartbeatService(lambda m, f: sent.append(m), clock=clock)
    hb.enabled = True
    return hb, sent, clock


def test_wall_clock_heartbeats_every_100_ms_echo_latest_device_time() -> None:
    hb, sent, clock = _service()
    hb.tick()
    hb.device_time(1234)
    clock.t += 0.05
    hb.tick()
    assert len(sent) == 1
    clock.t += 0.05
    hb.tick()
    assert len(sent) == 2 and sent[1].echo_time_ms == 1234
    assert sent[1].time_ms - sent[0].time_ms == 100


def test_accelerated_device_gets_a_heartbeat_per_step_of_device_time() -> None:
    hb, sent, clock = _service()
    hb.device_time(0)
    hb.after_chunk()  # the first device time seen is echoed at once
    for t in range(10, 1001, 10):  # 1 s of device time in 10 ms of wall time
        clock.t += 0.0001
        hb.device_time(t)
        hb.after_chunk()
    assert 19 <= len(sent) <= 21  # every 50 ms of device time
    assert sent[-1].echo_time_ms >= 950


def test_real_time_device_gets_no_extra_heartbeats() -> None:
    hb, sent, clock = _service()
    hb.device_time(0)
    hb.after_chunk()
    for t in range(10, 1001, 10):  # device time advancing with the wall clock
        clock.t += 0.010
        hb.device_time(t)
        hb.after_chunk()
        hb.tick()
    assert 9 <= len(sent) <= 12  # the 100 ms wall-clock heartbeats only


def test_stalled_accelerated_device_gets_its_echo_repeated_every_20_ms() -> None:
    # the device waits at the lockstep window's edge for an echo that was lost: repeat it at
    # the service tick, not after a full 100 ms (SPEC section 7, host rule)
    hb, sent, clock = _service()
    for t in range(100, 1101, 100):  # 1 s of device time in 10 ms of wall time
        clock.t += 0.001
        hb.device_time(t)
        hb.after_chunk()
    assert hb.accelerated
    n = len(sent)
    for _ in range(5):  # the device clock stopped: 100 ms of wall time, nothing new
        clock.t += 0.02
        hb.tick()
    assert len(sent) == n + 5 and all(m.echo_time_ms == 1100 for m in sent[n:])


def test_real_time_device_is_never_taken_for_accelerated() -> None:
    hb, sent, clock = _service()
    clock.t += 0.3  # the host starts late: the device has already run for an hour
    for t in range(3_600_000, 3_610_001, 10):  # 10 s in step with the wall clock, in bursts
        clock.t += 0.010
        hb.device_time(t)
        if t % 200 == 0:  # the reader is late now and then, then reads 200 ms at once
            hb.after_chunk()
            hb.tick()
    assert not hb.accelerated
    assert 40 <= len(sent) <= 110  # 100 ms wall-clock beats and 100 ms device-time beats


def test_the_20_ms_rule_has_a_tolerance_for_jitter() -> None:
    # issue 14.2: an accelerated device whose clock runs a little behind ours for a moment
    # (jitter) is not stalled: only less than half our time counts as "more slowly"
    hb, sent, clock = _service()
    for t in range(100, 1101, 100):
        clock.t += 0.001
        hb.device_time(t)
        hb.after_chunk()
    assert hb.accelerated
    n = len(sent)
    t = 1100
    for _ in range(10):  # 200 ms of wall time, the device clock 15 ms per 20 ms: jitter
        clock.t += 0.02
        t += 15
        hb.device_time(t)
        hb.tick()
    assert len(sent) - n <= 3  # (was 10: one every 20 ms)


def test_no_lockstep_rules_for_a_1_1_device_that_does_not_advertise_lockstep() -> None:
    hb, _sent, clock = _service()
    hb.lockstep_possible = False  # DEVICE_INFO 1.1 without LOCKSTEP (SPEC section 7)
    for t in range(100, 1101, 100):  # a clock that runs ahead of ours is still not lockstep
        clock.t += 0.001
        hb.device_time(t)
        hb.after_chunk()
    assert not hb.accelerated


def _pair(**device_kw: object) -> tuple[Link, FakeDevice]:
    host, device = MemoryTransport.pair()
    dev = FakeDevice(MemoryPort(device), **device_kw).start()
    link = Link(host)  # the default 500 ms: shorter, a stalled thread counts as a loss
    link.open()
    return link, dev


def test_link_lost_then_restored_by_itself() -> None:
    link, dev = _pair()
    states: list[str] = []
    try:
        assert link.state == LinkState.CONNECTED
        dev.silent.set()
        assert link.wait_for(lambda: link.state == LinkState.LOST, 3.0)
        states.append(link.state.value)
        assert link.stats.link_lost_events == 1
        hellos = dev.hellos
        dev.silent.clear()
        assert link.wait_for(lambda: link.state == LinkState.CONNECTED, 3.0)
        assert dev.hellos == hellos  # no reboot: no new handshake
        codes = [e.code for e in link.store.events]
        assert codes.count("LINK") == 2  # lost, restored
        assert "restored" in link.store.events[-1].text
    finally:
        link.close()
        dev.stop()
    assert states == ["lost"]


def test_device_reboot_is_detected_and_handshake_repeated() -> None:
    link, dev = _pair()
    try:
        assert link.wait_device_time(1000, 5.0)
        hellos = dev.hellos
        dev.reboot()
        assert link.wait_for(lambda: dev.hellos > hellos, 5.0)
        assert link.wait_for(lambda: link.stats.reboots == 1, 1.0)
        assert any(e.code == "REBOOT" for e in link.store.events)
        assert link.state == LinkState.CONNECTED
        assert isinstance(dev.received[-1].msg, Heartbeat | Hello)
        assert link.stop().wait(30).ok  # commands work after the new handshake
    finally:
        link.close()
        dev.stop()
