"""A command sent the moment a move completes finds the robot at rest (not REJECTED_BUSY):
the motor controller brakes a wheel commanded to 0 to a standstill instead of letting it creep,
so no late encoder count makes the firmware think the robot moves again."""

from __future__ import annotations

import pytest

from firmware_emulator.server import EmulatorServer
from groundstation.link import Link
from groundstation.link.transport import SerialTransport
from protocol import ResultCode


@pytest.mark.slow
def test_pose_reset_right_after_each_move_is_accepted() -> None:
    server = EmulatorServer(speedup="max")
    link = Link(SerialTransport(server.start()))
    try:
        link.open()
        link.calibrate(0.5).wait(30, check=True)
        for _ in range(6):
            assert link.straight(0.5, 0.48).wait(60, check=True).result == ResultCode.COMPLETED
            assert link.reset_pose().wait(10, check=True).result == ResultCode.COMPLETED
    finally:
        link.close()
        server.stop()
