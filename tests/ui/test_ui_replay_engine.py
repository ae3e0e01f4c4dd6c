"""One replay engine (issue 16 part 2): the UI's replay and the CLI's show the same samples, on
the device-time axis the live view draws, with one rule after a reboot; a crashed recording
(no summary) still opens."""

from __future__ import annotations

import json
import re
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from replay_sessions import REBOOT_AT, write_session
from ui_support import screen_text, wait_until

from groundstation.cli.main import main
from groundstation.recording import Player, Recording, load_timeline
from groundstation.store import DeviceClock, Store
from groundstation.ui.live_source import LiveSource
from groundstation.ui.replay_data import load_replay
from groundstation.ui.screens.replay import ReplayScreen


@pytest.fixture
def session(tmp_path: Path) -> Path:
    path = tmp_path / "session.mcap"
    write_session(path)
    return path


def test_after_a_reboot_the_axis_goes_on_10_ms_after_the_last_time(session: Path) -> None:
    timeline = load_timeline(session)
    t = timeline.telemetry["device_time"]
    assert timeline.reboots == 1 and len(t) == 600
    assert np.all(np.diff(t) > 0)  # one monotonic axis: nothing drawn over older samples
    assert t[REBOOT_AT] - t[REBOOT_AT - 1] == pytest.approx(DeviceClock.REBOOT_STEP_MS / 1e3)
    assert np.allclose(np.diff(t[REBOOT_AT:]), 0.010)  # and keeps the device's own spacing
    (boot,) = [e for e in timeline.log if e.code == "BOOT"]
    assert boot.device_time_s == pytest.approx(t[REBOOT_AT])
    device = Player(timeline=timeline, speed=0, clock="device")
    assert device.duration_s == pytest.approx(t[-1] - t[0])  # the CLI paces on the same axis


def test_live_and_replay_of_one_session_show_the_same_times(session: Path) -> None:
    timeline = load_timeline(session)
    store = Store()
    live = LiveSource(store)
    for ri in timeline.items:  # the frames, as the link would have handed them over
        if ri.direction == "rx":
            store.ingest(ri.item, ri.t_ns)
    live.poll()
    shown = live.window(-1e9, 1e9)
    replay = load_replay(session)
    assert np.array_equal(shown.telemetry.t, replay.telemetry.t)
    assert np.array_equal(shown.truth.t, replay.truth.t)
    assert np.array_equal(shown.telemetry["yaw"], replay.telemetry["yaw"])
    live_events = {e.code: e.device_time_s for e in store.events}
    assert live_events["BOOT"] == next(e.device_time_s for e in replay.log if e.code == "BOOT")


@pytest.mark.slow
async def test_the_ui_replay_and_the_cli_replay_give_the_same_samples(
        session: Path, make_fake_app: Any, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(session), "--speed", "max", "--json", "--messages",
                 "TELEMETRY"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    cli = [(rec["device_t"], rec["fields"]["yaw_mdeg"], rec["fields"]["x_mm"])
           for rec in lines if rec.get("msg") == "TELEMETRY"]
    app = make_fake_app()
    async with app.run_test(size=(120, 30)) as pilot:
        app.open_replay(session)
        await wait_until(pilot, lambda: isinstance(app.screen, ReplayScreen)
                         and app.screen.player is not None, timeout=20, what="replay open")
        screen = app.screen
        assert isinstance(screen, ReplayScreen) and screen.player is not None
        player = screen.player
        player.seek(player.data.end)  # everything shown
        await pilot.pause()
        tel = player.window(player.data.start, player.data.end).telemetry
        ui = [(float(t), round(y * 1e3), round(x * 1e3))
              for t, y, x in zip(tel.t, tel["yaw"], tel["x"], strict=True)]
    assert len(ui) == len(cli) == 600
    for (t_ui, *v_ui), (t_cli, *v_cli) in zip(ui, cli, strict=True):
        assert t_ui == pytest.approx(t_cli, abs=1e-6) and v_ui == v_cli


def _cut_summary(src: Path, dst: Path) -> None:
    """The file as a killed writer leaves it: everything before the summary section."""
    from mcap.reader import make_reader

    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        end = max(c.chunk_start_offset + c.chunk_length + c.message_index_length
                  for c in summary.chunk_indexes)
    dst.write_bytes(src.read_bytes()[:end])


def test_a_recording_without_a_summary_opens(session: Path, tmp_path: Path) -> None:
    crashed = tmp_path / "crashed.mcap"
    _cut_summary(session, crashed)
    assert Recording(crashed).truncated
    seen: list[float] = []
    data = load_replay(crashed, seen.append)
    whole = load_replay(session)
    assert np.array_equal(data.telemetry.t, whole.telemetry.t)  # every sample, same axis
    assert "truncated" in data.note and "recover" in data.note
    assert seen and seen == sorted(seen) and all(0.0 <= f <= 1.0 for f in seen)
    assert Player(crashed, speed=0).items  # the CLI's view opens it too


def test_a_long_recording_hands_out_its_first_part_once(session: Path) -> None:
    parts: list[Any] = []
    whole = load_timeline(session, partial=parts.append, partial_frames=200)
    (first,) = parts
    assert not first.loaded and whole.loaded
    n = len(first.telemetry)
    assert 0 < n < len(whole.telemetry)
    assert np.array_equal(first.telemetry, whole.telemetry[:n])  # the same axis, extended
    assert load_timeline(session, partial=parts.append, partial_frames=10**6).loaded
    assert len(parts) == 1  # a file shorter than the first part: no part handed out


async def test_the_replay_screen_opens_on_the_first_part_and_takes_the_rest(
        session: Path, make_fake_app: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from groundstation.recording import timeline
    from groundstation.ui.replay_player import ReplayPlayer

    monkeypatch.setattr(timeline, "PARTIAL_FRAMES", 200)
    extended: list[int] = []
    extend = ReplayPlayer.extend

    def spy(self: ReplayPlayer, data: Any) -> None:
        extended.append(len(self.data.telemetry))
        extend(self, data)

    monkeypatch.setattr(ReplayPlayer, "extend", spy)
    app = make_fake_app()
    async with app.run_test(size=(120, 30)) as pilot:
        app.open_replay(session)
        await wait_until(pilot, lambda: app.replay_player is not None
                         and app.replay_player.data.loaded and not app.replay_loading,
                         timeout=20, what="whole recording loaded")
        await pilot.pause()
        screen = app.screen
        assert isinstance(screen, ReplayScreen) and screen.player is app.replay_player
        assert len(extended) == 1 and 0 < extended[0] < 600  # the first part, then the whole
        assert len(screen.player.data.telemetry) == 600
        assert screen.player.clock.end == screen.player.data.end


def test_a_damaged_chunk_is_skipped_and_the_rest_replays(session: Path, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    with open(session, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 3
    mid = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[
        len(summary.chunk_indexes) // 2]
    data = bytearray(session.read_bytes())
    data[mid.chunk_start_offset + mid.chunk_length // 2] ^= 0xFF
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    timeline = load_timeline(damaged)
    whole = load_timeline(session)
    assert 0 < len(timeline.telemetry) < len(whole.telemetry)
    assert timeline.damage is not None and "1 damaged chunk(s) skipped" in timeline.damage
    assert "recover" in timeline.note
    kept = set(timeline.telemetry["device_time"].tolist())
    assert kept <= set(whole.telemetry["device_time"].tolist())  # the same axis, minus a part


async def test_the_status_bar_shows_the_progress_while_a_long_recording_loads(
        session: Path, make_fake_app: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    # issue 17 item 5: a recording that takes longer than a moment shows how far it is read;
    # the loading thread is held halfway (by its own progress report) while the screen is read
    from groundstation.recording import timeline
    from groundstation.ui import app as app_module

    monkeypatch.setattr(timeline, "PARTIAL_FRAMES", 200)
    real = app_module.load_replay
    halfway, go_on = threading.Event(), threading.Event()

    def held(path: Path, progress: Any = None, partial: Any = None) -> Any:
        def report(fraction: float) -> None:
            progress(fraction)
            if fraction >= 0.5 and not halfway.is_set():
                halfway.set()
                go_on.wait(30)

        return real(path, report, partial)

    monkeypatch.setattr(app_module, "load_replay", held)
    app = make_fake_app()
    async with app.run_test(size=(120, 30)) as pilot:
        app.open_replay(session)
        await wait_until(pilot, halfway.is_set, timeout=20, what="halfway through the file")
        shown = re.compile(r"⧗ opening session\.mcap +(\d+) %")

        def percent() -> int:
            found = shown.search(screen_text(app))
            return int(found.group(1)) if found else -1

        # (a tick before the hold may still be on screen: the next shows where the read is)
        await wait_until(pilot, lambda: percent() >= 50, what="the progress shown")
        assert percent() < 100
        assert isinstance(app.screen, ReplayScreen)  # on the first part meanwhile
        go_on.set()
        await wait_until(pilot, lambda: app.replay_player is not None
                         and app.replay_player.data.loaded and not app.replay_loading,
                         timeout=20, what="whole recording loaded")
        await wait_until(pilot, lambda: "⧗" not in screen_text(app), what="progress gone")
