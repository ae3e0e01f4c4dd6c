"""The ``emulator`` fixture of the test folders that drive the real emulator over a pty."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


@pytest.fixture
def emulator() -> Iterator[object]:
    """The real emulator in-process at full speed on a pty (``.address`` is its path)."""
    from firmware_emulator.server import EmulatorServer

    srv = EmulatorServer(speedup="max")
    srv.start()
    yield srv
    srv.stop()
