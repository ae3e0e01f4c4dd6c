"""Paths and environment for tests that start ground-station processes."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
GS = str(VENV_BIN / "groundstation")


def subprocess_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def ctrl_c_reaches_the_child() -> None:
    """``preexec_fn`` for a child that a test interrupts with SIGINT: the default disposition,
    unblocked. A disposition of SIG_IGN, or a blocked mask, inherited from whatever started
    pytest (or a thread of it) would survive exec, and Python keeps an ignored SIGINT."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
