"""The firmware's host build, made once per test session by the real toolchain (ziglang's cc)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
HOST = FIRMWARE / "build" / "host"


def make(*targets: str) -> subprocess.CompletedProcess[str]:
    """``make -C firmware TARGETS`` with this interpreter's ziglang; fails the test with the
    compiler's output when the build fails."""
    proc = subprocess.run(["make", "-C", str(FIRMWARE), f"PY={sys.executable}", *targets],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        pytest.fail(f"make {' '.join(targets)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="session")
def host_build() -> Path:
    make("host")
    return HOST
