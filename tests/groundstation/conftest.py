"""Fixtures for the ground-station tests: fake devices on ptys and in memory, the emulator."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import emulator_fixture  # noqa: E402
from gs_fakedevice import FakeDevice, PtyPort, linked  # noqa: E402

from groundstation.link import Link, MemoryTransport, SerialTransport  # noqa: E402

emulator = emulator_fixture.emulator  # a fixture: pytest finds it by this name


@pytest.fixture
def pty_device() -> Iterator[FakeDevice]:
    """A fake device answering on a fresh pty; ``.port.path`` is what the host opens."""
    dev = FakeDevice(PtyPort()).start()
    yield dev
    dev.stop()


@pytest.fixture
def memory_link() -> Iterator[tuple[Link, FakeDevice]]:
    """A handshaken link to a fake device over a lossless in-memory pair."""
    with linked(*MemoryTransport.pair()) as pair:
        yield pair


@pytest.fixture
def emulator_link(emulator: object) -> Iterator[Link]:
    link = Link(SerialTransport(emulator.address))
    link.open()
    yield link
    link.close()
