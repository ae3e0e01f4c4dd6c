"""``python -m protocol.cbuild``: build protocol._cframe, the C frame path, from the firmware's
C protocol library with the ziglang package's clang (no system compiler needed).

The module is optional: without it protocol.framing runs its pure-Python path. ``make test``
and ``make bench`` build it; a build that fails prints why and leaves the pure-Python path.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

from protocol import ccompile
from protocol.ccompile import BuildError

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "_cframe.c"
C_LIB = HERE.parent / "firmware" / "protocol"
TARGET = HERE / f"_cframe{sysconfig.get_config_var('EXT_SUFFIX')}"

FLAGS = ["-fno-strict-aliasing",
         "-DGP_CRC_TABLE256"]  # the 512-byte CRC table: flash is no concern on a host


def _inputs() -> list[Path]:
    return [SOURCE, *C_LIB.glob("*.[ch]"), *C_LIB.glob("generated/*.[ch]")]


def stale() -> bool:
    """True if the module is missing or older than any of its C sources."""
    return ccompile.stale(TARGET, _inputs())


def build(force: bool = False) -> Path:
    """Compile the module next to this file (an in-place build for the editable install)."""
    if not force and not stale():
        return TARGET
    if not C_LIB.is_dir():
        raise BuildError(f"{C_LIB} is missing: the C protocol library is the module's source")
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").exists():
        raise BuildError(f"Python.h not found in {include}")
    return ccompile.compile_shared(TARGET, [*FLAGS, f"-I{include}", f"-I{C_LIB}",
                                            f"-I{C_LIB / 'generated'}", str(SOURCE)])


def main(argv: list[str] | None = None) -> int:
    return ccompile.main("protocol.cbuild", __doc__, "the C frame path", build, argv)


if __name__ == "__main__":
    sys.exit(main())
