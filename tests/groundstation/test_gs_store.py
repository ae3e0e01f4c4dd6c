"""Store ring buffers, ingest, and link statistics summaries."""

from __future__ import annotations

import numpy as np

import protocol as p
from groundstation.link.stats import LinkStats, RateMeter, RttTracker
from groundstation.store import Ring, Store


def _frame(msg: object, seq: int = 0) -> p.Frame:
    return p.Frame(msg, seq, 0, b"")


def test_ring_keeps_the_newest_rows_in_order_and_since_is_incremental() -> None:
    ring = Ring(np.dtype([("host_time", "<f8"), ("v", "<i4")]), 5)
    for i in range(3):
        ring.append((float(i), i))
    rows, cursor = ring.since(0)
    assert list(rows["v"]) == [0, 1, 2] and cursor == 3
    for i in range(3, 12):
        ring.append((float(i), i))
    assert len(ring) == 5 and ring.total == 12
    assert list(ring.latest()["v"]) == [7, 8, 9, 10, 11]
    assert list(ring.latest(2)["v"]) == [10, 11]
    rows, cursor = ring.since(cursor)  # fell behind: gets what is still held
    assert list(rows["v"]) == [7, 8, 9, 10, 11] and cursor == 12
    rows, _ = ring.since(cursor)
    assert rows.size == 0
    last = ring.last()
    assert last is not None and last["v"] == 11


def test_store_ingests_telemetry_truth_params_and_events() -> None:
    store = Store(telemetry_capacity=100, truth_capacity=100)
    flags = int(p.StatusFlags.GYRO_ENABLED | p.StatusFlags.CALIBRATED)
    store.ingest(_frame(p.Telemetry(time_ms=10, x_mm=5, yaw_mdeg=-3, flags=flags, state=2)), 1e9)
    store.ingest(_frame(p.SimTruth(time_ms=10, x_um=5000)), 1_000_000_000)
    store.ingest(_frame(p.ParamValue(0, 1, 0, 18, 0, -3, 0, 6500, 0, 10**6, "kp", "mm/s/deg")))
    store.ingest(_frame(p.Event(time_ms=11, severity=2, code=int(p.EventCode.FAILSAFE_ENTERED),
                                text="failsafe")))
    rows = store.telemetry.latest()
    assert rows["x_mm"][0] == 5 and rows["yaw_mdeg"][0] == -3 and rows["host_time"][0] == 1.0
    assert store.truth.latest()["x_um"][0] == 5000
    assert store.params["kp"].value == 6.5 and store.params["kp"].unit == "mm/s/deg"
    assert store.events[-1].code == "FAILSAFE_ENTERED" and store.events[-1].source == "device"
    assert store.flags == flags and store.state == 2
    assert store.device_time_ms == 11
    v = store.version
    store.note(1, "LINK", "hello")
    assert store.version == v + 1 and store.events[-1].source == "host"
    store.clear()
    assert store.telemetry.total == 0 and not store.params and store.state is None


def test_rtt_summary_min_mean_p99() -> None:
    rtt = RttTracker()
    for ms in range(1, 201):
        rtt.add(float(ms))
    s = rtt.summary()
    assert (s.count, s.min_ms, s.last_ms) == (200, 1.0, 200.0)
    assert s.mean_ms == 100.5 and s.p99_ms == 198.0


def test_rates_over_a_window_and_loss_percent() -> None:
    meter = RateMeter(window_s=2.0)
    for i in range(11):
        meter.sample(i * 0.5, frames=100 * i, nbytes=4000 * i)
    fps, bps = meter.rates()
    assert abs(fps - 200.0) < 1e-9 and abs(bps - 8000.0) < 1e-9
    rx = p.DecoderStats(frames=90, seq_gaps=10)
    stats = LinkStats(rx)
    assert stats.loss_percent == 10.0
    snap = stats.snapshot()
    assert snap["rx"]["loss_percent"] == 10.0 and snap["command_rtt"]["count"] == 0
