"""Fixtures of the LPC2294 emulator tests: the board's test images, built once per session
with ziglang's clang (firmware/board/lpc2294/test/build.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from run_once import built_once

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / "firmware" / "board" / "lpc2294" / "test" / "build.py"


def _build_module():
    spec = importlib.util.spec_from_file_location("lpc2294_test_build", BUILD)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def arm_images(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """name -> ELF: 'stub' (the real board code around a test core), 'stub_57600' (the same
    with UART0 at the wrong baud), and one image per fault kind. Built once per run (by
    whichever xdist worker asks first)."""

    def build(out: Path) -> dict[str, str]:
        return {name: str(elf) for name, elf in _build_module().build_all(out).items()}

    return {name: Path(elf) for name, elf in built_once(tmp_path_factory, "arm_images",
                                                          build).items()}
