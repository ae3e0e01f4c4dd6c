"""What a UART receiver makes of a byte stream sent at another baud or frame format.

Both ends of a serial line set their baud and frame independently; a wrong divisor on one end
gives the other end garbage, as on the board. :func:`receive` simulates the bit stream: the
transmitter's frames back to back (start bit, data LSB first, optional parity, stop bits), and
a receiver that waits for a falling edge, then samples the middle of each of its own bit
times. Equal settings, or bauds close enough that the last bit is still sampled in the right
place (within about +-5 % for 8N1), pass the bytes through unchanged without simulating.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Frame:
    """One end's line settings: baud (may be fractional: PCLK / (16 x divisor)) and format."""

    baud: float
    data_bits: int = 8
    parity: str = "N"  # N, O, E, 1 (mark), 0 (space)
    stop_bits: int = 1

    @property
    def bits(self) -> int:
        return 1 + self.data_bits + (self.parity != "N") + self.stop_bits

    def describe(self) -> str:
        return f"{self.baud:.0f} baud {self.data_bits}{self.parity}{self.stop_bits}"


def frame_from_lcr(baud: float, lcr: int) -> Frame:
    """The Frame a 16550 LCR value selects (UM10114 UxLCR)."""
    data = 5 + (lcr & 3)
    stop = 2 if lcr & 4 else 1
    parity = "N" if not lcr & 8 else "OE10"[(lcr >> 4) & 3]
    return Frame(baud, data, parity, stop)


def compatible(tx: Frame, rx: Frame) -> bool:
    """True when rx decodes tx's bytes exactly: same format and the last sample (middle of
    the first stop bit) still falls inside that bit."""
    if (tx.data_bits, tx.parity) != (rx.data_bits, rx.parity) or tx.baud <= 0 or rx.baud <= 0:
        return False
    last = tx.bits - tx.stop_bits  # index of the first stop bit
    pos = (last + 0.5) * tx.baud / rx.baud
    return last <= pos < last + 1 and 0.5 * tx.baud / rx.baud < 1.0


def _parity_bit(byte: int, bits: int, parity: str) -> int:
    ones = bin(byte & ((1 << bits) - 1)).count("1")
    return {"O": (ones + 1) & 1, "E": ones & 1, "1": 1, "0": 0}[parity]


def _waveform(data: bytes, tx: Frame) -> list[int]:
    levels: list[int] = []
    for b in data:
        levels.append(0)
        levels.extend((b >> i) & 1 for i in range(tx.data_bits))
        if tx.parity != "N":
            levels.append(_parity_bit(b, tx.data_bits, tx.parity))
        levels.extend([1] * tx.stop_bits)
    return levels


def receive(data: bytes, tx: Frame, rx: Frame) -> bytes:
    """The bytes rx's receiver puts in its FIFO for ``data`` sent back to back by tx (framing
    and parity errors are delivered, as a 16550 does, with its error flags ignored here)."""
    if not data or compatible(tx, rx):
        return bytes(data)
    if tx.baud <= 0 or rx.baud <= 0:
        return b""
    levels = _waveform(data, tx)
    n = len(levels)
    ratio = tx.baud / rx.baud  # tx bit times per rx bit time

    def level(t: float) -> int:  # t in tx bit times
        i = int(t)
        return levels[i] if 0 <= i < n else 1

    out = bytearray()
    t = 0.0
    sample_bits = 1 + rx.data_bits + (rx.parity != "N")
    while True:
        # next falling edge at or after t: a 0 bit whose predecessor is 1
        i = max(0, int(t) if t == int(t) else int(t) + 1)
        while i < n and not (levels[i] == 0 and (i == 0 or levels[i - 1] == 1)):
            i += 1
        if i >= n:
            break
        edge = float(i)
        if level(edge + 0.5 * ratio) != 0:
            t = edge + 0.5 * ratio  # a glitch, not a start bit
            continue
        value = 0
        for k in range(rx.data_bits):
            value |= level(edge + (1 + k + 0.5) * ratio) << k
        out.append(value & 0xFF)
        t = edge + (sample_bits + 0.5) * ratio  # middle of the stop bit: hunt from there
    return bytes(out)
