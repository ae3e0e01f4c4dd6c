"""One fault report: what went wrong, where, and the instructions that led there."""

from __future__ import annotations

from dataclasses import dataclass, field

from capstone import CS_ARCH_ARM, CS_MODE_ARM, CS_MODE_THUMB, Cs

_MODES = {0x10: "USR", 0x11: "FIQ", 0x12: "IRQ", 0x13: "SVC", 0x17: "ABT", 0x1B: "UND",
          0x1F: "SYS"}
_CS = {False: Cs(CS_ARCH_ARM, CS_MODE_ARM), True: Cs(CS_ARCH_ARM, CS_MODE_THUMB)}


def mode_name(cpsr: int) -> str:
    return _MODES.get(cpsr & 0x1F, f"mode 0x{cpsr & 0x1F:02x}")


def disassemble(code: bytes, addr: int, thumb: bool = False) -> str:
    """One instruction as text (``.word 0x...`` when capstone does not know it)."""
    for insn in _CS[thumb].disasm(code, addr, 1):
        return f"{insn.mnemonic} {insn.op_str}".strip()
    return f".word 0x{int.from_bytes(code[:4], 'little'):08x}"


@dataclass
class TraceLine:
    addr: int
    code: bytes
    text: str
    where: str | None = None


@dataclass
class FaultReport:
    kind: str
    """unmapped access | undefined instruction | data abort | prefetch abort |
    stack overflow | hang | model"""
    message: str
    pc: int
    lr: int
    sp: int
    cpsr: int
    registers: list[int] = field(default_factory=list)
    time_s: float | None = None
    function: str | None = None
    trace: list[TraceLine] = field(default_factory=list)

    @property
    def mode(self) -> str:
        return mode_name(self.cpsr)

    def text(self) -> str:
        where = f" in {self.function}" if self.function else ""
        when = f" at device time {self.time_s * 1e3:.3f} ms" if self.time_s is not None else ""
        flags = []
        if self.cpsr & 0x80:
            flags.append("IRQ masked")
        if self.cpsr & 0x20:
            flags.append("Thumb")
        lines = [
            f"LPC2294 FAULT: {self.kind}: {self.message}",
            f"  PC=0x{self.pc:08x}{where}{when}",
            f"  LR=0x{self.lr:08x} SP=0x{self.sp:08x} CPSR=0x{self.cpsr:08x} "
            f"(mode {self.mode}{', ' + ', '.join(flags) if flags else ''})",
        ]
        if self.registers:
            regs = " ".join(f"r{i}=0x{v:08x}" for i, v in enumerate(self.registers))
            lines.append(f"  {regs}")
        if self.trace:
            lines.append("  last instructions executed (oldest first):")
            for t in self.trace:
                mark = ">" if t.addr == self.pc else " "
                loc = f"  <{t.where}>" if t.where else ""
                lines.append(f"  {mark} 0x{t.addr:08x}  {t.code.hex():8s}  {t.text}{loc}")
        return "\n".join(lines)
