"""The UART model in simulated time: 8N1 pacing both ways, the 16-byte FIFO and its ISR."""

from __future__ import annotations

import itertools

import pytest

from firmware_emulator.runtime.errors import RuntimeConfigError
from firmware_emulator.runtime.faults import FaultConfig, FaultyLine
from firmware_emulator.runtime.outqueue import OutQueue
from firmware_emulator.runtime.uart import (
    FIFO_DEPTH,
    U_PER_BYTE,
    LineTiming,
    UartRx,
    UartStats,
    UartTx,
)


def _rx(baud: int, isr_us: float = 100.0, faults: FaultConfig | None = None) -> UartRx:
    timing = LineTiming(baud)
    link = FaultyLine(faults or FaultConfig(), u_per_s=timing.u_per_s)
    return UartRx(timing, link.to_device, UartStats(), isr_interval_us=isr_us)


def _run_rx(rx: UartRx, timing: LineTiming, periods: int) -> tuple[list[bytes], int]:
    out, overruns = [], 0
    for k in range(periods):
        res = rx.run(k * timing.u_per_period, (k + 1) * timing.u_per_period)
        out.append(res.delivered)
        overruns += res.overruns
    return out, overruns


@pytest.mark.parametrize("baud", [300, 9600, 115200, 1_000_000, 3_000_000])
def test_line_units_are_exact(baud: int) -> None:
    t = LineTiming(baud)
    assert U_PER_BYTE / t.u_per_s == pytest.approx(10 / baud, rel=1e-12)  # 8N1: 10 bits
    assert t.u_per_period == 100 * t.u_per_tick
    assert t.bytes_per_s == baud / 10


@pytest.mark.parametrize("bad", [0, 49, -9600, 9600.5, "9600"])
def test_bad_baud_is_refused(bad: object) -> None:
    with pytest.raises(RuntimeConfigError):
        LineTiming(bad)


@pytest.mark.parametrize("baud", [9600, 115200, 921600])
def test_tx_drains_at_most_baud_over_ten_bytes_per_second(baud: int) -> None:
    timing = LineTiming(baud)
    tx = UartTx(FaultyLine(FaultConfig(), u_per_s=timing.u_per_s).to_host, UartStats())
    ring = bytearray(b"\x55" * 100_000)

    def take(n: int) -> bytes:
        chunk = bytes(ring[:n])
        del ring[:n]
        return chunk

    last_time = 0
    total = 0
    for k in range(100):  # one second of device time
        t0, t1 = k * timing.u_per_period, (k + 1) * timing.u_per_period
        times, data = tx.run(t0, t1, take)
        # Each byte starts in [t0, t1); the last may end in the next period.
        assert all(t0 <= t - U_PER_BYTE < t1 for t in times)
        if len(times):
            assert times[0] - last_time >= U_PER_BYTE  # one byte per byte time, across periods
            assert all(b - a == U_PER_BYTE for a, b in itertools.pairwise(times))
            last_time = times[-1]
        total += len(data)
    assert total == int(baud / 10)  # a saturated line moves exactly baud/10 bytes per second


def test_tx_idle_line_starts_at_the_period() -> None:
    timing = LineTiming(115200)
    tx = UartTx(FaultyLine(FaultConfig(), u_per_s=timing.u_per_s).to_host, UartStats())
    tx.run(0, timing.u_per_period, lambda n: b"")
    p = 5 * timing.u_per_period
    times, data = tx.run(p, p + timing.u_per_period, lambda n: b"abc"[:n])
    assert data == b"abc"
    assert list(times) == [p + U_PER_BYTE, p + 2 * U_PER_BYTE, p + 3 * U_PER_BYTE]


@pytest.mark.parametrize("baud", [9600, 115200])
def test_rx_bytes_are_paced_at_the_baud(baud: int) -> None:
    """A pty hands over 2000 bytes at once; the device gets them one byte time apart."""
    timing = LineTiming(baud)
    rx = _rx(baud)
    payload = bytes(range(256)) * 8
    rx.feed(payload[:2000], 0)
    per_byte_s = 10 / baud
    delivered, overruns = _run_rx(rx, timing, 300)
    assert overruns == 0
    assert b"".join(delivered) == payload[:2000]  # order kept, nothing lost
    got = 0
    for k, chunk in enumerate(delivered):
        got += len(chunk)
        # By the end of period k at most (k+1)*10 ms / byte time bytes can have arrived.
        assert got <= ((k + 1) * 0.010) / per_byte_s + 1
    assert not rx.pending


def test_rx_feed_joins_the_line_at_the_frontier() -> None:
    timing = LineTiming(115200)
    rx = _rx(115200)
    start = 7 * timing.u_per_period
    rx.feed(b"\x01", start)
    res = rx.run(start, start + timing.u_per_period)
    assert res.delivered == b"\x01"
    assert rx.run(0, 1).delivered == b""


def test_rx_drain_delivers_at_the_held_instant_with_the_fifo_acting() -> None:
    """A held device (SPEC section 7) takes in what arrives; its line's clock stays put."""
    rx = _rx(115200, isr_us=10_000)  # 115 bytes arrive per ISR run
    for piece in (b"\x01" * 8, b"\x02" * 8):  # pieces a slow ISR's FIFO holds: all arrive
        rx.feed(piece, 0)
        res = rx.drain(0)
        assert (res.delivered, res.overruns) == (piece, 0) and not rx.pending
    res = rx.drain(0)
    assert (res.delivered, res.overruns) == (b"", 0)
    rx.feed(b"\x03" * 40, 0)  # all at once: the FIFO keeps 16, the rest overruns
    res = rx.drain(0)
    assert (res.delivered, res.overruns) == (b"\x03" * FIFO_DEPTH, 40 - FIFO_DEPTH)
    rx.feed(b"\x05\x00\x06\x07", 0)  # through a delimiter: the rest stays queued
    res = rx.drain(0, through=0)
    assert (res.delivered, res.overruns) == (b"\x05\x00", 0) and rx.pending
    assert rx.drain(0, through=0).delivered == b"\x06\x07" and not rx.pending
    rx.feed(b"\x04", 0)  # the held time did not pass: the next byte is on the line at once
    assert rx.run(0, U_PER_BYTE + 1).delivered == b""  # (the slow ISR has not run yet)
    assert rx.run(U_PER_BYTE + 1, LineTiming(115200).u_per_period + 1).delivered == b"\x04"


def test_rx_no_overrun_at_115200_with_the_default_isr() -> None:
    rx = _rx(115200)
    rx.feed(b"\xAA" * 4000, 0)
    _, overruns = _run_rx(rx, LineTiming(115200), 400)
    assert overruns == 0


def test_rx_fifo_overruns_when_the_isr_is_slow() -> None:
    """ISR every 10 ms at 115200: 115 bytes arrive per ISR run, the FIFO keeps 16."""
    timing = LineTiming(115200)
    rx = _rx(115200, isr_us=10_000)
    n = 1152  # exactly 100 ms of line time
    rx.feed(bytes(n), 0)
    delivered, overruns = _run_rx(rx, timing, 20)
    kept = sum(len(d) for d in delivered)
    assert kept + overruns == n
    # Arrivals in (k*10 ms, (k+1)*10 ms] are emptied by ISR run k+1: 10 runs, 16 bytes each.
    assert kept == 10 * FIFO_DEPTH
    assert all(len(d) <= FIFO_DEPTH for d in delivered)


def test_rx_fifo_overruns_at_a_high_baud() -> None:
    """3 Mbaud: 30 bytes per 100 us ISR interval; the FIFO keeps 16 of them."""
    timing = LineTiming(3_000_000)
    rx = _rx(3_000_000)
    rx.feed(bytes(3000), 0)
    delivered, overruns = _run_rx(rx, timing, 2)
    kept = sum(len(d) for d in delivered)
    assert kept + overruns == 3000
    assert kept == 100 * FIFO_DEPTH  # 100 ISR runs over the 10 ms the burst takes
    assert overruns == 3000 - 1600


def test_rx_line_queue_is_bounded() -> None:
    rx = _rx(9600)
    rx.feed(bytes(rx.room), 0)
    assert rx.room == 0
    with pytest.raises(RuntimeConfigError):
        rx.feed(b"\x00", 0)


def test_outqueue_is_bounded_and_counts_drops() -> None:
    q = OutQueue(limit=10)
    assert q.push(range(0, 8), b"abcdefgh") == 0
    assert q.push(range(8, 12), b"ijkl") == 2
    assert len(q) == 10 and q.dropped == 2
    q.promote(3)
    assert bytes(q.ready) == b"abcd"
    assert q.next_due() == 4
    q.consume(4)
    q.promote(None)
    assert bytes(q.ready) == b"efghij"
    assert q.written == 4


def test_outqueue_next_end_due_is_the_next_frame_delimiter() -> None:
    q = OutQueue()
    assert q.next_end_due() is None
    q.push(range(10, 15), b"ab\x00cd")  # a frame ends at 12, the next one is under way
    q.push(range(15, 18), b"e\x00f")
    assert q.next_end_due() == 12
    q.promote(12)  # the first frame is ready: the next end is in the second chunk
    assert bytes(q.ready) == b"ab\x00" and q.next_end_due() == 16
    q.promote(16)
    assert q.next_end_due() == 17  # no delimiter left: the last byte queued
