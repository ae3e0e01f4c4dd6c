"""``python -m protocol.cbuild``: build protocol._cframe, the C frame path, from the firmware's
C protocol library with the ziglang package's clang (no system compiler needed).

The module is optional: without it protocol.framing runs its pure-Python path. ``make test``
and ``make bench`` build it; a build that fails prints why and leaves the pure-Python path.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import sysconfig
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "_cframe.c"
C_LIB = HERE.parent / "firmware" / "protocol"
TARGET = HERE / f"_cframe{sysconfig.get_config_var('EXT_SUFFIX')}"

# C99 with the firmware's warnings as errors (less -pedantic, which Python.h does not pass).
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wundef", "-Wvla",
         "-O2", "-fPIC", "-shared", "-fno-strict-aliasing",
         "-DGP_CRC_TABLE256"]  # the 512-byte CRC table: flash is no concern on a host


class BuildError(Exception):
    """The extension could not be built (the message says why)."""


def _inputs() -> list[Path]:
    return [SOURCE, *C_LIB.glob("*.[ch]"), *C_LIB.glob("generated/*.[ch]")]


def stale() -> bool:
    """True if the module is missing or older than any of its C sources."""
    if not TARGET.exists():
        return True
    built = TARGET.stat().st_mtime
    return any(p.stat().st_mtime > built for p in _inputs())


def build(force: bool = False) -> Path:
    """Compile the module next to this file (an in-place build for the editable install)."""
    if not force and not stale():
        return TARGET
    if not C_LIB.is_dir():
        raise BuildError(f"{C_LIB} is missing: the C protocol library is the module's source")
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").exists():
        raise BuildError(f"Python.h not found in {include}")
    tmp = TARGET.with_suffix(".tmp")
    cmd = [sys.executable, "-m", "ziglang", "cc", *FLAGS, f"-I{include}", f"-I{C_LIB}",
           f"-I{C_LIB / 'generated'}", "-o", str(tmp), str(SOURCE)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildError(f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    tmp.replace(TARGET)  # atomic: a running process never sees half a library
    return TARGET


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m protocol.cbuild", description=__doc__)
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    args = p.parse_args(argv)
    try:
        path = build(args.force)
    except BuildError as exc:
        print(f"protocol.cbuild: the C frame path was not built, the pure-Python path stays:"
              f"\n{exc}", file=sys.stderr)
        return 1
    print(f"protocol.cbuild: {path.name} up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
