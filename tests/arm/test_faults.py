"""Each fault a firmware developer must see stops the emulator with one clear report."""

from __future__ import annotations

from pathlib import Path

import pytest

from firmware_emulator.arm import ArmDevice, ArmFault


def _fault(elf: Path, periods: int = 5, **kw: object) -> ArmFault:
    with pytest.raises(ArmFault) as info:
        dev = ArmDevice(elf=elf, **kw)
        dev.advance(periods)
    return info.value


def _common(f: ArmFault) -> str:
    text = str(f)
    assert text.startswith("LPC2294 FAULT: ")
    assert text.count("LPC2294 FAULT") == 1
    for field in ("PC=0x", "LR=0x", "SP=0x", "CPSR=0x", "mode ", "last instructions"):
        assert field in text
    return text


def test_unmapped_read(arm_images: dict[str, Path]) -> None:
    f = _fault(arm_images["unmapped"])
    text = _common(f)
    assert f.report.kind == "unmapped access"
    assert "read of 0x80000000" in text and "external memory" in text
    assert f.report.function is not None and f.report.function.startswith("main")
    assert f.report.trace[-1].addr == f.report.pc and f.report.trace[-1].text.startswith("ldr")


def test_undefined_instruction(arm_images: dict[str, Path]) -> None:
    f = _fault(arm_images["undefined"])
    _common(f)
    assert f.report.kind == "undefined instruction"
    assert "0xe7f000f0" in f.report.message
    assert f.report.trace[-1].addr == f.report.pc


def test_store_to_flash_is_a_data_abort(arm_images: dict[str, Path]) -> None:
    f = _fault(arm_images["dabort"])
    text = _common(f)
    assert f.report.kind == "data abort"
    assert "write to 0x00000100" in text and "read-only" in text
    assert f.report.trace[-1].text.startswith("str")


def test_jump_to_nowhere_is_a_prefetch_abort(arm_images: dict[str, Path]) -> None:
    f = _fault(arm_images["pabort"])
    _common(f)
    assert f.report.kind == "prefetch abort"
    assert f.report.pc == 0x3000_0000
    assert "0x30000000" in f.report.message
    assert f.report.mode == "SVC"


def test_stack_overflow_into_data(arm_images: dict[str, Path]) -> None:
    f = _fault(arm_images["stack"])
    text = _common(f)
    assert f.report.kind == "stack overflow"
    assert "stack guard" in text
    assert f.report.function is not None and f.report.function.startswith("deep")


def test_hang_without_servo_period(arm_images: dict[str, Path]) -> None:
    f = _fault(arm_images["hang"], periods=30, hang_ms=100)
    text = _common(f)
    assert f.report.kind == "hang"
    assert "no servo period" in text and "100 ms" in text
    assert len(f.report.trace) > 4  # the busy loop, replayed


def test_fault_cli_exits_nonzero_with_one_report(arm_images: dict[str, Path]) -> None:
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "firmware_emulator", "--firmware", "arm",
         "--elf", str(arm_images["unmapped"]), "--speedup", "max"],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert proc.stderr.count("LPC2294 FAULT") == 1, proc.stderr
    assert "unmapped access" in proc.stderr


def test_hang_in_the_real_board_code(arm_images: dict[str, Path]) -> None:
    """The test core's 'H' spins inside fw_period with the board's peripherals in use: the
    report comes from a replay of the slice with the mirrored status registers restored."""
    dev = ArmDevice(elf=arm_images["stub"], hang_ms=50)
    dev.advance(2)
    dev.receive(b"H")
    with pytest.raises(ArmFault) as info:
        dev.advance(20)
    f = info.value
    _common(f)
    assert f.report.kind == "hang"
    assert f.report.function is not None and f.report.function.startswith("fw_period")
    assert all(t.where and t.where.startswith("fw_period") for t in f.report.trace)
