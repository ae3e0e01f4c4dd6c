"""Rebuild a valid, indexed MCAP file from a truncated one (a recorder killed mid-write).

The intact prefix is read with mcap's streaming reader (every complete chunk, nothing of the
chunk the crash cut) and written anew: the same schemas, channels, metadata and messages, with
a summary and footer, plus a ``recovery`` metadata record saying what happened.
"""

from __future__ import annotations

import datetime as _dt
import os
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import Writer

from groundstation.errors import RecordingError
from groundstation.recording.reader import StreamScan, check_mcap, span_s


@dataclass(frozen=True)
class RecoveryReport:
    source: str
    output: str
    messages: int
    channels: int
    metadata: int
    chunks: int
    start_ns: int | None
    end_ns: int | None
    reason: str | None  # why the source stopped early (None: it was complete)

    @property
    def duration_s(self) -> float:
        return span_s(self.start_ns, self.end_ns)

    def as_dict(self) -> dict[str, object]:
        return {**self.__dict__, "duration_s": self.duration_s}


def recover(source: str | os.PathLike[str], output: str | os.PathLike[str]) -> RecoveryReport:
    """Copy everything readable from ``source`` into a new finished file ``output``."""
    src, dst = Path(source), Path(output)
    if not src.exists():
        raise RecordingError(f"{src}: No such file or directory")
    if src.resolve() == dst.resolve():
        raise RecordingError(f"{dst}: output must differ from the input")
    check_mcap(src)
    scan = StreamScan(src)
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    pending_channels: dict[int, Channel] = {}
    counts = {"messages": 0, "metadata": 0}
    start = end = None
    try:
        out = open(dst, "wb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise RecordingError(f"{dst}: {exc.strerror or exc}") from None
    try:
        writer = Writer(out, chunk_size=1 << 20)
        writer.start(profile="", library="groundstation-recover")
        for rec in scan.records():
            if isinstance(rec, Schema):
                if rec.id not in schema_ids:
                    schema_ids[rec.id] = writer.register_schema(rec.name, rec.encoding,
                                                                rec.data)
            elif isinstance(rec, Channel):
                if rec.id not in channel_ids:
                    pending_channels[rec.id] = rec
            elif isinstance(rec, Metadata):
                writer.add_metadata(rec.name, dict(rec.metadata))
                counts["metadata"] += 1
            elif isinstance(rec, Message):
                cid = channel_ids.get(rec.channel_id)
                if cid is None:
                    ch = pending_channels.pop(rec.channel_id, None)
                    if ch is None:
                        continue  # its channel record was lost: nothing can decode it
                    cid = writer.register_channel(ch.topic, ch.message_encoding,
                                                  schema_ids.get(ch.schema_id, 0),
                                                  dict(ch.metadata))
                    channel_ids[rec.channel_id] = cid
                writer.add_message(cid, rec.log_time, rec.data, rec.publish_time,
                                   rec.sequence)
                counts["messages"] += 1
                start = rec.log_time if start is None else min(start, rec.log_time)
                end = rec.log_time if end is None else max(end, rec.log_time)
        reason = scan.error
        if scan.error is not None and not scan.reached_footer:
            reason = f"truncated at byte {scan.good_offset}"
        writer.add_metadata("recovery", {
            "source": str(src), "recovered_at": _dt.datetime.now(_dt.UTC).isoformat(
                timespec="seconds"),
            "messages": str(counts["messages"]), "reason": reason or "source was complete"})
        writer.finish()
    finally:
        out.close()
    return RecoveryReport(str(src), str(dst), counts["messages"], len(channel_ids),
                          counts["metadata"], scan.chunks, start, end, reason)
