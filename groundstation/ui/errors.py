"""Typed errors of the terminal UI (all are GroundStationErrors, so the CLI reports them)."""

from __future__ import annotations

from groundstation.errors import ReplayError


class RecordingLoadError(ReplayError):
    """A recording could not be opened for replay (missing file, no telemetry, bad MCAP)."""
