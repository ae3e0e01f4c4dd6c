"""One servo period of device plus link, without any port: order, pacing, determinism."""

from __future__ import annotations

from firmware_emulator.runtime.engine import LinkEngine
from firmware_emulator.runtime.faults import FaultConfig, FaultyLine
from firmware_emulator.runtime.uart import U_PER_BYTE, LineTiming
from protocol import PROTOCOL_MAJOR, SCHEMA_HASH, DeviceInfo, FrameEncoder, Hello, StreamDecoder

TIMING = LineTiming(115200)
HELLO = FrameEncoder().encode(Hello(proto_major=PROTOCOL_MAJOR, proto_minor=0,
                                    schema_hash=SCHEMA_HASH, host_name="t"))


def _engine(device, faults: FaultConfig | None = None) -> LinkEngine:
    return LinkEngine(device, TIMING, FaultyLine(faults or FaultConfig(), u_per_s=TIMING.u_per_s))


def _run(engine: LinkEngine, periods: int) -> tuple[list[int | None], bytes]:
    """Step; returns the due time of each period's first byte and every byte, in order."""
    dues: list[int | None] = []
    data = b""
    for _ in range(periods):
        engine.step()
        dues.append(engine.out.next_due())
        engine.out.promote(None)
        n = len(engine.out.ready)
        data += bytes(engine.out.ready)
        engine.out.consume(n)
    return dues, data


def test_bytes_are_parsed_at_the_period_after_they_arrive(fake_device) -> None:
    dev = fake_device()
    eng = _engine(dev)
    for _ in range(3):
        eng.step()  # [0, 30) ms have run
    # Read from the port while [20, 30) ms was the period that ran last: on the line there,
    # as on a real line, where they were sent while that period ran.
    eng.feed_host(HELLO)
    assert len(HELLO) * U_PER_BYTE < TIMING.u_per_period  # all of it arrives by 30 ms
    assert eng.bytes_in_flight and not dev.received
    eng.step()  # handed over at 30 ms, then [30, 40) ms: parsed and answered in that period
    assert dev.bytes_rx == len(HELLO)
    assert [type(m) for m in dev.received] == [Hello]
    assert not eng.bytes_in_flight
    _, out = _run(eng, 2)
    items = StreamDecoder().feed(out)
    assert any(isinstance(getattr(f, "msg", None), DeviceInfo) for f in items)


def test_bytes_longer_than_a_period_finish_arriving_in_the_next(fake_device) -> None:
    dev = fake_device()
    eng = _engine(dev)
    eng.step()
    n = TIMING.u_per_period // U_PER_BYTE + 20  # more than one period of line time
    eng.feed_host(bytes(range(1, 256)) * (n // 255) + bytes(range(1, 1 + n % 255)))
    eng.step()
    assert 0 < dev.bytes_rx < n and eng.bytes_in_flight
    eng.step()
    assert dev.bytes_rx == n and not eng.bytes_in_flight


def test_engine_output_is_deterministic_with_faults(fake_device) -> None:
    faults = FaultConfig(drop=0.05, flip=0.05, dup=0.05, delay_ms=7, seed=3)
    outs = []
    for _ in range(2):
        eng = _engine(fake_device(), faults)
        eng.feed_host(HELLO * 5)
        outs.append(_run(eng, 200))
    assert outs[0] == outs[1] and outs[0][1]


def test_to_host_bytes_carry_their_line_times(fake_device) -> None:
    eng = _engine(fake_device())
    eng.step()
    first = eng.out.next_due()
    assert first == U_PER_BYTE  # the first byte's stop bit ends one byte time after boot
    eng.out.promote(first + 9 * U_PER_BYTE)
    assert len(eng.out.ready) == 10
