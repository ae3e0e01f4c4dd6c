"""Optional C speed-ups built in place with the ziglang package's clang (no system compiler).

Two modules use it: :mod:`protocol.cbuild` (protocol._cframe, the frame path) and
:mod:`firmware_emulator.arm.cbuild` (the emulated chip's MMIO fast path). Each is optional: a
build that fails says why and the caller keeps its pure-Python path.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from protocol.errors import ProtocolError

# C99 with the firmware's warnings as errors (-pedantic is the caller's: Python.h fails it).
FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wundef", "-Wvla",
         "-O2", "-fPIC", "-shared")
TIMEOUT_S = 300.0


class BuildError(ProtocolError):
    """A library could not be built (the message says why)."""


def stale(target: Path, inputs: Iterable[Path]) -> bool:
    """True if ``target`` is missing or older than any of ``inputs``."""
    if not target.exists():
        return True
    built = target.stat().st_mtime
    return any(p.stat().st_mtime > built for p in inputs)


def compile_shared(target: Path, args: Sequence[str]) -> Path:
    """``zig cc FLAGS args -o target``, replacing ``target`` atomically."""
    # per process: parallel test workers may build at once; a running one never sees half a file
    tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")
    cmd = [sys.executable, "-m", "ziglang", "cc", *FLAGS, *args, "-o", str(tmp)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False,
                              timeout=TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as exc:
        tmp.unlink(missing_ok=True)
        raise BuildError(f"{' '.join(cmd)}: {exc}") from exc
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildError(f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    tmp.replace(target)
    return target


def main(prog: str, description: str | None, what: str, build: Callable[[bool], Path],
         argv: list[str] | None = None) -> int:
    """The ``python -m ...cbuild`` command of one library: exit 0 when it is up to date."""
    p = argparse.ArgumentParser(prog=f"python -m {prog}", description=description)
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    args = p.parse_args(argv)
    try:
        path = build(args.force)
    except BuildError as exc:
        print(f"{prog}: {what} was not built, the pure-Python path stays:\n{exc}",
              file=sys.stderr)
        return 1
    print(f"{prog}: {path.name} up to date")
    return 0
