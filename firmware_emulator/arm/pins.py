"""Pin connect block (0xE002C000) and GPIO port 0 (0xE0028000).

PINSEL0/1 select each P0 pin's function, two bits per pin (UM10114 "Pin connect block"). The
peripherals ask :meth:`PinSel.function` whether their pins are connected: a UART whose TxD is
still a GPIO sends nothing, as on the board. GPIO inputs come from the models (the ADS1256's
/DRDY); output edges go to them (the motor controller's brake input)."""

from __future__ import annotations

from collections.abc import Callable

# (pin, PINSEL function value) each peripheral needs, UM10114 tables.
PIN_FUNCTIONS: dict[str, tuple[tuple[int, int], ...]] = {
    "UART0": ((0, 1), (1, 1)),
    "UART1": ((8, 1), (9, 1)),
    "SPI0": ((4, 1), (5, 1), (6, 1)),
}


class PinSel:
    NAME = "PINSEL"

    def __init__(self) -> None:
        self.sel = [0, 0, 0]  # PINSEL0, PINSEL1, PINSEL2
        self._connected: dict[str, bool] = {}

    def pin_function(self, pin: int) -> int:
        reg = self.sel[pin // 16]
        return (reg >> (2 * (pin % 16))) & 3

    def connected(self, peripheral: str) -> bool:
        got = self._connected.get(peripheral)
        if got is None:
            got = all(self.pin_function(p) == f for p, f in PIN_FUNCTIONS[peripheral])
            self._connected[peripheral] = got
        return got

    def read(self, off: int) -> int:
        if off == 0x00:
            return self.sel[0]
        if off == 0x04:
            return self.sel[1]
        if off == 0x14:
            return self.sel[2]
        return -1

    def write(self, off: int, value: int) -> bool:
        idx = {0x00: 0, 0x04: 1, 0x14: 2}.get(off)
        if idx is None:
            return False
        self.sel[idx] = value & 0xFFFF_FFFF
        self._connected.clear()
        return True


class Gpio:
    """Port 0: IOPIN (0x00), IOSET (0x04), IODIR (0x08), IOCLR (0x0C).

    ``inputs`` maps a pin to a function giving its level now; ``on_edge`` maps an output pin
    to a function called with the new level when the firmware changes it.
    """

    NAME = "GPIO"

    def __init__(self, pinsel: PinSel) -> None:
        self._pinsel = pinsel
        self.out = 0
        self.dir = 0
        self.inputs: dict[int, Callable[[], int]] = {}
        self.on_edge: dict[int, Callable[[int], None]] = {}
        self.pullups = 0xFFFF_FFFF  # undriven inputs read high
        self.mirror: Callable[[int], None] | None = None
        """Set when IOPIN is a mirrored register: the model pushes the pin levels at each
        instruction slice and after anything that changes them."""

    def refresh(self) -> None:
        if self.mirror is not None:
            self.mirror(self._pin_level())

    def _pin_level(self) -> int:
        d = self.dir  # asked at every instruction slice
        value = (self.out & d) | (self.pullups & ~d)
        for pin, level in self.inputs.items():
            if not (d >> pin) & 1:
                value = (value | (1 << pin)) if level() else (value & ~(1 << pin))
        return value & 0xFFFF_FFFF

    def _set_out(self, new: int) -> None:
        old = self.out
        self.out = new & 0xFFFF_FFFF
        changed = (old ^ self.out) & self.dir
        if changed:
            for pin, cb in self.on_edge.items():
                if (changed >> pin) & 1 and self._pinsel.pin_function(pin) == 0:
                    cb((self.out >> pin) & 1)

    def read(self, off: int) -> int:
        if off == 0x00:
            return self._pin_level()
        if off == 0x04:
            return self.out
        if off == 0x08:
            return self.dir
        return -1

    def write(self, off: int, value: int) -> bool:
        ok = self._write(off, value)
        self.refresh()
        return ok

    def _write(self, off: int, value: int) -> bool:
        if off == 0x00:
            self._set_out(value)
        elif off == 0x04:
            self._set_out(self.out | value)
        elif off == 0x08:
            self.dir = value & 0xFFFF_FFFF
        elif off == 0x0C:
            self._set_out(self.out & ~value)
        else:
            return False
        return True
