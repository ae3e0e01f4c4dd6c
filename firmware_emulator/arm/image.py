"""The firmware image: an ARM ELF read with pyelftools, placed at its load addresses.

Loadable segments go where the chip would hold them after flashing: at their physical (load)
address, so ``.data`` sits in flash behind the code and the start-up code copies it to RAM,
as on the board. Only flash (0x00000000, 256 KiB) may hold loaded bytes; RAM sections must be
NOLOAD or copied by the start-up code (an ELF that puts bytes in RAM directly could not be
flashed).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path

from elftools.common.exceptions import ELFError
from elftools.elf.constants import P_FLAGS
from elftools.elf.elffile import ELFFile

from .errors import ImageError
from .memmap import FLASH_BASE, FLASH_SIZE, SRAM_BASE, SRAM_SIZE

_EM_ARM = "EM_ARM"
CHECKSUM_WORD = 0x14
"""The LPC2000 boot loader's vector checksum slot: the ISP tool rewrites it while flashing."""


@dataclass
class Image:
    """A loaded firmware image."""

    path: Path
    flash: bytearray
    """The flash contents from 0 to the end of the last loaded byte."""
    entry: int
    symbols: dict[str, int] = field(default_factory=dict)
    """Global and local symbols by name (functions without the Thumb bit)."""
    functions: list[tuple[int, int, str]] = field(default_factory=list)
    """(start, size, name) of every function symbol, sorted: names for fault reports."""

    @property
    def build_id(self) -> int:
        """CRC-32 of the flash image with the checksum word read as zero: what the board's
        start-up computes and DEVICE_INFO carries as its serial number."""
        data = bytearray(self.flash)
        data[CHECKSUM_WORD:CHECKSUM_WORD + 4] = bytes(4)
        return zlib.crc32(bytes(data))

    def symbol(self, name: str) -> int | None:
        return self.symbols.get(name)

    def function_at(self, addr: int) -> str | None:
        """``name+0xoff`` of the function holding ``addr``, if a symbol covers it."""
        best: tuple[int, int, str] | None = None
        for start, size, name in self.functions:
            if start <= addr < start + max(size, 1):
                best = (start, size, name)
            elif start > addr:
                break
        if best is None:
            return None
        return f"{best[2]}+0x{addr - best[0]:x}"


def load_image(path: str | Path) -> Image:
    """Read ``path`` (an ARM ELF for the LPC2294); raises ImageError with the reason."""
    p = Path(path)
    try:
        fh = p.open("rb")
    except OSError as exc:
        raise ImageError(f"firmware image {p}: {exc.strerror}") from None
    with fh:
        try:
            elf = ELFFile(fh)
        except ELFError as exc:
            raise ImageError(f"firmware image {p}: not an ELF file ({exc})") from None
        if elf.header.e_machine != _EM_ARM or elf.elfclass != 32 or not elf.little_endian:
            raise ImageError(f"firmware image {p}: not a 32-bit little-endian ARM ELF "
                             f"(machine {elf.header.e_machine})")
        flash = bytearray()
        for seg in elf.iter_segments():
            if seg["p_type"] != "PT_LOAD" or seg["p_filesz"] == 0:
                continue
            lma, size = seg["p_paddr"], seg["p_filesz"]
            if not (lma >= FLASH_BASE and lma + size <= FLASH_BASE + FLASH_SIZE):
                where = ("RAM" if SRAM_BASE <= lma < SRAM_BASE + SRAM_SIZE
                         else f"0x{lma:08x}")
                raise ImageError(
                    f"firmware image {p}: a loadable segment of {size} bytes at {where} is "
                    f"outside the 256 KiB flash (give RAM sections a load address in flash: "
                    f"AT> FLASH in the linker script)")
            if seg["p_flags"] & P_FLAGS.PF_W and lma == seg["p_vaddr"]:
                raise ImageError(f"firmware image {p}: writable segment at 0x{lma:08x} in flash")
            end = lma + size
            if len(flash) < end:
                flash.extend(bytes(end - len(flash)))
            flash[lma:end] = seg.data()
        if not flash:
            raise ImageError(f"firmware image {p}: no loadable bytes")
        symbols: dict[str, int] = {}
        functions: list[tuple[int, int, str]] = []
        symtab = elf.get_section_by_name(".symtab")
        if symtab is not None:
            for sym in symtab.iter_symbols():
                if not sym.name or sym.name.startswith("$"):
                    continue
                value = int(sym["st_value"])
                if sym["st_info"]["type"] == "STT_FUNC":
                    value &= ~1
                    functions.append((value, int(sym["st_size"]), sym.name))
                symbols.setdefault(sym.name, value)
        functions.sort()
        return Image(p, flash, int(elf.header.e_entry), symbols, functions)
