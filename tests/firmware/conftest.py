"""The firmware's host build, made once per test session by the real toolchain (ziglang's cc)."""

from __future__ import annotations

from pathlib import Path

import pytest
from firmware_build import HOST, make


@pytest.fixture(scope="session")
def host_build() -> Path:
    make("host")
    return HOST
