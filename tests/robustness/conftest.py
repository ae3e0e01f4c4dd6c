"""Fixtures for the robustness tests: one short real recording, made once, and the emulator."""

from __future__ import annotations

from pathlib import Path

import emulator_fixture
import pytest
from run_once import built_once

from groundstation.link import EmbeddedEmulator, EmbeddedTransport, Link
from groundstation.recording import Recorder

emulator = emulator_fixture.emulator  # a fixture: pytest finds it by this name


@pytest.fixture(scope="session")
def short_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished recording of the embedded emulator at full speed: calibrate, a 0.5 m move.
    Made once per run (by the first xdist worker that asks); the tests only read it."""

    def record(out: Path) -> dict[str, str]:
        path = out / "short.mcap"
        rec = Recorder(path, command_line="pytest")
        link = Link(EmbeddedTransport(EmbeddedEmulator(speedup="max")), listeners=[rec])
        try:
            link.open()
            link.calibrate(0.2).wait(30, check=True)
            link.straight(0.5, 0.48).wait(60, check=True)
        finally:
            link.close()
            rec.close()
        return {"path": str(path)}

    return Path(built_once(tmp_path_factory, "short_recording", record)["path"])

