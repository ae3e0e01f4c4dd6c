"""The LPC2294 image tools (firmware/tools/image.py) on real ARM ELFs built by zig's cc, and
the `make firmware` image once board/lpc2294 provides its link script."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from firmware_build import FIRMWARE, make

_spec = importlib.util.spec_from_file_location("fw_image", FIRMWARE / "tools" / "image.py")
assert _spec is not None and _spec.loader is not None
image = importlib.util.module_from_spec(_spec)
sys.modules["fw_image"] = image
_spec.loader.exec_module(image)

# A minimal image of this test's own: vectors at 0, .data loaded from flash, two stacks.
LINK = """
MEMORY { FLASH (rx) : ORIGIN = 0, LENGTH = 256K
         SRAM (rwx) : ORIGIN = 0x40000000, LENGTH = 16K }
ENTRY(_start)
__irq_stack_size = 256;
__svc_stack_size = 1024;
SECTIONS {
  .text : { KEEP(*(.vectors)) *(.text .text.*) *(.rodata .rodata.*) } > FLASH
  .data : { *(.data .data.*) } > SRAM AT> FLASH
  .bss (NOLOAD) : { *(.bss .bss.* COMMON) } > SRAM
  /DISCARD/ : { *(.ARM.exidx*) }
}
"""
SOURCE = """
#include <stdint.h>
__attribute__((section(".vectors"), used)) const uint32_t vectors[8] = {
    0xE59FF018u, 0xE59FF018u, 0xE59FF018u, 0xE59FF018u, 0xE59FF018u, 0u, 0xE59FF018u, 1u};
volatile uint32_t counter = 7u;   /* .data: 4 bytes in flash and in RAM */
volatile uint8_t buffer[1000];    /* .bss */
volatile uint32_t divisor = 3u;
void _start(void);
void _start(void)
{
    for (;;) {
        counter = counter / divisor + buffer[counter & 7u]; /* __aeabi_uidiv: no divide insn */
#ifdef USE_FLOAT
        counter = (uint32_t)((float)counter * 1.5f);
#endif
    }
}
"""


def _build(tmp_path: Path, *defines: str) -> Path:
    (tmp_path / "link.ld").write_text(LINK)
    (tmp_path / "main.c").write_text(SOURCE)
    elf = tmp_path / "test.elf"
    subprocess.run([sys.executable, "-m", "ziglang", "cc", "-target", "arm-freestanding-eabi",
                    "-mcpu=arm7tdmi", "-mfloat-abi=soft", "-ffreestanding", "-std=c99", "-Os",
                    "-g", *defines, "-T", str(tmp_path / "link.ld"), "-o", str(elf),
                    str(tmp_path / "main.c")], check=True, capture_output=True)
    return elf


def test_size_report_counts_flash_ram_and_stacks(tmp_path: Path) -> None:
    sizes = image.measure(_build(tmp_path))
    text, ok = image.report(sizes)
    assert ok, text
    assert sizes.stack_symbols == {"__irq_stack_size": 256, "__svc_stack_size": 1024}
    assert 1000 + 8 <= sizes.ram_sections < 1100  # buffer, counter, divisor
    assert sizes.ram == sizes.ram_sections + 1280
    assert sizes.flash > 32  # vectors, code, the division helper and .data's initial values
    assert "float helpers linked: none" in text


def test_size_report_fails_on_float_helpers_and_on_overflow(tmp_path: Path) -> None:
    sizes = image.measure(_build(tmp_path, "-DUSE_FLOAT"))
    assert sizes.float_helpers, "a float multiply links a soft-float helper"
    text, ok = image.report(sizes)
    assert not ok and "FLOAT HELPERS LINKED" in text
    fat = image.Sizes(300_000, 20_000, 0, [], {}, [])
    text, ok = image.report(fat)
    assert not ok and text.count("DOES NOT FIT") == 2


def test_size_cli_exits_1_with_a_message_on_a_bad_file(tmp_path: Path) -> None:
    bad = tmp_path / "not.elf"
    bad.write_bytes(b"not an elf")
    proc = subprocess.run([sys.executable, str(FIRMWARE / "tools" / "image.py"), "size",
                           str(bad)], capture_output=True, text=True, check=False)
    assert proc.returncode == 1 and "image.py:" in proc.stderr
    proc = subprocess.run([sys.executable, str(FIRMWARE / "tools" / "image.py"), "sizes"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and "usage" in proc.stderr


def _parse_hex(text: str) -> dict[int, int]:
    memory: dict[int, int] = {}
    upper = 0
    lines = text.splitlines()
    assert lines[-1] == ":00000001FF"
    for line in lines[:-1]:
        raw = bytes.fromhex(line[1:])
        assert sum(raw) & 0xFF == 0, f"bad checksum: {line}"
        n, addr, kind, data = raw[0], int.from_bytes(raw[1:3], "big"), raw[3], raw[4:-1]
        assert len(data) == n
        if kind == 0x04:
            upper = int.from_bytes(data, "big") << 16
        else:
            assert kind == 0x00 and addr + n <= 0x10000, "a record crosses 64 KiB"
            memory.update((upper + addr + i, b) for i, b in enumerate(data))
    return memory


def test_intel_hex_holds_the_load_image_with_the_vector_checksum(tmp_path: Path) -> None:
    elf = _build(tmp_path)
    chunks = image.load_image(elf)
    memory = _parse_hex(image.intel_hex(image._patch_vector_checksum(chunks)))
    flat = {a + i: b for a, data in chunks for i, b in enumerate(data)}
    assert set(memory) == set(flat)
    assert {a: b for a, b in memory.items() if not 0x14 <= a < 0x18} == \
        {a: b for a, b in flat.items() if not 0x14 <= a < 0x18}
    words = [int.from_bytes(bytes(memory[a + i] for i in range(4)), "little")
             for a in range(0, 32, 4)]
    assert sum(words) & 0xFFFF_FFFF == 0  # what the LPC2000 boot loader checks
    if shutil.which("objcopy"):  # binutils reads it back as the same bytes
        out = tmp_path / "back.bin"
        (tmp_path / "t.hex").write_text(image.intel_hex(image._patch_vector_checksum(chunks)))
        subprocess.run(["objcopy", "-I", "ihex", "-O", "binary", str(tmp_path / "t.hex"),
                        str(out)], check=True)
        assert out.read_bytes() == bytes(memory[a] for a in sorted(memory))


def test_intel_hex_records_split_at_64_kib() -> None:
    data = bytes(range(256)) * 2
    memory = _parse_hex(image.intel_hex([(0xFFF8, data)]))
    assert memory == {0xFFF8 + i: b for i, b in enumerate(data)}


def test_make_firmware_builds_the_lpc2294_image() -> None:
    if not (FIRMWARE / "board" / "lpc2294" / "link.ld").exists():
        pytest.skip("board/lpc2294/link.ld does not exist yet: the ARM build is skipped")
    proc = make("lpc2294")
    assert "flash" in proc.stdout and "RAM" in proc.stdout, proc.stdout
    elf = FIRMWARE / "build" / "lpc2294" / "gyrobot.elf"
    _, ok = image.report(image.measure(elf))
    assert ok
    memory = _parse_hex((FIRMWARE / "build" / "lpc2294" / "gyrobot.hex").read_text())
    flat = {a + i: b for a, data in image.load_image(elf) for i, b in enumerate(data)}
    assert set(memory) == set(flat)
