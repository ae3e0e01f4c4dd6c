"""Peripheral registers mapped into unicorn, one Python callback per access (counted).

The ``--trace-mmio`` log has one line per access: device time since reset in microseconds
(the time of the instruction slice the access happened in: the emulator does not count
instructions inside a slice), R or W, the peripheral, the register offset, the value.

Every peripheral object answers ``read(offset) -> int`` (-1: no such register) and
``write(offset, value) -> bool`` (False: no such register). The bus counts the callbacks,
writes the ``--trace-mmio`` log, records what each read returned so that a faulting slice can
be replayed exactly for its instruction trace (:mod:`.cpu`), and turns an access to a register
the model does not have into a fault instead of an invented value.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import IO, Any, Protocol

from unicorn import Uc

from .memmap import PERIPH_PAGE


class Peripheral(Protocol):
    NAME: str

    def read(self, off: int) -> int: ...
    def write(self, off: int, value: int) -> bool: ...


class Bus:
    def __init__(self, uc: Uc, time_s: Callable[[], float],
                 on_fault: Callable[[str, str], None]) -> None:
        self._uc = uc
        self._time_s = time_s
        self._on_fault = on_fault
        self.trace: IO[str] | None = None
        self.counts: dict[str, int] = {}
        self.reads_log: list[int] = []
        self.replaying = False
        self._replay_pos = 0
        self.slice_accesses = 0
        self.fault_access: int | None = None  # slice access index of an MMIO fault
        self._replay_stop: int | None = None
        self.error: BaseException | None = None
        self._keep: list[Any] = []  # callbacks must outlive the mapping

    def map(self, base: int, dev: Peripheral, size: int = PERIPH_PAGE) -> None:
        name = dev.NAME
        self.counts.setdefault(name, 0)
        counts = self.counts
        log = self.reads_log

        def rd(uc: Uc, off: int, sz: int, _ud: object) -> int:
            self.slice_accesses += 1
            if self.replaying:
                self._replay_check(uc)
                v = log[self._replay_pos] if self._replay_pos < len(log) else 0
                self._replay_pos += 1
                return v
            counts[name] += 1
            try:
                v = dev.read(off)
            except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                self._fail(exc)
                return 0
            if v < 0:
                self._on_fault("model", f"read of {name} register 0x{off:03x} "
                                        f"(0x{base + off:08x}): not modelled")
                v = 0
            if sz < 4:
                v &= (1 << (8 * sz)) - 1
            log.append(v)
            if self.trace is not None:
                self.trace.write(f"{self._time_s() * 1e6:14.3f} us  R  {name:8s} +0x{off:03x}"
                                 f"  0x{v:08x}\n")
            return v

        def wr(uc: Uc, off: int, sz: int, value: int, _ud: object) -> None:
            self.slice_accesses += 1
            if self.replaying:
                self._replay_check(uc)
                return
            counts[name] += 1
            if self.trace is not None:
                self.trace.write(f"{self._time_s() * 1e6:14.3f} us  W  {name:8s} +0x{off:03x}"
                                 f"  0x{value & 0xFFFFFFFF:08x}\n")
            try:
                ok = dev.write(off, value & 0xFFFF_FFFF)
            except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                self._fail(exc)
                return
            if not ok:
                self._on_fault("model", f"write of 0x{value & 0xFFFFFFFF:x} to {name} register "
                                        f"0x{off:03x} (0x{base + off:08x}): not modelled")

        self._keep += [rd, wr]
        self._uc.mmio_map(base, size, rd, None, wr, None)

    def _fail(self, exc: BaseException) -> None:
        if self.error is None:
            self.error = exc
        self._uc.emu_stop()

    # ---- replay -------------------------------------------------------------------------

    def start_slice(self) -> None:
        self.reads_log.clear()
        self.slice_accesses = 0
        self.fault_access = None

    def note_fault_access(self) -> None:
        """An MMIO access of this slice raised a fault: the replay stops there too."""
        if self.fault_access is None and not self.replaying:
            self.fault_access = self.slice_accesses

    def _replay_check(self, uc: Uc) -> None:
        if self._replay_stop is not None and self.slice_accesses >= self._replay_stop:
            uc.emu_stop()

    def start_replay(self) -> None:
        self.replaying = True
        self._replay_pos = 0
        self.slice_accesses = 0
        self._replay_stop = self.fault_access

    def stop_replay(self) -> None:
        self.replaying = False

    @property
    def total(self) -> int:
        return sum(self.counts.values())
