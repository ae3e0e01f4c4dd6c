"""Snapshots of the main screens with fixed data (fake backend, fixed clocks, 100x30 unless
noted). Update deliberately with ``pytest tests/ui --snapshot-update -n0`` (in one process: xdist
workers cannot remove stale snapshots) and review the SVGs."""

from __future__ import annotations

from collections.abc import Awaitable, Callable

import pytest
from textual.pilot import Pilot
from ui_support import wait_until

from groundstation.ui.fake import fake_replay_data
from groundstation.ui.messages import ReplayLoaded
from groundstation.ui.screens.replay import ReplayScreen

SIZE = (100, 30)


async def _ready(pilot) -> None:
    app = pilot.app
    await wait_until(pilot, lambda: app.connected and app.params, what="connect + params")
    await wait_until(pilot, lambda: app.ticks >= 2, what="two ticks")
    await pilot.pause()


def _ready_then(*keys: str) -> Callable[[Pilot], Awaitable[None]]:
    """A ``run_before``: the app ready, then ``keys`` pressed and their effect drawn."""

    async def run_before(pilot: Pilot) -> None:
        await _ready(pilot)
        await pilot.press(*keys)
        await pilot.pause()

    return run_before


@pytest.mark.slow
def test_dashboard(snap_compare, make_fake_app) -> None:
    assert snap_compare(make_fake_app(), terminal_size=SIZE, run_before=_ready)


def test_dashboard_80x24(snap_compare, make_fake_app) -> None:
    assert snap_compare(make_fake_app(), terminal_size=(80, 24), run_before=_ready)


@pytest.mark.slow
def test_dashboard_refused_value(snap_compare, make_fake_app) -> None:
    async def run_before(pilot) -> None:
        await _ready(pilot)
        await pilot.press("3", "tab", *"30", "enter", "escape")  # a 30-sided polygon

    assert snap_compare(make_fake_app(), terminal_size=SIZE, run_before=run_before)


@pytest.mark.slow
@pytest.mark.parametrize("keys", [
    pytest.param(("f3",), id="link"),
    pytest.param(("f4", "down", "down"), id="params"),
    pytest.param(("f5",), id="event_log"),
    pytest.param(("f1",), id="help"),
])
def test_screen(snap_compare, make_fake_app, keys: tuple[str, ...]) -> None:
    assert snap_compare(make_fake_app(), terminal_size=SIZE, run_before=_ready_then(*keys))


@pytest.mark.slow
def test_replay_screen(snap_compare, make_fake_app, replay_clock) -> None:
    async def run_before(pilot) -> None:
        app = pilot.app
        await _ready(pilot)
        app.post_message(ReplayLoaded(fake_replay_data()))
        await wait_until(pilot, lambda: isinstance(app.screen, ReplayScreen)
                         and app.screen.player is not None, what="replay loaded")
        screen = app.screen
        screen.player.seek(screen.player.data.start + 7.5)
        screen.action_faster()  # 2x, paused: the shown clock is fixed
        await pilot.pause()

    assert snap_compare(make_fake_app(), terminal_size=SIZE, run_before=run_before)


@pytest.mark.slow
def test_scale_calibration_dialog(snap_compare, make_fake_app) -> None:
    async def run_before(pilot) -> None:
        await _ready(pilot)
        await pilot.press("k")
        await wait_until(pilot, lambda: getattr(pilot.app.focused, "id", "") == "scale-turns",
                         what="the dialog, its turns field focused")
        pilot.app.focused.cursor_blink = False  # a blinking cursor is a coin toss per picture
        await pilot.pause()

    assert snap_compare(make_fake_app(), terminal_size=SIZE, run_before=run_before)


@pytest.mark.slow
def test_scale_calibration_dialog_confirm(snap_compare, make_fake_app) -> None:
    async def run_before(pilot) -> None:
        await _ready(pilot)
        await pilot.press("k", "enter")  # the defaults: 2 turns at 0.32 m/s
        await wait_until(pilot, lambda: getattr(pilot.app.screen, "step", "") == "answer",
                         what="the turns measured")
        await pilot.press(*"-21", "enter")
        await wait_until(pilot, lambda: getattr(pilot.app.screen, "step", "") == "confirm",
                         what="the new scale shown")
        await pilot.pause()

    assert snap_compare(make_fake_app(), terminal_size=SIZE, run_before=run_before)
