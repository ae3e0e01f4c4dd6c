"""Helpers for the terminal-UI tests: waiting on conditions (never sleeping blind) and reading
what the app shows."""

from __future__ import annotations

import time
import unicodedata
from collections.abc import Callable

from textual import events
from textual.app import App
from textual.keys import KEY_NAME_REPLACEMENTS, key_to_character
from textual.pilot import Pilot


async def wait_until(pilot: Pilot, predicate: Callable[[], object], *, timeout: float = 30.0,
                     what: str = "condition") -> None:
    """Let the app run until ``predicate()`` is true; fail after ``timeout`` seconds (generous:
    the wait ends as soon as it is true, and the suite's xdist workers load the machine).

    On a timeout the message carries the end of the app's event log (when it has one), which
    is what explains most failures against a live device.
    """
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            model = getattr(pilot.app, "log_model", None)
            tail = "\n".join(f"  {e.source}: {e.text}" for e in list(model.entries)[-12:]
                             ) if model is not None else ""
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}"
                                 + (f"; event log ends:\n{tail}" if tail else ""))
        await pilot.pause(0.02)


def key_event(key: str) -> events.Key:
    """The Key event a terminal driver would send for ``key`` ("a", ".", "tab", "ctrl+r")."""
    if len(key) == 1 and not key.isalnum():
        name = unicodedata.name(key).lower().replace("-", "_").replace(" ", "_")
        return events.Key(KEY_NAME_REPLACEMENTS.get(name, name), key)
    return events.Key(key, key_to_character(key))


async def press(pilot: Pilot, *keys: str) -> None:
    """Deliver keys in order without Pilot.press's wait for CPU idleness.

    Pilot.press waits (up to 1 s, twice per key) until the *process* stops using CPU; with a
    live link the reader thread never stops, so every key would cost 2 s. The keys are posted
    as the driver posts them; tests then wait for the state they expect with wait_until.
    """
    for key in keys:
        pilot.app.post_message(key_event(key))
        await pilot.pause(0.005)


def screen_text(app: App) -> str:
    """The current screen as plain text, one line per terminal row.

    The one use of Textual's private compositor (public API has only the SVG screenshot);
    tests/ui/test_ui_textual.py fails loudly if it changes.
    """
    return "\n".join(strip.text for strip in app.screen._compositor.render_strips())


def log_texts(app: App) -> list[str]:
    """The event log's lines (the app's model, whatever screen shows it)."""
    return [e.text for e in app.log_model.entries]


class FakeClock:
    """A monotonic clock the test moves by hand."""

    def __init__(self, start: float = 1000.0) -> None:
        self.now = start

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds
