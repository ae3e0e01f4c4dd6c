"""Build the board's test images with ziglang's clang (used by tests/arm; keep in step with
firmware/Makefile's flags): ``python firmware/board/lpc2294/test/build.py OUTDIR``.

- ``stub.elf``: the real board code (start-up, drivers, main loop) around the small test core
  in fw_stub.c;
- ``fault_*.elf``: one purpose-built image per fault the emulator must report.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BOARD = HERE.parent
FIRMWARE = BOARD.parent.parent
CFLAGS = ["-target", "arm-freestanding-eabi", "-mcpu=arm7tdmi", "-ffreestanding", "-std=c99",
          "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wstrict-prototypes",
          "-Wmissing-prototypes", "-Wundef", "-Wvla", "-O2", "-g", "-fno-unwind-tables",
          "-fno-asynchronous-unwind-tables", "-T", str(BOARD / "link.ld")]
BOARD_SOURCES = [*sorted(BOARD.glob("*.c")), BOARD / "startup.S"]
FAULTS = ("unmapped", "undefined", "dabort", "pabort", "stack", "hang", "irq")


def cc(args: list[str]) -> None:
    subprocess.run([sys.executable, "-m", "ziglang", "cc", *CFLAGS, *args], check=True)


def build_stub(out: Path, name: str = "stub", defines: tuple[str, ...] = ()) -> Path:
    elf = out / f"{name}.elf"
    cc([*(f"-D{d}" for d in defines), f"-I{FIRMWARE / 'include'}", f"-I{BOARD}",
        f"-I{HERE / 'stub'}", *map(str, BOARD_SOURCES), str(HERE / "fw_stub.c"),
        "-o", str(elf)])
    return elf


def build_fault(out: Path, kind: str) -> Path:
    elf = out / f"fault_{kind}.elf"
    cc([f"-DFAULT_{kind.upper()}", f"-I{BOARD}", str(BOARD / "startup.S"),
        str(HERE / "faults.c"), "-o", str(elf)])
    return elf


def build_all(out: Path) -> dict[str, Path]:
    out.mkdir(parents=True, exist_ok=True)
    images = {"stub": build_stub(out),
              "stub_57600": build_stub(out, "stub_57600", ("HOST_BAUD=57600u",))}
    for kind in FAULTS:
        images[kind] = build_fault(out, kind)
    return images


if __name__ == "__main__":
    for name, path in build_all(Path(sys.argv[1] if len(sys.argv) > 1 else "build")).items():
        print(name, path)
