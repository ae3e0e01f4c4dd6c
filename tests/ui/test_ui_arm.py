"""Smoke test: the UI drives the ARM image on the emulated LPC2294 (`--firmware arm` passed
through to the embedded emulator): the handshake, the parameter list, the board's name and
build id on the link screen, and an emergency stop acknowledged by the firmware."""

from __future__ import annotations

import pytest
from ui_support import press, screen_text, wait_until

from firmware_emulator.arm import DEFAULT_ELF
from firmware_emulator.arm.image import load_image
from groundstation.ui.app import GroundStationApp
from groundstation.ui.link_backend import LinkBackend
from protocol import StatusFlags

pytestmark = pytest.mark.skipif(not DEFAULT_ELF.exists(),
                                reason="no ARM image: `make firmware` builds it")


@pytest.mark.slow
async def test_the_ui_drives_the_emulated_chip(tmp_path) -> None:
    backend = LinkBackend(None, speedup="max", seed=3,
                          emulator_args=("--firmware", "arm"),
                          # a chip below real time: the link's wall-clock patience, stretched
                          link_options={"lost_after_s": 20.0, "handshake_interval_s": 3.0,
                                        "command_options": {"retry_interval": 5.0,
                                                            "probe_after": 10.0,
                                                            "lost_after": 60.0}})
    try:
        app = GroundStationApp(backend, log_dir=tmp_path)
        async with app.run_test(size=(100, 30)) as pilot:
            await wait_until(pilot, lambda: app.connected and app.params, timeout=180,
                             what="handshake and PARAM_LIST from the ARM firmware")
            await press(pilot, "f3")
            build_id = load_image(DEFAULT_ELF).build_id
            await wait_until(pilot, lambda: f"on LPC2294, serial {build_id}" in screen_text(app),
                             timeout=30, what="the board and build id on the link screen")
            await press(pilot, "space")
            await wait_until(pilot, lambda: app.snapshot.flags & StatusFlags.ESTOP, timeout=120,
                             what="the firmware in e-stop")
    finally:
        backend.close()
