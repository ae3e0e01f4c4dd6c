"""MCAP recording, reading, replay, recovery and CSV export (channel layout: ``schemas``)."""

from __future__ import annotations

from groundstation.recording.export import ExportReport, export_csv
from groundstation.recording.reader import RecordedMessage, Recording, RecordingInfo
from groundstation.recording.recover import RecoveryReport, recover
from groundstation.recording.replay import Player
from groundstation.recording.timeline import ReplayItem, Timeline, load_timeline
from groundstation.recording.writer import Recorder, default_path

__all__ = [
    "ExportReport", "Player", "RecordedMessage", "Recorder", "Recording", "RecordingInfo",
    "RecoveryReport", "ReplayItem", "Timeline", "default_path", "export_csv", "load_timeline",
    "recover",
]
