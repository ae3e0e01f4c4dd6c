"""Issue 13 in the UI: a full disk during a recording, and a port another station holds."""

from __future__ import annotations

import errno
import io
import os
import random
from typing import Any

import pytest
from textual.widgets import DataTable, Static
from ui_support import log_texts, press, screen_text, wait_until

from firmware_emulator.server import EmulatorServer
from groundstation.link import SerialTransport
from groundstation.recording import writer as writer_mod
from groundstation.store import DeviceClock
from groundstation.ui.app import GroundStationApp
from groundstation.ui.backend import Health, LinkSnapshot
from groundstation.ui.fake import FakeBackend
from groundstation.ui.link_backend import LinkBackend
from groundstation.ui.replay_data import load_replay
from groundstation.ui.screens.params import ParamsScreen
from groundstation.ui.screens.replay import ReplayScreen
from groundstation.ui.widgets.status_bar import status_text

SIZE = (100, 30)


def _toasts(app: GroundStationApp) -> list[str]:
    shown: list[str] = []
    notify = app.notify

    def spy(message: str, *args: Any, **kwargs: Any) -> None:
        shown.append(message)
        notify(message, *args, **kwargs)

    app.notify = spy
    return shown


class _SmallDisk(io.FileIO):
    def write(self, data: Any) -> int:
        if self.tell() + len(data) > 60_000:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return super().write(data)


@pytest.mark.slow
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
                         timeout=30, what="the link still receiving")
        assert app.snapshot.health in (Health.OK, Health.DEGRADED)
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: any("recording saved" in t for t in log_texts(app)),
                         timeout=30, what="the recording closed")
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
            await wait_until(pilot, lambda: app.snapshot.health == Health.FAILED, timeout=30,
                             what="refused")
            assert f"in use by pid {os.getpid()}" in app.snapshot.reason
            await wait_until(pilot, lambda: app._reopen_attempts >= 3, timeout=30,
                             what="three reopen attempts")
            assert not app.connected and holder.is_open  # tried again, never took it
            holder.close()
            await wait_until(pilot, lambda: app.connected, timeout=20,
                             what="connected once the other station let go")
    finally:
        backend.close()
        holder.close()
        server.stop()


# --- items 5 and 16: the parameters screen --------------------------------------------------------


@pytest.mark.slow
async def test_parameters_screen_navigates_at_once_and_writes_the_row_shown(
        make_fake_app: Any) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, what="connect + params")
        await pilot.press("f4")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen), what="F4")
        screen = app.screen
        table = screen.query_one(DataTable)
        assert app.focused is table  # first visit: Down acts on the table
        for _ in range(6):  # kp -> ... -> dead_zone (id 7)
            await pilot.press("down")
        assert screen.current is not None and screen.current.name == "dead_zone"
        await pilot.press("e")
        assert "Set dead_zone" in screen_text(app)
        await pilot.press("ctrl+a", "ctrl+k", *"30", "enter")
        await wait_until(pilot, lambda: backend.params[6].value == 30, what="dead_zone set")
        assert backend.params[0].value == 18_000  # kp untouched


async def test_edit_on_a_read_only_row_says_why(make_fake_app: Any) -> None:
    app = make_fake_app()
    async with app.run_test(size=(100, 30)) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, what="connect + params")
        await pilot.press("f4")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen), what="F4")
        for _ in range(3):  # pid_a
            await pilot.press("down")
        await pilot.press("e")
        await wait_until(pilot, lambda: "pid_a is read-only: A = Kp" in screen_text(app),
                         what="why not")


@pytest.mark.slow
async def test_a_kp_write_refreshes_the_derived_pid_rows(emulator_backend: LinkBackend,
                                                       tmp_path: Any) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, timeout=20,
                         what="connect + params")
        pid_a = {p.name: p for p in app.params}["pid_a"].value
        await press(pilot, "f4")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen), what="F4")
        await press(pilot, "e", "ctrl+a", "ctrl+k", *"9", "enter")  # kp, the first row
        await wait_until(pilot, lambda: {p.name: p for p in app.params}["kp"].value == 9000,
                         timeout=30, what="kp written")
        await wait_until(pilot, lambda: {p.name: p for p in app.params}["pid_a"].value != pid_a,
                         timeout=30, what="pid_a read again without ctrl+g")
        shown = {p.name: p for p in app.params}["pid_a"].shown
        await wait_until(pilot, lambda: shown in screen_text(app), what="the new pid_a shown")


# --- item 17: a device that dies and comes back fresh ---------------------------------------------


@pytest.mark.slow
async def test_a_killed_device_is_one_toast_and_its_reboot_is_said(tmp_path: Any) -> None:
    first = EmulatorServer(speedup=10, tcp_port=0)
    url = first.start()
    again: EmulatorServer | None = None
    backend = LinkBackend(url, reopen_s=0.3)
    app = GroundStationApp(backend, log_dir=tmp_path)
    toasts = _toasts(app)
    try:
        async with app.run_test(size=SIZE) as pilot:
            await wait_until(pilot, lambda: app.connected and app.params, timeout=20,
                             what="connected")
            app.set_param(7, 30, "dead_zone")  # a value the reboot will lose
            await wait_until(pilot, lambda: {p.name: p for p in app.params}["dead_zone"].value
                             == 30, timeout=30, what="dead_zone set")
            await wait_until(pilot, lambda: (app.snapshot.device_time_s or 0) > 3, timeout=20,
                             what="some device time")
            first.stop()  # the device dies
            await wait_until(pilot, lambda: app.snapshot.health == Health.FAILED, timeout=30,
                             what="FAILED")
            await wait_until(pilot, lambda: app._reopen_attempts >= 3, timeout=30,
                             what="reopen attempts")
            again = EmulatorServer(speedup=10, tcp_port=int(url.rsplit(":", 1)[1]))
            again.start()  # a fresh device on the same port: it booted a moment ago
            await wait_until(pilot, lambda: any("device rebooted" in t for t in log_texts(app)),
                             timeout=20, what="the reboot said")
        assert sum(t.startswith("Link failed") for t in toasts) == 1
        assert not any("cannot read parameters" in t for t in toasts)
        (line,) = [t for t in log_texts(app) if "device rebooted" in t]
        assert "parameters are at their defaults" in line and "dead_zone 30" in line
    finally:
        backend.close()
        first.stop()
        if again is not None:
            again.stop()


# --- items 18 and 20: opening a recording ---------------------------------------------------------


def test_a_ui_recording_replays_with_its_device_and_both_clocks_named(
        emulator_backend: LinkBackend, tmp_path: Any) -> None:
    emulator_backend.connect()
    status = emulator_backend.start_recording(tmp_path)  # after the handshake, as the UI does
    link = emulator_backend.link
    assert link is not None
    frames = link.stats.rx.frames
    assert link.wait_for(lambda: link.stats.rx.frames > frames + 300, 20)
    emulator_backend.stop_recording()
    seen: list[float] = []
    data = load_replay(status.path, seen.append)
    assert data.device == "gyrobot-fw 1.0.0"  # from the metadata: no DEVICE_INFO frame in it
    assert data.duration > 0 and data.host_duration > 0
    assert seen and all(0.0 <= f <= 1.0 for f in seen) and seen == sorted(seen)


@pytest.mark.slow
async def test_the_replay_screen_labels_which_clock_a_duration_is_in(
        emulator_backend: LinkBackend, tmp_path: Any) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=(120, 30)) as pilot:
        await wait_until(pilot, lambda: app.connected, timeout=20, what="connected")
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: app.snapshot.recording is not None
                         and app.snapshot.recording.messages > 300, timeout=20, what="recorded")
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: any("recording saved" in t for t in log_texts(app)),
                         timeout=30, what="saved")
        (path,) = tmp_path.glob("*.mcap")
        app.open_replay(path)
        await wait_until(pilot, lambda: isinstance(app.screen, ReplayScreen)
                         and app.screen.player is not None, timeout=20, what="replay loaded")
        await pilot.pause()
        info = str(app.screen.query_one("#replay-info", Static).render())
        assert "gyrobot-fw 1.0.0 · " in info and "unknown device" not in info
        assert " device time · " in info and " recorded (host clock)" in info


def test_the_status_bar_shows_a_recording_being_opened() -> None:
    text = status_text(LinkSnapshot(health=Health.IDLE), loading="opening s.mcap  42 %")
    assert "⧗ opening s.mcap  42 %" in text.plain


def test_the_device_clock_never_goes_back() -> None:
    rng = random.Random(7)
    for _ in range(200):
        clock = DeviceClock()
        t = rng.randrange(0, 2**32)
        last = clock.at(t)
        for _ in range(40):
            t = (t + rng.choice([10, 10, 10, -5, -300, 1000, 2**31, -(2**31) - 5])) % 2**32
            now = clock.at(t)
            assert now >= last and now == clock.now
            last = now


# --- item 19: narrow terminals --------------------------------------------------------------------


@pytest.mark.parametrize("size", [(80, 24), (150, 40)])
async def test_labels_are_whole_at_80_and_150_columns(make_fake_app: Any,
                                                      size: tuple[int, int]) -> None:
    app = make_fake_app()
    async with app.run_test(size=size) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, what="connect + params")
        await pilot.pause()
        text = screen_text(app)
        assert "1 Straight" in text and "2 Turn" in text and "3 Polygon" in text
        footer = text.splitlines()[-1]
        assert "^r Rec " in footer and "^p palette" in footer


@pytest.mark.slow
async def test_the_parameters_keep_id_and_name_in_view_after_a_resize(
        make_fake_app: Any) -> None:
    app = make_fake_app()
    async with app.run_test(size=(140, 30)) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, what="connect + params")
        await pilot.press("f4")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen), what="F4")
        table = app.screen.query_one(DataTable)
        table.scroll_to(x=table.max_scroll_x, animate=False)  # read the meanings
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        table.scroll_to(x=table.max_scroll_x, animate=False)
        await pilot.pause()
        lines = screen_text(app).splitlines()
        assert lines[1].lstrip().startswith("id  name")
        assert any(line.lstrip().startswith("1   kp") for line in lines)
