"""Expensive session fixtures made once per test run, however many xdist workers ask.

pytest-xdist runs a session fixture once per worker. For a fixture that builds files, the
first worker builds them into a directory all workers share (the run's base temporary
directory, the parent of each worker's own) under a file lock; the others wait for the lock
and reuse what it built (the pattern of xdist's how-to, with ``fcntl`` in place of the
filelock package). Without xdist the files go to this session's temporary directory.
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

_DONE = "done.json"


def built_once(tmp_path_factory: pytest.TempPathFactory, name: str,
               build: Callable[[Path], dict[str, Any]]) -> dict[str, Any]:
    """``build(directory)`` once per run; every caller gets its JSON-able result.

    ``build`` writes only inside the directory it is given, and returns what the fixture's
    users need (e.g. names -> file paths as strings)."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        return build(tmp_path_factory.mktemp(name))
    shared = tmp_path_factory.getbasetemp().parent / name
    shared.mkdir(parents=True, exist_ok=True)
    with open(shared.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = shared / _DONE
        if done.exists():
            result: dict[str, Any] = json.loads(done.read_text(encoding="utf-8"))
            return result
        result = build(shared)
        done.write_text(json.dumps(result), encoding="utf-8")
        return result
