"""One replay engine: a recording decoded once into a :class:`Timeline`.

The timeline holds what both replay views read: the frames of both directions (host time and
the device-time axis of each), TELEMETRY and SIM_TRUTH as numpy rows in the live store's own
layout (``groundstation.store.dtype_for``), and the log. The CLI's
:class:`~groundstation.recording.replay.Player` delivers its frames into a store and listeners;
the UI's replay reads its rows. Both pace with :class:`~groundstation.recording.clock.ReplayClock`.

Device time is the live store's: one :class:`~groundstation.store.DeviceClock` fed the received
frames in the order they arrived (the raw channel's file order), so a session replayed shows the
times it showed live, a reboot included (the rule is written down on ``DeviceClock``).

Opening is index first: :meth:`Recording.raw_messages` reads a finished file's chunks through
its summary and skips the decoded JSON by record header; a file without a summary (a writer
that was killed) is streamed up to its break instead (slower; ``groundstation recover`` writes
it a summary). ``progress(fraction)`` reports either.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from groundstation.errors import GroundStationError, RecordingError
from groundstation.recording import schemas as sc
from groundstation.recording.reader import DAMAGE, Recording
from groundstation.recording.writer import LINK_STATE_TOPIC
from groundstation.store import DeviceClock, LogEntry, dtype_for, event_entry, row_getter
from protocol import (
    Ack,
    DeviceInfo,
    Event,
    Frame,
    FrameError,
    FrameFlags,
    MoveResult,
    ResultCode,
    Severity,
    SimTruth,
    StreamDecoder,
    Telemetry,
)
from protocol.messages import CLOCK_MESSAGES

#: What a timeline reads: both raw channels and the ground station's link-state notes.
TOPICS = (sc.RAW_RX, sc.RAW_TX, LINK_STATE_TOPIC)


class ReplayItem(NamedTuple):
    """One raw frame of the recording (a named tuple: a long recording holds a million)."""

    t_ns: int  # host log time
    direction: str  # "rx" or "tx"
    item: Frame | FrameError
    wire: bytes  # the raw message data (frame + delimiter)
    device_s: float  # the device time it carried or followed, on the DeviceClock axis


@dataclass(frozen=True)
class Timeline:
    path: Path
    #: Every frame, in host-time order (file order within equal times); empty when loaded
    #: with ``items=False`` (the UI reads only the rows and the log).
    items: tuple[ReplayItem, ...]
    telemetry: np.ndarray  # rows as the store's ring holds them, ``device_time`` ascending
    truth: np.ndarray
    log: tuple[LogEntry, ...]  # device EVENTs and link-state notes, in device-time order
    #: Frames the UI's log describes: commands sent (not retransmits), final ACKs and
    #: MOVE_RESULTs, with the device time each came at.
    notable: tuple[ReplayItem, ...]
    frames: int
    bad_frames: int
    host_start_ns: int
    host_end_ns: int
    device: str = ""  # "gyrobot-fw 1.0.0" from DEVICE_INFO or the file's metadata
    note: str = ""  # why only part of the file was read, if it was
    reboots: int = 0
    damage: str | None = None  # the reader's complaint about the file, if any
    loaded: bool = True  # False: the first part of the file, the rest still being read

    @property
    def host_duration(self) -> float:
        """Host-clock span, first to last frame (what ``groundstation info`` calls duration)."""
        return (self.host_end_ns - self.host_start_ns) / 1e9


def _device_from_metadata(recording: Recording) -> str:
    """The device a recording's metadata names (the UI and CLI write ``device_info``)."""
    try:
        dev = recording.metadata().get("device_info", {})
    except GroundStationError:
        return ""
    name = dev.get("firmware_name", "")
    if not name:
        return ""
    version = ".".join(dev.get(k, "?") for k in ("fw_major", "fw_minor", "fw_patch"))
    return f"{name} {version}"


#: Frames decoded before :func:`load_timeline` hands out a first part (about 20 s of a session):
#: the replay screen opens on it while the rest is read.
PARTIAL_FRAMES = 3000


def load_timeline(path: str | os.PathLike[str], *,
                  progress: Callable[[float], None] | None = None,
                  items: bool = True, partial: Callable[[Timeline], None] | None = None,
                  partial_frames: int | None = None) -> Timeline:
    """Decode ``path`` once. Raises :class:`RecordingError` with the reason (a missing, foreign
    or unreadable file, or one without a single raw frame).

    ``partial(timeline)`` is called once, with the first ``partial_frames`` frames (default
    :data:`PARTIAL_FRAMES`; its :attr:`~Timeline.loaded` false), when the file holds more: a
    view can show the start of a long recording at once and take the whole when this returns.
    """
    path = Path(path)
    if partial_frames is None:
        partial_frames = PARTIAL_FRAMES
    recording = Recording(path)
    clock = DeviceClock()
    decoders = {sc.RAW_RX: StreamDecoder(), sc.RAW_TX: StreamDecoder()}
    kept: list[ReplayItem] = []
    notable: list[ReplayItem] = []
    tel_rows: list[tuple[float | int, ...]] = []
    truth_rows: list[tuple[float | int, ...]] = []
    tel_row, truth_row = row_getter(Telemetry.DEF), row_getter(SimTruth.DEF)
    events: list[LogEntry] = []
    host_dev: list[tuple[float, float]] = []  # (host s, device s): to place host notes
    first_ns: int | None = None
    last_ns = 0
    frames = bad = 0
    device = ""
    links: list[tuple[int, bytes]] = []  # link-state notes: (host ns, JSON)

    def build(loaded: bool) -> Timeline:
        """The timeline of what was read so far."""
        assert first_ns is not None
        start = host_dev[0][1] if host_dev else 0.0
        # what came before the first device time (the handshake) belongs at the start
        done = [ri._replace(device_s=start) if ri.device_s < 0 else ri for ri in kept]
        done.sort(key=lambda ri: ri.t_ns)  # stable: file order within equal times
        marked = [ri._replace(device_s=start) if ri.device_s < 0 else ri for ri in notable]
        log = [e if e.device_time_s is not None else
               LogEntry(e.host_time, e.severity, e.source, e.text, start, e.code, e.value)
               for e in events]
        log.extend(_link_states(links, host_dev))
        log.sort(key=lambda e: (e.device_time_s, e.host_time))
        note = ""
        if loaded and recording.truncated:
            note = (f"truncated file, read up to the break: {recording.error or 'no summary'} "
                    f"(`groundstation recover` writes a copy that opens at once)")
        elif loaded and recording.error:
            note = (f"{recording.error}: the rest replays (`groundstation recover` salvages "
                    f"the intact chunks)")
        if not device and (loaded or recording.complete):  # metadata: indexed, or a scan
            named = _device_from_metadata(recording)
        else:
            named = device
        return Timeline(path, tuple(done), _rows(tel_rows, Telemetry),
                        _rows(truth_rows, SimTruth), tuple(log), tuple(marked), frames, bad,
                        first_ns, last_ns, named, note, clock.reboots, recording.error, loaded)

    rx_decoder, tx_decoder = decoders[sc.RAW_RX], decoders[sc.RAW_TX]
    try:
        for topic, t_ns, data in recording.raw_messages(progress=progress, topics=TOPICS):
            if topic == LINK_STATE_TOPIC:
                links.append((t_ns, data))
                continue
            if frames >= partial_frames and partial is not None:
                partial(build(False))
                partial = None
            if first_ns is None:
                first_ns = t_ns
            last_ns = t_ns
            rx = topic == sc.RAW_RX
            direction = "rx" if rx else "tx"
            for item in (rx_decoder if rx else tx_decoder).feed(data):
                dev = clock.now
                if type(item) is not Frame:
                    bad += 1
                    if items:
                        kept.append(ReplayItem(t_ns, direction, item, data,
                                               dev if dev is not None else -1.0))
                    continue
                frames += 1
                msg = item.msg
                kind = type(msg)
                if not rx:
                    if items or msg.DEF.command:
                        ri = ReplayItem(t_ns, direction, item, data,
                                        dev if dev is not None else -1.0)
                        if items:
                            kept.append(ri)
                        if msg.DEF.command and not item.flags & FrameFlags.RETRANSMIT:
                            notable.append(ri)
                    continue
                if kind in CLOCK_MESSAGES:
                    dev = clock.at(msg.time_ms)
                    host_dev.append((t_ns / 1e9, dev))
                if items:
                    kept.append(ReplayItem(t_ns, direction, item, data,
                                           dev if dev is not None else -1.0))
                if kind is Telemetry:
                    tel_rows.append((t_ns / 1e9, dev, *tel_row(msg)))
                elif kind is SimTruth:
                    truth_rows.append((t_ns / 1e9, dev, *truth_row(msg)))
                elif kind is Event:
                    events.append(event_entry(msg, t_ns / 1e9, dev))
                elif kind is MoveResult or (kind is Ack and msg.result != ResultCode.IN_PROGRESS):
                    notable.append(ReplayItem(t_ns, direction, item, data,
                                              dev if dev is not None else -1.0))
                elif kind is DeviceInfo and not device:
                    device = f"{msg.firmware_name} {msg.fw_major}.{msg.fw_minor}.{msg.fw_patch}"
    except DAMAGE as exc:  # a foreign or damaged file the reader did not catch: say so
        raise RecordingError(f"{path}: cannot read ({exc})") from None
    if first_ns is None:
        raise RecordingError(f"{path}: no raw frames to replay")
    return build(True)


def _rows(rows: list[tuple[float | int, ...]], kind: type[Telemetry] | type[SimTruth]
          ) -> np.ndarray:
    return np.array(rows, dtype=dtype_for(kind.DEF))


def _link_states(links: list[tuple[int, bytes]], host_dev: list[tuple[float, float]]
                 ) -> list[LogEntry]:
    """The ground station's link-state notes, placed on device time by host time."""
    out: list[LogEntry] = []
    if not host_dev:
        return out
    hosts = np.array([h for h, _ in host_dev])
    devs = np.array([d for _, d in host_dev])
    for t_ns, data in links:
        try:
            value = json.loads(data)
            state, reason = value.get("state", "?"), value.get("reason", "")
        # link notes are a nicety: a damaged note (bad JSON, JSON that is not an object)
        # must not stop the replay
        except (ValueError, AttributeError):
            continue
        host = t_ns / 1e9
        severity = Severity.WARNING if state in ("lost", "failed") else Severity.INFO
        out.append(LogEntry(host, severity, "link", f"link {state}: {reason}".rstrip(": "),
                            float(np.interp(host, hosts, devs))))
    return out
