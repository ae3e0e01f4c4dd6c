"""A move's start pose comes from a SIM_TRUTH after the last pose reset (moves._truth_start).

A calibration resets the pose, and with it the frame SIM_TRUTH is given in, in the period of
its final ACK; SIM_TRUTH is sent every other period, so the row last received with that ACK can
still be in the old frame. Taken as the start, it made a 360 deg turn read -342 deg.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from groundstation import moves
from groundstation.store import Store
from protocol import Ack, Frame, ResultCode, SimTruth, Telemetry


def _truth(time_ms: int, theta_mdeg: int) -> Frame:
    return Frame(SimTruth(time_ms=time_ms, x_um=0, y_um=0, theta_mdeg=theta_mdeg,
                          yaw_rate_mdeg_s=0, gyro_bias_mdeg_s=0, left_mm_s=0, right_mm_s=0),
                 0, 0, b"")


class _Link:
    """What _truth_start uses of a Link: its store, the device time seen, and wait_for; the
    frames of ``arriving`` are received while it waits."""

    def __init__(self, store: Store, arriving: list[Frame]) -> None:
        self.store = store
        self._arriving = arriving

    @property
    def device_time_ms(self) -> int | None:
        return self.store.device_time_ms

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        while not predicate() and self._arriving:
            self.store.ingest(self._arriving.pop(0))
        return predicate()


def _calibrated(old_theta_mdeg: int) -> Store:
    """The host's view just after a calibration's final ACK (period 1000): the newest
    telemetry and SIM_TRUTH are from the period before, in the old frame."""
    store = Store()
    store.ingest(_truth(990, old_theta_mdeg))
    store.ingest(Frame(Telemetry(time_ms=990), 0, 0, b""))
    store.ingest(Frame(Ack(request_id=7, command_id=0, result=int(ResultCode.COMPLETED),
                           time_ms=1000), 0, 0, b""))
    return store


def test_the_start_waits_for_a_sim_truth_after_the_calibrations_reset() -> None:
    store = _calibrated(old_theta_mdeg=725_000)
    link: Any = _Link(store, [_truth(1000, 0), _truth(1020, 0)])
    row, cursor = moves._truth_start(link)
    assert int(row["time_ms"]) == 1020 and int(row["theta_mdeg"]) == 0
    assert cursor == store.truth.total


def test_a_device_without_ack_times_waits_for_the_device_time_seen() -> None:
    store = Store()
    store.ingest(_truth(980, 725_000))
    store.ingest(Frame(Telemetry(time_ms=990), 0, 0, b""))
    store.ingest(Frame(Ack(request_id=7, command_id=0, result=int(ResultCode.COMPLETED)),
                       0, 0, b""))  # protocol 1.0: time_ms 0
    link: Any = _Link(store, [_truth(1000, 0)])
    row, _ = moves._truth_start(link)
    assert int(row["time_ms"]) == 1000
