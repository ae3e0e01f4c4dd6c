"""The emulator's C fast path (firmware_emulator/arm/_fastmmio.c: the polled registers
answered without Python, no memory hooks) against its pure-Python path (ARM_FASTMMIO=0):
the same bytes and motor events, the same fault reports."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from arm_differential import run_arm

import protocol as p
from firmware_emulator.arm import DEFAULT_ELF, ArmDevice, ArmFault, cbuild
from firmware_emulator.config import EmulatorConfig

HELLO = p.Hello(p.PROTOCOL_MAJOR, 0, p.SCHEMA_HASH, "arm-fast")
SCRIPT = [(0, HELLO), (2, p.CmdCalibrate(1, 300)), (40, p.CmdStraight(2, 300, 400))]

pytestmark = pytest.mark.skipif(cbuild.load() is None,
                                reason="the C fast path could not be built here")


def _both(monkeypatch: pytest.MonkeyPatch, run: Callable[[], Any]) -> tuple[Any, Any]:
    fast = run()
    monkeypatch.setenv("ARM_FASTMMIO", "0")
    slow = run()
    monkeypatch.delenv("ARM_FASTMMIO")
    return fast, slow


@pytest.mark.skipif(not DEFAULT_ELF.exists(), reason="no ARM image: `make firmware`")
def test_the_c_path_sends_what_the_python_path_sends(monkeypatch: pytest.MonkeyPatch) -> None:
    fast, slow = _both(monkeypatch, lambda: run_arm(SCRIPT, 60, config=EmulatorConfig(seed=3),
                                                     drain=5))
    assert fast.device.cpu.bus.fast and not slow.device.cpu.bus.fast
    assert fast.host == slow.host and fast.motor == slow.motor
    sf, ss = fast.device.stats(), slow.device.stats()
    for key in ("slices", "instructions", "uart0", "uart1", "ads1256", "spi", "periods_entered"):
        assert sf[key] == ss[key], key
    # the polls and the idle request cost no Python callback on the C path
    assert fast.device.cpu.bus.fast_accesses > 5 * 6000
    assert sf["mmio_total"] < ss["mmio_total"] / 2


def _report(elf: Path, periods: int, **kw: Any) -> object:
    with pytest.raises(ArmFault) as info:
        ArmDevice(elf=elf, **kw).advance(periods)
    return info.value.report  # every field: registers, time, trace


@pytest.mark.parametrize("name", ["stack", "unmapped", "hang"])
def test_fault_reports_are_the_same_on_both_paths(monkeypatch: pytest.MonkeyPatch,
                                                  arm_images: dict[str, Path],
                                                  name: str) -> None:
    kw = {"hang_ms": 100} if name == "hang" else {}
    fast, slow = _both(monkeypatch, lambda: _report(arm_images[name], 30, **kw))
    assert fast == slow


def test_a_hang_in_the_board_code_replays_the_same(monkeypatch: pytest.MonkeyPatch,
                                                   arm_images: dict[str, Path]) -> None:
    """Spinning in fw_period with SPI0 and the UARTs in use: the replay restores the words
    the C side answers from, as the mirrors."""

    def run() -> object:
        dev = ArmDevice(elf=arm_images["stub"], hang_ms=50)
        dev.advance(2)
        dev.receive(b"H")
        with pytest.raises(ArmFault) as info:
            dev.advance(20)
        return info.value.report

    fast, slow = _both(monkeypatch, run)
    assert fast == slow
