"""The app against the fixed-data fake backend: keys, refusals, parameters, recording, health."""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from dataclasses import replace

import numpy as np
import pytest
from textual.app import App
from textual.pilot import Pilot
from textual.widgets import DataTable, Input
from ui_support import log_texts, screen_text, wait_until

from groundstation.errors import CommandRefused, NoAnswer
from groundstation.ui.app import GroundStationApp
from groundstation.ui.backend import CommandOutcome, Health
from groundstation.ui.fake import FakeBackend
from groundstation.ui.intended import Pose, intended_path
from groundstation.ui.screens.dialogs import HelpScreen
from groundstation.ui.screens.params import ParamsScreen
from groundstation.ui.series import Columns, TelemetryWindow
from groundstation.ui.widgets.braille_plot import BraillePlot
from groundstation.ui.widgets.command_panel import CommandPanel
from groundstation.ui.widgets.plots import PathPlot
from groundstation.ui.widgets.stable_footer import StableFooter, shown_bindings
from protocol import PARAMS, CmdEstop, CmdStraight, ResultCode

FOOTER_KEY = "FooterKey"  # Textual's key widget, by type name: its module is private


async def ready(pilot, app: GroundStationApp) -> None:
    await wait_until(pilot, lambda: app.connected and app.params, what="connect + params")
    await pilot.pause()


@contextlib.asynccontextmanager
async def running(app: GroundStationApp,
                  size: tuple[int, int] = (100, 30)) -> AsyncIterator[Pilot]:
    """``app`` running at ``size``, connected and with the device's parameters read."""
    async with app.run_test(size=size) as pilot:
        await ready(pilot, app)
        yield pilot


def panel(app: GroundStationApp) -> CommandPanel:
    return app.views["dashboard"].query_one(CommandPanel)


async def test_connects_and_shows_the_device_at_a_glance(make_fake_app) -> None:
    app = make_fake_app()
    async with running(app):
        text = screen_text(app)
        assert "LINK OK" in text and "gyrobot-emu 1.0.0" in text and "proto 1.0" in text
        assert "SPACE: E-STOP" in text
        assert "waiting for telemetry" not in text  # the plots have data
        assert any("connected: gyrobot-emu" in t for t in log_texts(app))


@pytest.mark.slow
@pytest.mark.parametrize("key", ["f2", "f3", "f4", "f5", "f6"])
async def test_emergency_stop_works_from_every_screen(make_fake_app, key: str) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press(key)
        await pilot.press("space")
        await wait_until(pilot, lambda: any(isinstance(m, CmdEstop) for m in backend.sent),
                         what="CMD_ESTOP sent")
        await wait_until(pilot, lambda: "ESTOP" in screen_text(app), what="ESTOP shown")


@pytest.mark.slow
async def test_emergency_stop_beats_a_focused_field_a_dialog_and_the_palette(
        make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press("tab")  # into the distance field
        assert isinstance(app.focused, Input)
        before = app.focused.value
        await pilot.press("space")
        await wait_until(pilot, lambda: len(backend.sent) == 1, what="first e-stop")
        assert app.focused.value == before  # the field did not get the key
        await pilot.press("f1")
        assert isinstance(app.screen, HelpScreen)
        await pilot.press("exclamation_mark")
        await wait_until(pilot, lambda: len(backend.sent) == 2, what="e-stop in help")
        await pilot.press("escape", "ctrl+p")
        await pilot.press("space")
        await wait_until(pilot, lambda: len(backend.sent) == 3, what="e-stop in the palette")
        assert all(isinstance(m, CmdEstop) for m in backend.sent)


@pytest.mark.slow
async def test_a_bad_form_value_is_refused_with_its_reason(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press("tab", *"150", "enter")  # distance 150 m: outside ±100 m
        assert backend.sent == []
        assert "outside -100 … 100 m" in panel(app).outcome_text
        assert app.focused is not None and app.focused.has_class("-refused")
        await pilot.press("tab", *"1.5", "shift+tab", *"1", "enter")  # speed > max_speed
        assert backend.sent == []
        assert "above max_speed 0.8 m/s (device)" in panel(app).outcome_text
        assert sum("not sent" in t for t in log_texts(app)) == 2


@pytest.mark.slow
async def test_a_valid_form_sends_and_shows_the_result(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press("tab", *"2.5", "enter")
        await wait_until(pilot, lambda: "COMPLETED" in panel(app).outcome_text, what="result")
        assert backend.sent == [CmdStraight(request_id=1, distance_mm=2500, speed_mm_s=300)]
        assert app.intended is not None and app.intended.x[-1] - app.intended.x[0] > 2.4


@pytest.mark.slow
async def test_a_refusal_from_the_device_names_code_and_field(make_fake_app) -> None:
    backend = FakeBackend()
    backend.outcomes[CmdStraight] = lambda m: CommandOutcome(
        "CMD_STRAIGHT", False, "CMD_STRAIGHT refused: DENIED_ESTOP", ResultCode.DENIED_ESTOP, 7)
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press("enter")  # the form's defaults
        await wait_until(pilot, lambda: "DENIED_ESTOP" in panel(app).outcome_text,
                         what="refusal shown")
        assert any("DENIED_ESTOP" in t for t in log_texts(app))


@pytest.mark.slow
async def test_keys_send_the_other_commands(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press("s", "c", "x", "z")
        await wait_until(pilot, lambda: len(backend.sent) == 4, what="four commands")
        names = sorted(m.DEF.name for m in backend.sent)
        assert names == ["CMD_CALIBRATE", "CMD_CLEAR_ESTOP", "CMD_RESET_POSE", "CMD_STOP"]
        await pilot.press("g")  # gyro off: PARAM_SET gyro_enabled = 0
        await wait_until(pilot, lambda: backend.params[7].value == 0, what="gyro_enabled 0")


@pytest.mark.slow
async def test_parameters_screen_checks_ranges_and_shows_refusals(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        await pilot.press("f4")
        screen = app.screen
        assert isinstance(screen, ParamsScreen)
        table = screen.query_one(DataTable)
        assert table.row_count == len(PARAMS)  # every row of the protocol's table
        table.move_cursor(row=9)  # max_speed
        await pilot.pause()
        await pilot.press("e", *"5000", "enter")
        await wait_until(pilot, lambda: "outside 10 … 2000 mm/s" in screen_text(app),
                         what="local refusal")
        assert backend.params[9].value == 800
        await pilot.press("ctrl+a", "ctrl+k", *"1200", "enter")
        await wait_until(pilot, lambda: backend.params[9].value == 1200, what="max_speed set")
        await wait_until(pilot, lambda: app.speed_limits.max_mm_s == 1200, what="limits")

        def busy(param_id: int, raw: int) -> object:
            raise CommandRefused("PARAM_SET", 3, ResultCode.REJECTED_BUSY, None, 0)

        backend.set_param = busy
        await pilot.press("ctrl+a", "ctrl+k", *"900", "enter")
        await wait_until(pilot, lambda: "REJECTED_BUSY" in screen_text(app),
                         what="device refusal")


@pytest.mark.slow
async def test_recording_key_shows_the_file(make_fake_app) -> None:
    app = make_fake_app()
    async with running(app) as pilot:
        await pilot.press("ctrl+r")
        await wait_until(pilot, lambda: "● REC 123.5 kB" in screen_text(app), what="REC")
        await pilot.press("ctrl+r")
        await wait_until(pilot, lambda: "REC" not in screen_text(app).splitlines()[0],
                         what="REC gone")
        assert any("recording stopped" in t for t in log_texts(app))


@pytest.mark.slow
async def test_plots_are_not_rebuilt_when_nothing_changed(make_fake_app) -> None:
    app = make_fake_app()
    async with running(app) as pilot:
        await wait_until(pilot, lambda: app.ticks > 3, what="ticks")
        plots = list(app.screen.query(BraillePlot))
        before = [p.renders for p in plots]
        start = app.ticks
        await wait_until(pilot, lambda: app.ticks >= start + 5, what="five more ticks")
        assert [p.renders for p in plots] == before


@pytest.mark.slow
async def test_link_health_and_a_failed_connect_are_shown(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:
        backend.health = Health.LOST
        await wait_until(pilot, lambda: "LINK LOST" in screen_text(app), what="LINK LOST")
    failing = FakeBackend(connect_error=NoAnswer("/dev/ttyUSB0", 4, 0, 0))
    app = make_fake_app(failing)
    async with app.run_test(size=(100, 30)) as pilot:
        await wait_until(pilot, lambda: "NO LINK" in screen_text(app), what="NO LINK")
        assert any("no answer to 4 HELLOs" in t for t in log_texts(app))
        await pilot.press("c", "space")  # no link: refused in the log, nothing crashes
        await wait_until(pilot, lambda: sum("no link" in t for t in log_texts(app)) >= 2,
                         what="no-link refusals")


@pytest.mark.slow
async def test_backend_errors_do_not_crash_the_ui(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with running(app) as pilot:

        def broken() -> object:
            raise OSError("port vanished")

        backend.snapshot = broken

        def explode(command: object, on_progress: object = None) -> object:
            raise RuntimeError("boom")

        backend.execute = explode
        await pilot.press("s")
        await wait_until(pilot, lambda: any("port vanished" in t for t in log_texts(app)),
                         what="tick error logged")
        await wait_until(pilot, lambda: any("boom" in t for t in log_texts(app)),
                         what="command error logged")
        assert app.is_running


@pytest.mark.slow
async def test_help_and_palette_cover_every_action(make_fake_app) -> None:
    app = make_fake_app()
    async with running(app) as pilot:
        titles = {c.title for c in app.get_system_commands(app.screen)}
        for wanted in ("EMERGENCY STOP", "Stop", "Calibrate gyro", "Gyro on/off",
                       "Clear emergency stop", "Zero pose", "Start/stop recording",
                       "Open recording", "Show Dashboard", "Show Link", "Show Params",
                       "Show Events", "Show Replay", "Help", "Send straight form"):
            assert wanted in titles
        await pilot.press("f1")
        text = screen_text(app)
        assert "EMERGENCY STOP" in text and "ctrl+r" in text
        await pilot.press("escape")
        assert not isinstance(app.screen, HelpScreen)


@pytest.mark.slow
async def test_the_layout_fits_80x24(make_fake_app) -> None:
    app = make_fake_app()
    async with running(app, (80, 24)) as pilot:
        text = screen_text(app)
        for visible in ("LINK OK", "E-STOP", "Yaw [deg]", "Wheels", "Path", "Distance",
                        "Send", "Calib"):
            assert visible in text
        await pilot.press("f3")
        assert "received" in screen_text(app)


def test_fake_outcome_factory_contract() -> None:
    # guards the fake against drifting from the interface the tests rely on
    b = FakeBackend()
    out = b.execute(CmdStraight(request_id=1, distance_mm=1, speed_mm_s=100))
    assert out.ok and out.result == ResultCode.COMPLETED
    assert replace(out, ok=False).ok is False


@pytest.mark.slow
async def test_the_footer_is_not_rebuilt_by_a_screen_switch(make_fake_app) -> None:
    # each rebuild creates and styles a widget per key: that was most of a screen switch
    app = make_fake_app()
    async with running(app, (160, 48)) as pilot:
        footer = app.views["dashboard"].query_one(StableFooter)
        keys = list(footer.query(FOOTER_KEY))
        assert keys and any(k.description == "Stop" for k in keys)
        for _ in range(3):
            await pilot.press("f5")
            await wait_until(pilot, lambda: app.screen is not app.views["dashboard"],
                             what="the log screen")
            await pilot.press("f2")
            await wait_until(pilot, lambda: app.screen is app.views["dashboard"],
                             what="the dashboard")
        await pilot.pause()
        assert list(footer.query(FOOTER_KEY)) == keys  # the same widgets, not new ones
        # what it shows is still exactly what the dashboard's bindings say
        assert footer._shown == shown_bindings(app.screen)


@pytest.mark.slow
async def test_a_screen_comes_back_restyled_only_when_its_styles_may_have_changed(
        make_fake_app) -> None:
    app = make_fake_app()
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        dash = app.screen
        restyled: list[bool] = []
        original = dash.update_node_styles

        def counted(animate: bool = True) -> None:
            restyled.append(True)
            original(animate=animate)

        dash.update_node_styles = counted
        await pilot.press("f5", "f2")
        await wait_until(pilot, lambda: app.screen is dash, what="back on the dashboard")
        assert restyled == []  # nothing it depends on changed: no node restyled
        panel_bg = dash.query_one(CommandPanel).styles.background
        await pilot.press("f5")
        app.theme = "textual-light" if app.theme != "textual-light" else "textual-dark"
        await pilot.press("f2")
        await wait_until(pilot, lambda: app.screen is dash, what="back on the dashboard")
        await pilot.pause()
        assert restyled and dash.query_one(CommandPanel).styles.background != panel_bg


async def test_the_live_plots_show_samples_left_in_an_unfinished_cell_once_they_stop(
        make_fake_app) -> None:
    import numpy as np

    from groundstation.ui.series import ArraysSource, Columns

    class Growing(ArraysSource):  # a live source whose samples the test feeds
        def feed(self, t_end: float) -> None:
            t = np.arange(0.0, t_end + 1e-9, 0.01)
            self.telemetry = Columns(t, {"yaw": np.sin(t)})
            self._version += 1

    app = make_fake_app()
    async with app.run_test(size=(120, 40)) as pilot:
        await wait_until(pilot, lambda: app.connected, what="connected")
        source = Growing(Columns())
        app.live_source = source
        dash = app.screen
        yaw = dash.query_one("#plot-yaw", BraillePlot)
        source.feed(10.0)
        dash.refresh_plots()  # the grid starts here: the edge is the newest sample
        assert yaw._xlim is not None and yaw._xlim[1] == 10.0
        source.feed(10.03)  # less than a cell (20 s over 113 cells) later: not shown yet
        dash.refresh_plots()
        assert yaw._xlim[1] == 10.0
        dash.refresh_plots()  # no new samples on the next tick: the link stopped
        assert yaw._xlim[1] > 10.03
        source.feed(10.05)  # samples again: the edge stays, it does not step back
        dash.refresh_plots()
        assert yaw._xlim[1] > 10.03


async def test_the_path_is_redrawn_only_when_its_points_change(make_fake_app) -> None:
    # a resting robot: the window slides over thousands of copies of one pose, one picture
    app = make_fake_app()
    async with app.run_test(size=(100, 30)) as pilot:
        await ready(pilot, app)
        path = app.screen.query_one(PathPlot)
        n = 500
        t = np.arange(n) / 100.0

        def window(x: np.ndarray, y: np.ndarray) -> TelemetryWindow:
            return TelemetryWindow(Columns(t[:len(x)], {"x": x, "y": y}))

        rest = np.full(n, 0.25)
        path.show(window(rest, rest))
        await pilot.pause()
        renders = path.renders
        path.show(window(rest[:-7], rest[:-7]))  # fewer samples of the same pose
        assert path.renders == renders
        moved = rest.copy()
        moved[-1] = 0.5
        path.show(window(moved, rest))
        assert path.renders == renders + 1
        path.show(window(moved, rest), intended_path(CmdStraight(request_id=1, distance_mm=1000,
                                                                 speed_mm_s=300),
                                                     Pose(0.0, 0.0, 0.0)))
        assert path.renders == renders + 2


async def test_a_screen_built_before_is_switched_to_without_textuals_delay(
        make_fake_app, monkeypatch: pytest.MonkeyPatch) -> None:
    # Textual's switch_mode holds the next frame back 50 ms to mask a screen being built;
    # only a first visit builds one
    delays: list[float] = []
    monkeypatch.setattr(App, "delay_update", lambda self, delay=0.05: delays.append(delay))
    app = make_fake_app()
    async with app.run_test(size=(100, 30)) as pilot:
        await ready(pilot, app)
        await app.switch_mode("log")  # first visit: built now, behind the delay
        assert len(delays) == 1
        await app.switch_mode("dashboard")
        await app.switch_mode("log")
        assert len(delays) == 1
        await pilot.pause()
        text = screen_text(app)  # the log screen, drawn whole: no plot left over
        assert "connected:" in text and "Yaw [deg]" not in text
