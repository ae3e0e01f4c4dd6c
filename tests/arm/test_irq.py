"""IRQ entry, the banked registers and the return, by hand on unicorn: the purpose-built
image records what its handler saw and whether the interrupted code's registers survived."""

from __future__ import annotations

import struct
from pathlib import Path

from firmware_emulator.arm import ArmDevice


def test_irq_entry_banking_and_return(arm_images: dict[str, Path]) -> None:
    dev = ArmDevice(elf=arm_images["irq"])
    dev.advance(2)
    addr = dev.image.symbol("irq_result")
    assert addr is not None
    count, cpsr, spsr, sp, lr, ok, main_sp, done = struct.unpack(
        "<8I", bytes(dev.cpu.uc.mem_read(addr, 32)))
    assert done == 1
    assert count >= 10
    assert cpsr & 0x1F == 0x12 and cpsr & 0x80  # IRQ mode, IRQs masked
    assert spsr & 0x1F == 0x13 and not spsr & 0x80  # interrupted: SVC with IRQs on
    irq_top = dev.image.symbol("__irq_stack_top")
    assert irq_top is not None and irq_top - 64 <= sp < irq_top  # the banked IRQ stack
    assert main_sp != sp and (main_sp >> 12) == 0x40003  # SVC's own stack
    del lr  # the compiler's IRQ prologue reuses LR: what the C code reads is not LR_irq
    assert ok == 1  # r4-r11, LR intact: SUBS PC, LR, #4 restored CPSR and the bank
