"""Issue 13 in the UI: a full disk during a recording, and a port another station holds."""

from __future__ import annotations

import errno
import io
import os
from typing import Any

import pytest
from ui_support import log_texts, press, wait_until

from firmware_emulator.server import EmulatorServer
from groundstation.link import SerialTransport
from groundstation.recording import writer as writer_mod
from groundstation.ui.app import GroundStationApp
from groundstation.ui.backend import Health
from groundstation.ui.link_backend import LinkBackend

SIZE = (100, 30)


def _toasts(app: GroundStationApp) -> list[str]:
    shown: list[str] = []
    notify = app.notify

    def spy(message: str, *args: Any, **kwargs: Any) -> None:
        shown.append(message)
        notify(message, *args, **kwargs)

    app.notify = spy  # type: ignore[method-assign]
    return shown


class _SmallDisk(io.FileIO):
    def write(self, data: Any) -> int:
        if self.tell() + len(data) > 60_000:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return super().write(data)


async def test_a_full_disk_stops_the_recording_with_one_toast_and_the_link_carries_on(
        emulator_backend: LinkBackend, tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(writer_mod, "open", lambda path, mode: io.BufferedWriter(
        _SmallDisk(path, mode)), raising=False)
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    toasts = _toasts(app)
    async with app.run_test(size=SIZE) as pilot:
        await wait_until(pilot, lambda: app.connected, timeout=20, what="connected")
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: any("recording incomplete" in t
                                            for t in log_texts(app)),
                         timeout=30, what="the write failure in the log")
        assert sum("No space left on device" in t for t in toasts) == 1
        frames = app.snapshot.stats.rx_frames
        await wait_until(pilot, lambda: app.snapshot.stats.rx_frames > frames + 50,
                         timeout=10, what="the link still receiving")
        assert app.snapshot.health in (Health.OK, Health.DEGRADED)
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: any("recording saved" in t for t in log_texts(app)),
                         timeout=10, what="the recording closed")
    assert sum("recording incomplete" in t for t in log_texts(app)) == 1
    assert any("is incomplete" in t for t in log_texts(app))


async def test_the_ui_does_not_take_a_port_another_station_holds(tmp_path: Any) -> None:
    server = EmulatorServer(speedup=10)
    port = server.start()
    holder = SerialTransport(port)
    holder.open()
    backend = LinkBackend(port, reopen_s=0.2)
    app = GroundStationApp(backend, log_dir=tmp_path)
    try:
        async with app.run_test(size=SIZE) as pilot:
            await wait_until(pilot, lambda: app.snapshot.health == Health.FAILED, timeout=10,
                             what="refused")
            assert f"in use by pid {os.getpid()}" in app.snapshot.reason
            await wait_until(pilot, lambda: app._reopen_attempts >= 3, timeout=10,
                             what="three reopen attempts")
            assert not app.connected and holder.is_open  # tried again, never took it
            holder.close()
            await wait_until(pilot, lambda: app.connected, timeout=20,
                             what="connected once the other station let go")
    finally:
        backend.close()
        holder.close()
        server.stop()
