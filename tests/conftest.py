"""Shared test configuration: make tests/support importable (helpers, strategies, fakes), let
Python cache compiled modules, and hand the slow tests out first."""

from __future__ import annotations

import compileall
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# tests/ itself must not go on sys.path: tests/protocol would shadow the protocol package.
sys.path.insert(0, str(ROOT / "tests" / "support"))

# Cache compiled modules even where the environment says not to (this machine's does; `make
# test` unexports it too): else every xdist worker, and every emulator or CLI process a test
# starts, compiles the tree again (the quick suite's start-up: 6 CPU s a worker, not 2-3).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False


def pytest_configure(config: pytest.Config) -> None:
    """Compile the tree once, here, before xdist starts its workers: on a fresh clone the
    four would otherwise each compile the same modules at once (about 14 CPU s); a tree
    already compiled costs only the checks of the files' times."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller has done it
        return
    for name in ("protocol", "groundstation", "firmware_emulator", "benchmarks", "tests/support"):
        compileall.compile_dir(ROOT / name, quiet=1, workers=1)


@pytest.hookimpl(trylast=True)  # after pytest's own reordering (by parametrised fixtures)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests first, and among them the xdist groups (chains of slow tests that share
    one worker: the reproduction, simulate's cached runs), each kind in its collected order:
    xdist hands tests out in this order as workers free up, so the long ones start at once and
    the many short ones fill the gaps at the end, instead of one long test starting last."""

    def rank(item: pytest.Item) -> tuple[bool, bool]:
        slow = item.get_closest_marker("slow") is not None
        return not slow, item.get_closest_marker("xdist_group") is None

    items.sort(key=rank)
