"""The vectored interrupt controller (ARM PL190 at 0xFFFFF000), UM10114 "Vectored interrupt
controller".

Sources raise raw requests by channel (Timer0 = 4, UART0 = 6, UART1 = 7, SPI0 = 10). A
channel enabled in VICIntEnable and not selected as FIQ is an IRQ. Reading VICVectAddr gives
the address of the highest-priority vectored slot (slot 0 first) whose channel is requesting,
or VICDefVectAddr, and from then until software writes VICVectAddr (end of interrupt) only
higher-priority slots may interrupt: the priority logic of the PL190. FIQ is not modelled: a
firmware that selects an FIQ source gets a clear fault. The emulator mirrors VICVectAddr (no
callback): it is set at each IRQ entry, for the vector's ``LDR PC, [PC, #-0xFF0]``; a firmware
that reads VICVectAddr elsewhere sees the last IRQ's vector.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

CH_TIMER0 = 4
CH_UART0 = 6
CH_UART1 = 7
CH_SPI0 = 10
EOI_FLAG = 0xFFC
"""Offset of the word in which the emulator's C fast path counts ends of interrupt (writes
of VICVectAddr) not yet applied to the priority stack (no register: a firmware access there
is not modelled)."""
_EOI_W = EOI_FLAG >> 2


class Vic:
    NAME = "VIC"

    def __init__(self, on_fault: Callable[[str], None]) -> None:
        self._on_fault = on_fault
        self.sources: dict[int, Callable[[], bool]] = {}
        self.select = 0
        self.enable = 0
        self.soft = 0
        self.protection = 0
        self.def_vect = 0
        self.vect_addr = [0] * 16
        self.vect_cntl = [0] * 16
        self._active: list[int] = []  # priority levels in service (16 = the default vector)
        self._slot = 16  # the slot irq_pending() found, for take()
        self._enabled: tuple[tuple[int, int, int], list[tuple[int, Callable[[], bool]]]] = \
            ((-1, 0, 0), [])
        self._eoi: Any = None  # the C fast page's words, when bound

    def bind(self, words: Any) -> None:
        """Ends of interrupt are counted by the C fast path in ``words`` (word EOI_FLAG / 4)
        and applied to the priority stack before the stack is next used."""
        self._eoi = words

    def _apply_eois(self) -> None:
        words = self._eoi
        if words is not None and words[_EOI_W]:
            for _ in range(words[_EOI_W]):
                if self._active:
                    self._active.pop()
            words[_EOI_W] = 0

    def raw(self) -> int:
        bits = self.soft
        for ch, src in self.sources.items():
            if src():
                bits |= 1 << ch
        return bits

    def irq_status(self) -> int:
        return self.raw() & self.enable & ~self.select

    def _ceiling(self) -> int:
        self._apply_eois()
        return self._active[-1] if self._active else 17

    def irq_pending(self) -> bool:
        """An IRQ the priority logic lets through to the core now (asked once or twice a
        tick: only the enabled channels' sources are evaluated)."""
        enable = self.enable
        sources = self.sources
        key = (enable, id(sources), len(sources))
        cached, enabled = self._enabled
        if cached != key:  # the enabled channels' sources, listed once
            enabled = [(1 << ch, src) for ch, src in sources.items() if enable >> ch & 1]
            self._enabled = (key, enabled)
        raw = self.soft & enable
        for bit, src in enabled:
            if src():
                raw |= bit
        if not raw:
            return False
        if raw & self.select:
            self._on_fault("an FIQ source is enabled: FIQ is not modelled")
        status = raw & ~self.select
        if not status:
            return False
        self._slot = slot = self._best(status)
        return slot < self._ceiling()

    def take(self) -> int:
        """The core takes the IRQ irq_pending() just found: what a read of VICVectAddr gives
        then (the slot goes in service), without evaluating the sources again."""
        slot = self._slot
        self._apply_eois()
        self._active.append(slot)
        return self.vect_addr[slot] if slot < 16 else self.def_vect

    def _best(self, status: int) -> int:
        for slot in range(16):
            cntl = self.vect_cntl[slot]
            if cntl & 0x20 and status >> (cntl & 0x1F) & 1:
                return slot
        return 16  # non-vectored: the default vector

    def read(self, off: int) -> int:
        if off == 0x000:
            return self.irq_status()
        if off == 0x004:
            return self.raw() & self.enable & self.select
        if off == 0x008:
            return self.raw()
        if off == 0x00C:
            return self.select
        if off == 0x010:
            return self.enable
        if off == 0x018:
            return self.soft
        if off == 0x020:
            return self.protection
        if off == 0x030:
            self._apply_eois()
            status = self.irq_status()
            slot = self._best(status) if status else 16
            if slot < self._ceiling():
                self._active.append(slot)
            return self.vect_addr[slot] if slot < 16 else self.def_vect
        if off == 0x034:
            return self.def_vect
        if 0x100 <= off < 0x140:
            return self.vect_addr[(off - 0x100) // 4]
        if 0x200 <= off < 0x240:
            return self.vect_cntl[(off - 0x200) // 4]
        return -1

    def write(self, off: int, value: int) -> bool:
        value &= 0xFFFF_FFFF
        if off == 0x00C:
            self.select = value
        elif off == 0x010:
            self.enable |= value
        elif off == 0x014:
            self.enable &= ~value
        elif off == 0x018:
            self.soft |= value
        elif off == 0x01C:
            self.soft &= ~value
        elif off == 0x020:
            self.protection = value & 1
        elif off == 0x030:
            self._apply_eois()
            if self._active:
                self._active.pop()
        elif off == 0x034:
            self.def_vect = value
        elif 0x100 <= off < 0x140:
            self.vect_addr[(off - 0x100) // 4] = value
        elif 0x200 <= off < 0x240:
            self.vect_cntl[(off - 0x200) // 4] = value & 0x3F
        else:
            return False
        return True
