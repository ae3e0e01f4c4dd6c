"""``python -m firmware_emulator.arm.cbuild``: build the emulator's C fast path
(``_fastmmio.c``: the polled status registers answered without Python, see :mod:`.bus`) with
the ziglang package's clang, as protocol.cbuild builds protocol._cframe.

The library is optional: without it the bus keeps those pages in RAM with memory hooks (the
pure-Python path, the same behaviour, slower). :func:`load` builds it when it is missing or
older than its source and returns None when that fails; ``ARM_FASTMMIO=0`` in the
environment forces the pure-Python path (tests compare the two).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "_fastmmio.c"
TARGET = HERE / "_fastmmio.so"
# C99 with the firmware's warnings as errors
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wundef", "-Wvla",
         "-pedantic", "-O2", "-fPIC", "-shared"]


class BuildError(Exception):
    """The library could not be built (the message says why)."""


def stale() -> bool:
    return not TARGET.exists() or SOURCE.stat().st_mtime > TARGET.stat().st_mtime


def build(force: bool = False) -> Path:
    if not force and not stale():
        return TARGET
    tmp = TARGET.with_name(f"{TARGET.name}.{os.getpid()}.tmp")  # parallel test workers
    cmd = [sys.executable, "-m", "ziglang", "cc", *FLAGS, "-o", str(tmp), str(SOURCE)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise BuildError(f"{' '.join(cmd)}: {exc}") from exc
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildError(f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    tmp.replace(TARGET)  # atomic: a running process never sees half a library
    return TARGET


_loaded: list[ctypes.CDLL | None] = []


def load() -> ctypes.CDLL | None:
    """The library (built first if needed), or None: the pure-Python path then."""
    if os.environ.get("ARM_FASTMMIO", "1") == "0":
        return None
    if not _loaded:
        try:
            _loaded.append(ctypes.CDLL(str(build())))
        except (BuildError, OSError):
            _loaded.append(None)
    return _loaded[0]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m firmware_emulator.arm.cbuild",
                                description=__doc__)
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    args = p.parse_args(argv)
    try:
        path = build(args.force)
    except BuildError as exc:
        print(f"firmware_emulator.arm.cbuild: the C fast path was not built, the pure-Python "
              f"path stays:\n{exc}", file=sys.stderr)
        return 1
    print(f"firmware_emulator.arm.cbuild: {path.name} up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
