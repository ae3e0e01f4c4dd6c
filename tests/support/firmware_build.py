"""The firmware's builds for tests: ``make -C firmware`` with this interpreter's ziglang."""

from __future__ import annotations

import fcntl
import subprocess
import sys
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
HOST = FIRMWARE / "build" / "host"


def make(*targets: str) -> subprocess.CompletedProcess[str]:
    """``make -C firmware TARGETS``; fails the test with the compiler's output on an error.
    Holds the lock that the native firmware's on-demand build takes (firmware_emulator)."""
    HOST.mkdir(parents=True, exist_ok=True)
    with open(HOST / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        proc = subprocess.run(["make", "-C", str(FIRMWARE), f"PY={sys.executable}", *targets],
                              capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        pytest.fail(f"make {' '.join(targets)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc
