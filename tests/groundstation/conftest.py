"""Fixtures for the ground-station tests: fake devices on ptys and in memory, the emulator."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from gs_fakedevice import FakeDevice, MemoryPort, PtyPort  # noqa: E402

from groundstation.link import Link, MemoryTransport, SerialTransport  # noqa: E402


@pytest.fixture
def pty_device() -> Iterator[FakeDevice]:
    """A fake device answering on a fresh pty; ``.port.path`` is what the host opens."""
    dev = FakeDevice(PtyPort()).start()
    yield dev
    dev.stop()


@pytest.fixture
def memory_link() -> Iterator[tuple[Link, FakeDevice]]:
    """A handshaken link to a fake device over a lossless in-memory pair."""
    host, device = MemoryTransport.pair()
    dev = FakeDevice(MemoryPort(device)).start()
    link = Link(host)
    link.open()
    yield link, dev
    link.close()
    dev.stop()


@pytest.fixture
def emulator() -> Iterator[object]:
    """The real emulator in-process at full speed (``.address`` is its pty)."""
    from firmware_emulator.server import EmulatorServer

    srv = EmulatorServer(speedup="max")
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture
def emulator_link(emulator: object) -> Iterator[Link]:
    link = Link(SerialTransport(emulator.address))  # type: ignore[attr-defined]
    link.open()
    yield link
    link.close()
