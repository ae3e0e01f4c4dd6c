"""Issue 13.13 and 14.2 end to end: a real-time session over a real pty."""

from __future__ import annotations

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.runtime import EmulatorServer
from groundstation.link import Link, SerialTransport
from protocol import PARAMS, Capability


def test_a_clean_real_time_session_drops_nothing_and_gets_no_extra_heartbeats() -> None:
    # the model, whose TX-overflow counter the test reads directly (fw.link)
    with EmulatorServer(EmulatorConfig(firmware="model"), speedup=1.0) as server:
        assert server.address is not None
        with Link(SerialTransport(server.address)) as link:
            info = link.device_info
            assert info is not None and not info.capabilities & Capability.LOCKSTEP  # 14.2
            result = link.param_list().wait(10)  # the burst after HELLO (13.13)
            assert result.ok and len(result.param_values) == len(PARAMS)
            start_ms, start_sent = server.device.time_ms, link.heartbeat.sent
            assert server.wait_device_time(start_ms + 1000, timeout=10)
            beats = link.heartbeat.sent - start_sent
            fw = server.device.firmware
            assert fw.link.tx_overflows == 0  # 1.0: 2 frames dropped ~110 ms after HELLO
            assert not link.heartbeat.accelerated
    # 10 per second of wall time (about one device second at 1x); 1.0's rule sent ~36
    assert beats <= 16
