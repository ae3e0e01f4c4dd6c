"""Shared test configuration: make tests/support importable (helpers, strategies, fakes), and
hand the slow tests out first."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# tests/ itself must not go on sys.path: tests/protocol would shadow the protocol package.
sys.path.insert(0, str(Path(__file__).parent / "support"))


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
