"""``python -m firmware_emulator.arm.cbuild``: build the emulator's C fast path
(``_fastmmio.c``: the polled status registers answered without Python, see :mod:`.bus`) with
the ziglang package's clang, as protocol.cbuild builds protocol._cframe.

The library is optional: without it the bus keeps those pages in RAM with memory hooks (the
pure-Python path, the same behaviour, slower). :func:`load` builds it when it is missing or
older than its source and returns None when that fails; ``ARM_FASTMMIO=0`` in the
environment forces the pure-Python path (tests compare the two).
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

from protocol import ccompile
from protocol.ccompile import BuildError

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "_fastmmio.c"
TARGET = HERE / "_fastmmio.so"
FLAGS = ["-pedantic"]


def stale() -> bool:
    return ccompile.stale(TARGET, [SOURCE])


def build(force: bool = False) -> Path:
    if not force and not stale():
        return TARGET
    return ccompile.compile_shared(TARGET, [*FLAGS, str(SOURCE)])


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
    return ccompile.main("firmware_emulator.arm.cbuild", __doc__, "the C fast path", build,
                         argv)


if __name__ == "__main__":
    sys.exit(main())
