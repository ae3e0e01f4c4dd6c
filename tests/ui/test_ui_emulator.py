"""The UI through the real link layer against the embedded emulator (a child process on a pty,
10x speed-up, seeded): moves from the form, the emergency stop, refusals, record and replay."""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest
from lossy import LOSSY_HELLO_ATTEMPTS
from mcap.reader import make_reader
from ui_support import log_texts, press, screen_text, wait_until

from firmware_emulator.server import EmulatorServer
from groundstation.ui.app import GroundStationApp
from groundstation.ui.backend import Health
from groundstation.ui.link_backend import LinkBackend
from groundstation.ui.screens.replay import ReplayScreen
from groundstation.ui.widgets.braille_plot import BraillePlot
from groundstation.ui.widgets.command_panel import CommandPanel
from protocol import MoveState, StatusFlags

SIZE = (100, 30)


def travelled(path: BraillePlot) -> float:
    """How far the odometry series on the XY plot goes along x."""
    odometry = [s for s in path.series if s.label == "odometry"]
    return float(odometry[0].x[-1] - odometry[0].x[0]) if odometry else 0.0


def outcome(app: GroundStationApp) -> str:
    return app.views["dashboard"].query_one(CommandPanel).outcome_text


async def connect_and_calibrate(pilot, app: GroundStationApp) -> None:
    await wait_until(pilot, lambda: app.connected and app.params, timeout=20,
                     what="handshake and PARAM_LIST")
    await press(pilot, "c")
    await wait_until(pilot, lambda: app.snapshot.flags & StatusFlags.CALIBRATED, timeout=20,
                     what="calibrated")
    await wait_until(pilot, lambda: "calibrate 2 s: COMPLETED" in outcome(app), timeout=20,
                     what="calibration result")


@pytest.mark.slow
async def test_a_straight_from_the_form_updates_the_plots_and_ends_with_a_result(
        emulator_backend, tmp_path) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await connect_and_calibrate(pilot, app)
        wheels = app.screen.query_one("#plot-wheels", BraillePlot)
        renders = wheels.renders
        await press(pilot, "tab", *"0.5", "tab", *"0.4", "enter")
        await wait_until(pilot, lambda: "CMD_STRAIGHT" not in outcome(app)
                         and "COMPLETED in" in outcome(app), timeout=30, what="move result")
        # at 10x the move lasts about 0.13 s of wall time, less than a plot refresh or two:
        # the plot catches up with the data on its own schedule
        await wait_until(pilot, lambda: wheels.renders > renders and np.nanmax(
            {s.label: s for s in wheels.series}["R"].y) > 0.3, timeout=30,
            what="the wheel plot shows the measured speed up to ~0.4 m/s")
        path = app.screen.query_one("#path", BraillePlot)
        await wait_until(pilot, lambda: abs(travelled(path) - 0.5) < 0.05, timeout=30,
                         what="the XY path shows the 0.5 m")
        assert any(s.label == "intended" for s in path.series)
        assert any(s.label == "truth (sim)" for s in path.series)
        assert "0.5" in outcome(app) and "m" in outcome(app)


@pytest.mark.slow
async def test_the_emergency_stop_stops_the_robot(emulator_backend, tmp_path) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await connect_and_calibrate(pilot, app)
        await press(pilot, "tab", *"20", "tab", *"0.5", "enter")  # a long way: still driving
        await wait_until(pilot, lambda: app.snapshot.state == MoveState.STRAIGHT, timeout=20,
                         what="moving")
        source = app.live_source
        assert source is not None
        await wait_until(pilot, lambda: (source.window(0, 1e12).telemetry.last("meas_left")
                                         or 0) > 0.3, timeout=20, what="up to speed")
        await press(pilot, "space")
        await wait_until(pilot, lambda: app.snapshot.state == MoveState.ESTOP, timeout=30,
                         what="ESTOP state")
        await wait_until(pilot, lambda: any("straight 20 m" in t and "ABORTED_ESTOP" in t
                                            for t in log_texts(app)), timeout=30,
                         what="the move ends ABORTED_ESTOP")

        def at_rest() -> bool:
            tel = source.window(0, 1e12).telemetry
            last = [tel.last(n) for n in ("cmd_left", "cmd_right", "meas_left", "meas_right")]
            return all(v is not None and abs(v) < 0.01 for v in last) and last[:2] == [0, 0]

        await wait_until(pilot, at_rest, timeout=30, what="wheels at rest")
        assert "ESTOP" in screen_text(app).splitlines()[0]
        await press(pilot, "escape", "x")  # leave the field, clear the e-stop
        await wait_until(pilot, lambda: app.snapshot.state == MoveState.IDLE, timeout=30,
                         what="IDLE after clear-estop")


@pytest.mark.slow
async def test_bad_values_are_refused_by_the_ui_and_by_the_device(emulator_backend,
                                                                   tmp_path) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, timeout=20,
                         what="connected")
        sent = emulator_backend.link.stats.tx_by_type.get("CMD_STRAIGHT", 0)
        await press(pilot, "tab", *"1", "tab", *"0.9", "enter")  # above max_speed 0.8 m/s
        await wait_until(pilot, lambda: "above max_speed 0.8 m/s (device)" in outcome(app),
                         what="the UI's refusal")
        assert emulator_backend.link.stats.tx_by_type.get("CMD_STRAIGHT", 0) == sent
        await press(pilot, "shift+tab", "tab", *"0.3", "enter")  # fine, but not calibrated yet
        await wait_until(pilot, lambda: "NOT_CALIBRATED" in outcome(app), timeout=20,
                         what="the device's refusal")
        assert any("NOT_CALIBRATED" in t for t in log_texts(app))


@pytest.mark.slow
async def test_recording_produces_an_mcap_that_replays_the_same_data(emulator_backend,
                                                                      tmp_path) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        await connect_and_calibrate(pilot, app)
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: app.snapshot.recording is not None, timeout=30,
                         what="recording")
        await press(pilot, "tab", *"0.4", "enter")
        await wait_until(pilot, lambda: "COMPLETED in" in outcome(app), timeout=30,
                         what="move result")
        await press(pilot, "ctrl+r")
        await wait_until(pilot, lambda: any("recording saved" in t for t in log_texts(app)),
                         timeout=30, what="the recording closed and saved")
        files = sorted(tmp_path.glob("*.mcap"))
        assert len(files) == 1 and files[0].stat().st_size > 1000
        live = app.live_source
        assert live is not None
        await press(pilot, "ctrl+o")  # the dialog lists logs/ newest first
        await press(pilot, "enter")
        await wait_until(pilot, lambda: isinstance(app.screen, ReplayScreen)
                         and app.screen.player is not None, timeout=20, what="replay loaded")
        player = app.screen.player
        rec = player.data.telemetry
        assert len(rec) > 50
        same = live.window(rec.t[0], rec.t[-1]).telemetry
        # the same samples on the same device-time axis, value for value
        common = np.intersect1d(same.t, rec.t)
        assert len(common) >= 0.95 * len(rec)
        i_live = np.searchsorted(same.t, common)
        i_rec = np.searchsorted(rec.t, common)
        for name in ("yaw", "x", "meas_left", "cmd_right"):
            assert np.array_equal(same[name][i_live], rec[name][i_rec]), name
        await press(pilot, "end")
        path = app.screen.query_one("#path", BraillePlot)
        await wait_until(pilot, lambda: abs(travelled(path) - 0.4) < 0.05, timeout=30,
                         what="the replayed XY path shows the 0.4 m")
        assert any("move #" in e.text and "COMPLETED" in e.text for e in player.log_until())


@pytest.mark.slow
async def test_link_faults_show_as_degraded_then_lost_and_recovered(tmp_path) -> None:
    backend = LinkBackend(None, speedup=1, seed=4,
                          emulator_args=["--fault-drop", "0.002", "--fault-dir", "to-host",
                                         "--fault-seed", "7"],
                          link_options={"handshake_attempts": LOSSY_HELLO_ATTEMPTS})
    app = GroundStationApp(backend, log_dir=tmp_path)
    try:
        async with app.run_test(size=SIZE) as pilot:
            await wait_until(pilot, lambda: app.connected, timeout=20, what="connected")
            await wait_until(pilot, lambda: app.snapshot.health == Health.DEGRADED, timeout=20,
                             what="DEGRADED from dropped frames")
            assert "DEGRADED" in screen_text(app).splitlines()[0]
            # a damaged frame counts at its delimiter, the gap only at the next valid frame
            await wait_until(pilot, lambda: app.snapshot.stats.seq_gaps > 0, timeout=30,
                             what="a sequence gap")
            await press(pilot, "f3")
            await wait_until(pilot, lambda: "gaps" in screen_text(app), what="link panel")
            emulator = backend.link.transport.emulator
            emulator.proc.send_signal(signal.SIGUSR1)  # cut the link
            await wait_until(pilot, lambda: app.snapshot.health == Health.LOST, timeout=20,
                             what="LOST")
            assert "LINK LOST" in screen_text(app).splitlines()[0]
            emulator.proc.send_signal(signal.SIGUSR1)  # and back
            await wait_until(pilot, lambda: app.snapshot.health in (Health.OK, Health.DEGRADED),
                             timeout=20, what="recovered")
            await wait_until(pilot, lambda: any("restored" in t for t in log_texts(app)),
                             timeout=30, what="'link restored' in the log")
            assert any("link lost" in t for t in log_texts(app))
    finally:
        backend.close()


@pytest.mark.slow
async def test_a_port_that_fails_is_reopened_by_itself(tmp_path) -> None:
    # A USB adapter unplugged and plugged back: here a TCP device that goes away and comes
    # back on the same port. The UI reopens it every reopen_s and logs the outage once.
    first = EmulatorServer(speedup=10, tcp_port=0)
    url = first.start()
    again: EmulatorServer | None = None
    backend = LinkBackend(url, reopen_s=0.3)
    app = GroundStationApp(backend, log_dir=tmp_path)
    try:
        async with app.run_test(size=SIZE) as pilot:
            await wait_until(pilot, lambda: app.connected, timeout=20, what="connected")
            await press(pilot, "ctrl+r")
            await wait_until(pilot, lambda: app.snapshot.recording is not None, timeout=30,
                             what="recording")
            first.stop()  # the device vanishes
            await wait_until(pilot, lambda: app.snapshot.health == Health.FAILED, timeout=30,
                             what="FAILED")
            await wait_until(pilot, lambda: any("reopening" in t for t in log_texts(app)),
                             timeout=30, what="'reopening' in the log")
            await pilot.pause(0.5)  # an attempt or two against nothing
            again = EmulatorServer(speedup=10, tcp_port=int(url.rsplit(":", 1)[1]))
            again.start()
            await wait_until(pilot, lambda: any("port reopened after" in t
                                                for t in log_texts(app)),
                             timeout=20, what="the port reopened")
            await wait_until(pilot, lambda: app.connected and app.params, timeout=20,
                             what="handshake and PARAM_LIST again")
            assert app.snapshot.health in (Health.OK, Health.DEGRADED)
            texts = log_texts(app)
            assert sum("reopening" in t for t in texts) == 1
            assert sum("cannot connect" in t for t in texts) <= 1
            reopened_ns = time.time_ns()
            source = app.live_source
            assert source is not None
            t_now = source.window(0, 1e12).telemetry.t[-1]
            await wait_until(pilot, lambda: source.window(0, 1e12).telemetry.t[-1] > t_now + 1,
                             timeout=30, what="a second of telemetry after the reopen")
            await press(pilot, "ctrl+r")
            await wait_until(pilot, lambda: any("recording saved" in t for t in log_texts(app)),
                             timeout=30, what="the recording saved")
        # the recording carried on across the outage: frames from the second session are in it
        (path,) = tmp_path.glob("*.mcap")
        with path.open("rb") as f:
            after = sum(1 for _, ch, m in make_reader(f).iter_messages(topics=["/raw/rx"])
                        if m.log_time > reopened_ns)
        assert after > 50
    finally:
        backend.close()
        first.stop()
        if again is not None:
            again.stop()
