"""The gyro scale calibration dialog (k on the dashboard): over the fake backend (the dialog's
steps and refusals) and over the embedded emulator (a real calibration answered from SIM_TRUTH,
and a cancel that writes nothing)."""

from __future__ import annotations

import asyncio

import pytest
from textual.widgets import Button
from ui_support import log_texts, press, screen_text, wait_until

from firmware_emulator.hardware import Plant, PlantParams
from groundstation.ui.app import GroundStationApp
from groundstation.ui.fake import FakeBackend
from groundstation.ui.screens.scalecal import ScaleCalibrationScreen
from protocol import MoveState

SIZE = (100, 30)
CLEAR = ("end", "ctrl+u")  # empty the focused field (ctrl+a is "home" in an Input)


def _dialog(app: GroundStationApp) -> ScaleCalibrationScreen:
    screen = app.screen
    assert isinstance(screen, ScaleCalibrationScreen)
    return screen


def _gyro_scale(app: GroundStationApp) -> int:
    return next(p.value for p in app.params if p.name == "gyro_scale")


async def _open(pilot, app: GroundStationApp) -> ScaleCalibrationScreen:
    await wait_until(pilot, lambda: app.connected and app.params, timeout=20,
                     what="handshake and PARAM_LIST")
    await press(pilot, "k")
    await wait_until(pilot, lambda: isinstance(app.screen, ScaleCalibrationScreen)
                     and getattr(app.focused, "id", "") == "scale-turns",
                     what="the scale calibration dialog, its turns field focused")
    return _dialog(app)


@pytest.mark.slow
async def test_bad_turns_and_end_errors_are_refused_with_the_reason(make_fake_app) -> None:
    backend = FakeBackend()
    app = make_fake_app(backend)
    async with app.run_test(size=SIZE) as pilot:
        dialog = await _open(pilot, app)
        await press(pilot, *CLEAR, *"9", "enter")  # the turns field has focus
        await wait_until(pilot, lambda: "-4..-1 or 1..4 full turns" in dialog.refusal,
                         what="turns refused")
        await press(pilot, *CLEAR, "1", "tab", *CLEAR, *"5", "enter")
        await wait_until(pilot, lambda: "outside" in dialog.refusal and "m/s" in dialog.refusal,
                         what="speed refused")
        await press(pilot, *CLEAR, *"0.3", "enter")
        await wait_until(pilot, lambda: dialog.step == "answer", what="the turns measured")
        assert "CCW positive" in screen_text(app)
        await press(pilot, *"200", "enter")
        await wait_until(pilot, lambda: "-180..180 deg" in dialog.refusal, what="200 deg refused")
        assert dialog.step == "answer"
        await press(pilot, *CLEAR, *"+-", "enter")
        await wait_until(pilot, lambda: "not a number of degrees" in dialog.refusal,
                         what="a non-number refused")
        await press(pilot, *CLEAR, *"-10.5", "enter")
        await wait_until(pilot, lambda: dialog.step == "confirm", what="the new scale shown")
        new = dialog.new_ppm
        assert new is not None and new == round(1e6 * (360 - 10.5) / 360.1)
        assert f"1000000 ppm (1.000000) → {new} ppm" in screen_text(app)
        await press(pilot, "escape")  # cancel at the confirm step
        await wait_until(pilot, lambda: not isinstance(app.screen, ScaleCalibrationScreen),
                         what="the dialog closed")
        assert _gyro_scale(app) == 1_000_000
        assert any("gyro_scale not changed" in t for t in log_texts(app))


async def _measure_one_turn(pilot, app: GroundStationApp) -> ScaleCalibrationScreen:
    dialog = await _open(pilot, app)
    await press(pilot, *CLEAR, "1", "enter")  # one turn at the default speed
    await wait_until(pilot, lambda: dialog.step == "running", what="running")
    await wait_until(pilot, lambda: dialog.step != "running", timeout=60,
                     what="the null calibration and the turn")
    assert dialog.step == "answer", dialog.refusal
    return dialog


@pytest.mark.slow
async def test_a_scale_calibration_answered_from_the_truth_writes_the_units_scale(
        emulator_backend, tmp_path) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        dialog = await _measure_one_turn(pilot, app)
        assert dialog.query_one("#scale-truth").display  # an emulator: the truth may answer
        await press(pilot, *"400", "enter")
        await wait_until(pilot, lambda: "-180..180 deg" in dialog.refusal, what="refused")
        # press(), not a click: the refusal line just moved the buttons, a click could land on
        # the layout before it
        dialog.query_one("#scale-truth", Button).press()
        await wait_until(pilot, lambda: dialog.step == "confirm", what="the new scale shown")
        new = dialog.new_ppm
        sets = emulator_backend.link.stats.tx_by_type.get("PARAM_SET", 0)
        dialog.query_one("#scale-write", Button).press()
        await wait_until(pilot, lambda: _gyro_scale(app) == new, timeout=20,
                         what="gyro_scale written and read back")
        assert emulator_backend.link.stats.tx_by_type.get("PARAM_SET", 0) > sets
    # the seeded unit's sensitivity ratio, as the CLI's test: to the turn tolerance and scrub
    unit = Plant(PlantParams(seed=3)).gyro.true_scale_factor
    assert new == pytest.approx(1e6 / unit, rel=0.005)


@pytest.mark.slow
async def test_cancelling_after_the_turns_writes_nothing(emulator_backend, tmp_path) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        dialog = await _measure_one_turn(pilot, app)
        sets = emulator_backend.link.stats.tx_by_type.get("PARAM_SET", 0)
        await press(pilot, *"2.5", "enter")
        await wait_until(pilot, lambda: dialog.step == "confirm", what="the new scale shown")
        await press(pilot, "escape")
        await wait_until(pilot, lambda: not isinstance(app.screen, ScaleCalibrationScreen),
                         what="the dialog closed")
        assert emulator_backend.link.stats.tx_by_type.get("PARAM_SET", 0) == sets
        device = await asyncio.to_thread(emulator_backend.list_params)  # asked of the device
        assert next(p.value for p in device if p.name == "gyro_scale") == 1_000_000


@pytest.mark.slow
@pytest.mark.parametrize(("turns", "key", "code"), [("4", "space", "ABORTED_ESTOP"),
                                                    ("-4", "s", "ABORTED")],  # -4: clockwise
                         ids=["emergency-stop", "stop-in-the-dialog"])
async def test_a_stop_ends_the_turns_and_nothing_is_written(emulator_backend, tmp_path,
                                                            turns: str, key: str,
                                                            code: str) -> None:
    app = GroundStationApp(emulator_backend, log_dir=tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        dialog = await _open(pilot, app)
        await press(pilot, *CLEAR, *turns, "enter")
        await wait_until(pilot, lambda: app.snapshot.state == MoveState.TURN, timeout=30,
                         what=f"turning ({dialog.step}: {dialog.refusal})")
        await press(pilot, key)
        await wait_until(pilot, lambda: dialog.step == "setup", timeout=20,
                         what="the calibration ended")
        assert code in dialog.refusal and "gyro_scale not changed" in dialog.refusal
        if key == "space":
            await wait_until(pilot, lambda: app.snapshot.state == MoveState.ESTOP, what="ESTOP")
        else:
            assert emulator_backend.link.stats.tx_by_type.get("CMD_STOP", 0) >= 1
        assert emulator_backend.link.stats.tx_by_type.get("PARAM_SET", 0) == 0
