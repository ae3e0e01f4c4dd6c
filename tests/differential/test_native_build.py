"""The native firmware's build, tables and configuration."""

from __future__ import annotations

import subprocess
import sys

import pytest

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.errors import ConfigError
from firmware_emulator.firmware import ctables
from firmware_emulator.native import NativeFirmware, library


def test_the_generated_tables_are_fresh() -> None:
    assert ctables.stale() == [], "run make generate"


def test_a_native_device_runs_the_c_library() -> None:
    dev = Device(EmulatorConfig(firmware="native"))
    assert isinstance(dev.firmware, NativeFirmware)
    dev.advance(3)
    assert dev.tx_pending > 0 and dev.firmware.failsafe  # BOOT event queued; boot failsafe
    assert library().host_sizeof() > 1000


def test_native_refuses_what_it_cannot_do() -> None:
    with pytest.raises(ConfigError, match="transport='wire'"):
        EmulatorConfig(firmware="native", transport="messages")
    with pytest.raises(ConfigError, match="firmware must be one of"):
        EmulatorConfig(firmware="verilog")
    with pytest.raises(ConfigError, match="tx_buffer_bytes"):
        Device(EmulatorConfig(firmware="native", tx_buffer_bytes=1 << 20))


def test_native_takes_boot_parameter_overrides() -> None:
    dev = Device(EmulatorConfig(firmware="native", params={"kp": 12_345,
                                                           "telemetry_rate": 30}))
    assert dev.firmware.params["kp"] == 12_345
    assert dev.firmware.params["telemetry_rate"] == 33  # the rate in force, as the model's


def test_cli_flag_is_checked() -> None:
    res = subprocess.run([sys.executable, "-m", "firmware_emulator", "--firmware", "fpga"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "usage:" in res.stderr and "--firmware" in res.stderr
    res = subprocess.run([sys.executable, "-m", "firmware_emulator", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert "--firmware {model,native}" in res.stdout


def test_a_hello_with_a_host_name_that_is_not_utf8_is_answered_by_both() -> None:
    # found by the port: the model raised EncodeError on the HANDSHAKE event's text
    import struct

    from protocol import DeviceInfo, Event, EventCode
    from protocol.framing import encode_raw_frame

    payload = bytes([1, 0]) + struct.pack("<I", 0) + b"\xff" * 16
    for firmware in ("model", "native"):
        dev = Device(EmulatorConfig(firmware=firmware))
        dev.receive(encode_raw_frame(1, 1, 0, 0, payload))
        dev.advance(2)
        msgs = dev.drain_messages()
        assert any(isinstance(m, DeviceInfo) for m in msgs)
        hs = [m for m in msgs if isinstance(m, Event) and m.code == EventCode.HANDSHAKE]
        assert len(hs) == 1 and hs[0].text.startswith("HELLO from ")
