"""The LPC2294 image: its size report and its Intel HEX file, read from the ELF (pyelftools).

    python firmware/tools/image.py size build/lpc2294/gyrobot.elf
    python firmware/tools/image.py ihex build/lpc2294/gyrobot.elf build/lpc2294/gyrobot.hex

``size`` prints what the image takes of the chip and exits 1 when it does not fit: flash is the
load image (every loadable segment's file bytes at its physical address: .text, .rodata, the
initial values of .data), RAM is every allocated section in SRAM (.data, .bss, .noinit, the
stack guard) plus the stacks, which the link script sizes with ``__<mode>_stack_size``
symbols. It also fails when a floating-point helper of the run-time library is linked in: the
ARM7TDMI-S has no FPU, and the firmware keeps floats off its control path.

``ihex`` writes Intel HEX (records 04, 00 and 01) of the load image. LPC2000 boot loaders run
user code only if the eight exception vectors sum to zero; the word at 0x14 (the reserved
vector) is set so that they do, as lpc21isp and Flash Magic do while programming, so the file
is right for tools that do not.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from elftools.common.exceptions import ELFError
from elftools.elf.constants import SH_FLAGS
from elftools.elf.elffile import ELFFile

FLASH_BASE, FLASH_SIZE = 0x0000_0000, 256 * 1024
SRAM_BASE, SRAM_SIZE = 0x4000_0000, 16 * 1024
#: run-time helpers of float and double arithmetic (ARM EABI and libgcc/compiler_rt names)
FLOAT_HELPERS = ("__aeabi_f", "__aeabi_d", "__aeabi_i2f", "__aeabi_i2d", "__aeabi_ui2f",
                 "__aeabi_ui2d", "__aeabi_l2f", "__aeabi_l2d", "__aeabi_ul2f", "__aeabi_ul2d",
                 "__addsf3", "__adddf3", "__mulsf3", "__muldf3", "__divsf3", "__divdf3",
                 "__floatsisf", "__floatsidf", "__fixsfsi", "__fixdfsi")


class ImageError(Exception):
    """The ELF is not an image this tool can measure or convert."""


@dataclass(frozen=True)
class Sizes:
    flash: int
    ram_sections: int
    stacks: int
    sections: list[tuple[str, int, int, str]]  # name, address, size, region
    stack_symbols: dict[str, int]
    float_helpers: list[str]

    @property
    def ram(self) -> int:
        return self.ram_sections + self.stacks


def _in(addr: int, base: int, size: int) -> bool:
    return base <= addr < base + size


def measure(path: Path) -> Sizes:
    with path.open("rb") as f:
        elf = ELFFile(f)
        if elf["e_machine"] != "EM_ARM":
            raise ImageError(f"{path}: not an ARM ELF ({elf['e_machine']})")
        flash = 0
        for seg in elf.iter_segments():
            if seg["p_type"] == "PT_LOAD" and seg["p_filesz"]:
                if not _in(seg["p_paddr"], FLASH_BASE, FLASH_SIZE):
                    raise ImageError(f"{path}: a loadable segment at 0x{seg['p_paddr']:08X} "
                                     "is not in flash (.data needs AT> FLASH)")
                flash += seg["p_filesz"]
        sections = []
        ram = 0
        for sec in elf.iter_sections():
            if not sec["sh_flags"] & SH_FLAGS.SHF_ALLOC or not sec["sh_size"]:
                continue
            addr, size = sec["sh_addr"], sec["sh_size"]
            region = ("SRAM" if _in(addr, SRAM_BASE, SRAM_SIZE) else
                      "flash" if _in(addr, FLASH_BASE, FLASH_SIZE) else "?")
            sections.append((sec.name, addr, size, region))
            if region == "SRAM":
                ram += size
        stacks: dict[str, int] = {}
        helpers: list[str] = []
        symtab = elf.get_section_by_name(".symtab")
        if symtab is None:
            raise ImageError(f"{path}: no symbol table (build with -g, do not strip)")
        for sym in symtab.iter_symbols():
            name = sym.name
            if name.startswith("__") and name.endswith("_stack_size"):
                stacks[name] = sym["st_value"]
            elif sym["st_info"]["type"] == "STT_FUNC" and name.startswith(FLOAT_HELPERS):
                helpers.append(name)
    return Sizes(flash, ram, sum(stacks.values()), sections, stacks, sorted(set(helpers)))


def report(sizes: Sizes) -> tuple[str, bool]:
    """The printed report, and whether the image fits."""
    lines = ["LPC2294 image (ARM7TDMI-S):",
             f"  {'section':<20} {'address':>10} {'bytes':>7}  region"]
    for name, addr, size, region in sizes.sections:
        lines.append(f"  {name[:20]:<20} 0x{addr:08X} {size:>7}  {region}")
    stack_text = ", ".join(f"{k[2:-11]} {v}" for k, v in sorted(sizes.stack_symbols.items()))
    ok = True

    def line(what: str, used: int, total: int) -> str:
        nonlocal ok
        fits = used <= total
        ok = ok and fits
        return (f"  {what:<6} {used:>7} of {total:>6} bytes ({100 * used / total:5.1f} %)"
                f"{'' if fits else '  DOES NOT FIT'}")

    lines.append(line("flash", sizes.flash, FLASH_SIZE) + "  (text + rodata + data load image)")
    lines.append(line("RAM", sizes.ram, SRAM_SIZE)
                 + f"  (data + bss {sizes.ram_sections} + stacks {sizes.stacks}"
                 + (f": {stack_text})" if stack_text else ": none declared)"))
    if sizes.float_helpers:
        ok = False
        lines.append("  FLOAT HELPERS LINKED (no FPU, no floats on the control path): "
                     + ", ".join(sizes.float_helpers))
    else:
        lines.append("  float helpers linked: none")
    return "\n".join(lines), ok


def load_image(path: Path) -> list[tuple[int, bytes]]:
    """(physical address, bytes) of every loadable segment with file contents."""
    with path.open("rb") as f:
        elf = ELFFile(f)
        return [(seg["p_paddr"], seg.data()[:seg["p_filesz"]]) for seg in elf.iter_segments()
                if seg["p_type"] == "PT_LOAD" and seg["p_filesz"]]


def _patch_vector_checksum(chunks: list[tuple[int, bytes]]) -> list[tuple[int, bytes]]:
    out = []
    for addr, data in chunks:
        if addr == 0 and len(data) >= 32:
            words = [int.from_bytes(data[i:i + 4], "little") for i in range(0, 32, 4)]
            words[5] = (-(sum(words) - words[5])) & 0xFFFF_FFFF
            data = data[:0x14] + words[5].to_bytes(4, "little") + data[0x18:]
        out.append((addr, data))
    return out


def _record(kind: int, addr: int, data: bytes) -> str:
    body = bytes((len(data), (addr >> 8) & 0xFF, addr & 0xFF, kind)) + data
    return f":{body.hex().upper()}{(-sum(body)) & 0xFF:02X}"


def intel_hex(chunks: list[tuple[int, bytes]], width: int = 16) -> str:
    """Data records of at most ``width`` bytes that never cross a 64 KiB boundary, each
    preceded by an extended linear address record when the upper 16 bits change."""
    lines = []
    upper = None
    for base, data in chunks:
        pos = 0
        while pos < len(data):
            addr = base + pos
            n = min(width, len(data) - pos, 0x10000 - (addr & 0xFFFF))
            if addr >> 16 != upper:
                upper = addr >> 16
                lines.append(_record(0x04, 0, upper.to_bytes(2, "big")))
            lines.append(_record(0x00, addr & 0xFFFF, data[pos:pos + n]))
            pos += n
    lines.append(":00000001FF")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="image.py", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("size", help="print the size report; exit 1 if the image does not fit")
    p.add_argument("elf", type=Path)
    p = sub.add_parser("ihex", help="write the load image as Intel HEX")
    p.add_argument("elf", type=Path)
    p.add_argument("hex", type=Path)
    args = parser.parse_args(argv)
    try:
        if args.command == "size":
            text, ok = report(measure(args.elf))
            print(text)
            return 0 if ok else 1
        args.hex.write_text(intel_hex(_patch_vector_checksum(load_image(args.elf))),
                            encoding="ascii")
        print(f"wrote {args.hex}")
        return 0
    except (OSError, ELFError, ImageError) as exc:
        print(f"image.py: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
