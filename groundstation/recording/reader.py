"""Reading recordings: messages, metadata, a summary, and frames re-decoded from ``/raw/*``.

A finished file is read with mcap's indexed reader (``make_reader``). A file whose writer was
killed has no summary or footer; it is read with mcap's streaming ``StreamReader``, one chunk at
a time, up to the first record that is cut off (:attr:`Recording.truncated` says so), which is
also how :mod:`groundstation.recording.recover` salvages it.
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from zstandard import ZstdError
from zstandard import decompress as zstd_decompress

from groundstation.errors import RecordingError
from groundstation.recording import schemas as sc
from protocol import Frame, FrameError, StreamDecoder

# What reading a damaged, cut or foreign file raises, from the mcap library and the codecs it
# uses: McapError; CRCValidationError and UnicodeDecodeError (ValueErrors); struct.error on a
# short record; EOFError; MemoryError for a bogus record length; a channel or schema id that a
# damaged index lacks (LookupError); ZstdError. Not TypeError, AttributeError or RuntimeError:
# those mean this module misused the library, and must not pass for a damaged file.
DAMAGE: tuple[type[Exception], ...] = (McapError, ValueError, struct.error, EOFError, OSError,
                                       MemoryError, LookupError, ZstdError)


@dataclass(frozen=True)
class RecordedMessage:
    """One MCAP message with its channel's topic and encoding."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    encoding: str
    schema_name: str

    def json(self) -> Any:
        return json.loads(self.data)


def span_s(start_ns: int | None, end_ns: int | None) -> float:
    """Seconds from ``start_ns`` to ``end_ns`` (log times); 0 when either is unknown."""
    if start_ns is None or end_ns is None:
        return 0.0
    return (end_ns - start_ns) / 1e9


@dataclass
class RecordingInfo:
    """What ``groundstation info`` prints."""

    path: str
    size_bytes: int
    complete: bool  # finished with a summary (not truncated)
    start_ns: int | None
    end_ns: int | None
    message_count: int
    counts: dict[str, int]
    metadata: dict[str, dict[str, str]]
    error: str | None = None
    chunks: int = 0
    schemas: dict[str, str] = field(default_factory=dict)  # topic -> schema name

    @property
    def duration_s(self) -> float:
        return span_s(self.start_ns, self.end_ns)

    def as_dict(self) -> dict[str, Any]:
        return {"path": self.path, "size_bytes": self.size_bytes, "complete": self.complete,
                "duration_s": self.duration_s, "start_ns": self.start_ns, "end_ns": self.end_ns,
                "message_count": self.message_count, "chunks": self.chunks,
                "counts": self.counts, "schemas": self.schemas, "metadata": self.metadata,
                "error": self.error}


MCAP_MAGIC = b"\x89MCAP0\r\n"


def check_mcap(path: Path) -> None:
    """Refuse, with a clear message, a path that is missing or not an MCAP file at all."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise RecordingError(f"{path}: {exc.strerror or exc}") from None
    if not head:
        raise RecordingError(f"{path}: empty file, not an MCAP recording")
    if head != MCAP_MAGIC[:len(head)] or len(head) < len(MCAP_MAGIC):
        raise RecordingError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")


class StreamScan:
    """Walks an MCAP file's records in file order, stopping quietly at a break.

    A chunk whose CRC or compression is damaged is skipped (chunks are independent, so the
    ones after it are still read) and counted in :attr:`skipped_chunks`.

    After iteration :attr:`error` holds why it stopped early (``None`` if it reached the footer)
    and :attr:`good_offset` roughly how far the intact part goes.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.error: str | None = None
        self.reached_footer = False
        self.chunks = 0
        self.skipped_chunks = 0
        # the end of the last intact record (after the magic at first): where a cut starts
        self.good_offset = len(MCAP_MAGIC)

    def records(self) -> Iterator[Schema | Channel | Message | Metadata]:
        try:
            stream = open(self.path, "rb")  # noqa: SIM115 - closed in finally
        except OSError as exc:
            raise RecordingError(f"{self.path}: {exc.strerror or exc}") from None
        try:
            reader = StreamReader(stream, emit_chunks=True, record_size_limit=1 << 30)
            it = iter(reader.records)
            while True:
                try:
                    record = next(it)
                except StopIteration:
                    self.reached_footer = True
                    return
                except DAMAGE as exc:
                    self.error = _describe_break(exc)
                    return
                self.good_offset = stream.tell()
                if isinstance(record, Chunk):
                    try:
                        # all or nothing: a damaged chunk yields no half-messages
                        inner = breakup_chunk(record, validate_crc=True)
                    except (*DAMAGE, RuntimeError) as exc:  # lz4's bad frame: RuntimeError
                        self.skipped_chunks += 1
                        self.error = (f"{self.skipped_chunks} damaged chunk(s) skipped "
                                      f"({str(exc) or type(exc).__name__})")
                        continue
                    self.chunks += 1
                    for rec in inner:
                        if isinstance(rec, Schema | Channel | Message):
                            yield rec
                elif isinstance(record, Schema | Channel | Message | Metadata):
                    yield record
        finally:
            stream.close()


_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time


def _chunk_messages(f: Any, offset: int, wanted: dict[int, str]
                    ) -> list[tuple[str, int, bytes]]:
    """The ``wanted`` channels' messages of the chunk at ``offset``, all or nothing (a damaged
    chunk raises before any of its messages is handed out)."""
    f.seek(offset + 1 + 8)  # past the opcode and length
    data = _chunk_data(Chunk.read(ReadDataStream(f)))
    out: list[tuple[str, int, bytes]] = []
    pos, n = 0, len(data)
    head, msg_head = _RECORD_HEAD, _MESSAGE_HEAD
    while pos < n:
        opcode, length = head.unpack_from(data, pos)
        body = pos + 9
        pos = body + length
        if pos > n:
            raise McapError(f"record of {length} bytes overruns its chunk")
        if opcode != Opcode.MESSAGE:
            continue
        cid, _seq, log_time, _pub = msg_head.unpack_from(data, body)
        topic = wanted.get(cid)
        if topic is not None:
            out.append((topic, log_time, data[body + msg_head.size:pos]))
    return out


def _chunk_data(chunk: Chunk) -> bytes:
    """A chunk's records, decompressed and checked against its CRC."""
    if chunk.compression == "zstd":
        data = zstd_decompress(chunk.data, chunk.uncompressed_size)
    elif chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "lz4":
        import lz4.frame  # optional, as in mcap itself

        data = lz4.frame.decompress(chunk.data)
    else:
        raise McapError(f"unsupported chunk compression {chunk.compression!r}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise McapError("chunk CRC mismatch")
    return data


def _describe_break(exc: BaseException) -> str:
    if isinstance(exc, EndOfFile):
        return "file ends without a footer (the writer did not finish)"
    text = str(exc) or type(exc).__name__
    return f"file ends in a cut-off record ({text})"


class Recording:
    """An MCAP recording on disk, finished or truncated."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise RecordingError(f"{self.path}: No such file or directory")
        check_mcap(self.path)
        self._complete: bool | None = None
        self.error: str | None = None
        # set when the indexed reader met a damaged chunk: from then on read by streaming,
        # which skips damaged chunks instead of giving up on the file
        self.damaged = False
        self._scan: StreamScan | None = None  # the streaming read in progress, if any
        self._summary_read: Any = None

    # --- completeness -------------------------------------------------------------------------

    @property
    def complete(self) -> bool:
        """True when the file has its summary (it was finished)."""
        if self._complete is None:
            self._complete = self._summary() is not None
        return self._complete

    @property
    def truncated(self) -> bool:
        return not self.complete

    def _summary(self) -> Any:
        if self._summary_read is not None:
            return self._summary_read
        try:
            with open(self.path, "rb") as f:
                summary = make_reader(f).get_summary()
            if summary is None or summary.statistics is None:
                return None
            self._summary_read = summary  # read once: its chunk index is the whole index
            return summary
        except DAMAGE as exc:  # a truncated or foreign file
            if self.error is None:
                self.error = str(exc) or type(exc).__name__
            return None

    # --- messages -----------------------------------------------------------------------------

    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None,
                 file_order: bool = False) -> Iterator[RecordedMessage]:
        """Messages in log-time order (finished file) or file order (truncated file, or with
        ``file_order``: the order they were written, which a raw channel must be decoded in
        even if the host clock stepped back)."""
        wanted = set(topics) if topics is not None else None
        if start_ns is not None and end_ns is not None and end_ns < start_ns:
            # checked here: mcap raises it as a ValueError, which the reads below take for damage
            raise ValueError(f"end_ns {end_ns} is before start_ns {start_ns}")
        if self.complete and not self.damaged:
            yielded = 0
            try:
                with open(self.path, "rb") as f:
                    reader = make_reader(f, validate_crcs=True)
                    for schema, channel, msg in reader.iter_messages(
                            topics=list(wanted) if wanted is not None else None,
                            starting_at=start_ns, ending_before=end_ns,
                            log_time_order=not file_order):
                        yield RecordedMessage(channel.topic, msg.log_time, msg.publish_time,
                                              msg.sequence, msg.data, channel.message_encoding,
                                              schema.name if schema is not None else "")
                        yielded += 1
                return
            except DAMAGE as exc:  # a damaged chunk or index: mcap raises many kinds
                self._indexed_read_failed(exc, yielded)
            # nothing yielded yet: read the whole file by streaming instead
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        prior_error = self.error
        if self.damaged:
            # First learn every channel the file still defines (in intact chunks or in its
            # summary section), so messages whose defining chunk was damaged are not orphaned.
            for rec in StreamScan(self.path).records():
                if isinstance(rec, Schema):
                    schemas.setdefault(rec.id, rec)
                elif isinstance(rec, Channel):
                    channels.setdefault(rec.id, rec)
        scan = self._scan = StreamScan(self.path)
        for rec in scan.records():
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                channel = channels.get(rec.channel_id)
                if channel is None:
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                if start_ns is not None and rec.log_time < start_ns:
                    continue
                if end_ns is not None and rec.log_time >= end_ns:
                    continue
                schema = schemas.get(channel.schema_id)
                yield RecordedMessage(channel.topic, rec.log_time, rec.publish_time,
                                      rec.sequence, rec.data, channel.message_encoding,
                                      schema.name if schema is not None else "")
        self.error = "; ".join(e for e in (prior_error, scan.error) if e) or None

    def _indexed_read_failed(self, exc: BaseException, yielded: int) -> None:
        """The indexed read met damage: from now on stream (which skips damaged chunks); but
        if messages were already handed out, a restart would repeat them, so say so."""
        self.damaged = True
        self.error = f"damaged recording ({str(exc) or type(exc).__name__})"
        if yielded:
            raise RecordingError(
                f"{self.path}: {self.error} after {yielded} messages; salvage the "
                f"intact chunks with `groundstation recover {self.path} OUT.mcap`"
            ) from None

    def frames(self, direction: str = "rx", *, start_ns: int | None = None,
               end_ns: int | None = None) -> Iterator[tuple[int, Frame | FrameError]]:
        """Re-decode ``/raw/rx`` (or ``tx``) with a fresh :class:`StreamDecoder`."""
        topic = sc.RAW_RX if direction == "rx" else sc.RAW_TX
        decoder = StreamDecoder()
        for m in self.messages([topic], start_ns=start_ns, end_ns=end_ns, file_order=True):
            for item in decoder.feed(m.data):
                yield m.log_time_ns, item

    def raw_frames(self, *, start_ns: int | None = None, end_ns: int | None = None,
                   progress: Callable[[float], None] | None = None,
                   ) -> Iterator[tuple[int, str, Frame | FrameError]]:
        """Both raw channels in file order (as they were written): (t_ns, "rx"/"tx", item).

        ``progress(fraction)`` is called as the file is read (per chunk of a finished file,
        by bytes of a file without a summary)."""
        decoders = {sc.RAW_RX: StreamDecoder(), sc.RAW_TX: StreamDecoder()}
        for topic, t_ns, data in self.raw_messages(start_ns=start_ns, end_ns=end_ns,
                                                   progress=progress):
            for item in decoders[topic].feed(data):
                yield t_ns, "rx" if topic == sc.RAW_RX else "tx", item

    def raw_messages(self, *, start_ns: int | None = None, end_ns: int | None = None,
                     progress: Callable[[float], None] | None = None,
                     topics: tuple[str, ...] = (sc.RAW_RX, sc.RAW_TX),
                     ) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time, data) of ``/raw/rx`` and ``/raw/tx`` (or ``topics``) in file
        order: through the summary's chunk index when the file has one, else by
        :meth:`messages`' streaming."""
        yielded = 0
        if self.complete and not self.damaged:
            try:
                for item in self._indexed_raw(topics, progress):
                    if start_ns is not None and item[1] < start_ns:
                        continue
                    if end_ns is not None and item[1] >= end_ns:
                        continue
                    yield item
                    yielded += 1
                return
            except DAMAGE as exc:  # a damaged chunk: stream instead, as messages() does
                self._indexed_read_failed(exc, yielded)
        size = max(1, self.path.stat().st_size)
        for k, m in enumerate(self.messages(list(topics), start_ns=start_ns, end_ns=end_ns,
                                            file_order=True)):
            if progress is not None and k % 2000 == 0 and self._scan is not None:
                progress(min(1.0, self._scan.good_offset / size))
            yield m.topic, m.log_time_ns, m.data

    def _indexed_raw(self, topics: tuple[str, ...], progress: Callable[[float], None] | None
                     ) -> Iterator[tuple[str, int, bytes]]:
        """The index-first read: the summary (read from the end of the file, without touching
        the chunks) gives every chunk's offset and which channels it holds; each chunk with a
        raw channel is then read, checked and walked record by record, skipping the decoded
        JSON and pose messages (two thirds of them) by their header alone. mcap's own
        ``iter_messages`` builds a Python object for every record of every chunk, which was
        most of the time to open a recording for replay."""
        summary = self._summary()
        if summary is None:
            raise McapError("no summary")
        with open(self.path, "rb") as f:
            wanted = {cid: ch.topic for cid, ch in summary.channels.items()
                      if ch.topic in topics}
            chunks = sorted((c for c in summary.chunk_indexes
                             if not c.message_index_offsets
                             or any(cid in wanted for cid in c.message_index_offsets)),
                            key=lambda c: c.chunk_start_offset)
            skipped = 0
            for k, index in enumerate(chunks):
                if progress is not None:
                    progress(k / len(chunks))
                try:
                    found = _chunk_messages(f, index.chunk_start_offset, wanted)
                except DAMAGE as exc:  # chunks are independent: skip this one, as a scan does
                    skipped += 1
                    self.error = (f"{skipped} damaged chunk(s) skipped "
                                  f"({str(exc) or type(exc).__name__})")
                    continue
                yield from found
            if progress is not None:
                progress(1.0)

    # --- metadata and summary -----------------------------------------------------------------

    def metadata(self) -> dict[str, dict[str, str]]:
        out: dict[str, dict[str, str]] = {}
        if self.complete and not self.damaged:
            try:
                # by the summary's metadata index: a seek per record, no chunk read
                with open(self.path, "rb") as f:
                    for index in self._summary().metadata_indexes:
                        f.seek(index.offset + 1 + 8)  # past the opcode and length
                        rec = Metadata.read(ReadDataStream(f))
                        out[rec.name] = dict(rec.metadata)
                return out
            except DAMAGE:  # a damaged index: scan instead
                out.clear()
        for rec in StreamScan(self.path).records():
            if isinstance(rec, Metadata):
                out[rec.name] = dict(rec.metadata)
        return out

    def info(self) -> RecordingInfo:
        size = self.path.stat().st_size
        summary = self._summary() if self.complete else None
        try:
            if summary is not None:
                return self._info_from_summary(size, summary)
        except DAMAGE as exc:  # a damaged summary section: fall back to scanning the file
            self.error = f"damaged summary ({str(exc) or type(exc).__name__})"
        return self._info_from_scan(size)

    def _info_from_summary(self, size: int, summary: Any) -> RecordingInfo:
        stats = summary.statistics
        counts = {summary.channels[cid].topic: n
                  for cid, n in stats.channel_message_counts.items()}
        schemas = {ch.topic: summary.schemas[ch.schema_id].name
                   for ch in summary.channels.values() if ch.schema_id in summary.schemas}
        return RecordingInfo(str(self.path), size, True,
                             stats.message_start_time if stats.message_count else None,
                             stats.message_end_time if stats.message_count else None,
                             stats.message_count, dict(sorted(counts.items())),
                             self.metadata(), None, stats.chunk_count, schemas)

    def _info_from_scan(self, size: int) -> RecordingInfo:
        scan = StreamScan(self.path)
        counts_c: Counter[str] = Counter()
        channels: dict[int, Channel] = {}
        schema_names: dict[int, str] = {}
        metadata: dict[str, dict[str, str]] = {}
        start = end = None
        total = 0
        for rec in scan.records():
            if isinstance(rec, Schema):
                schema_names[rec.id] = rec.name
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Metadata):
                metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    continue
                counts_c[ch.topic] += 1
                total += 1
                start = rec.log_time if start is None else min(start, rec.log_time)
                end = rec.log_time if end is None else max(end, rec.log_time)
        schemas = {ch.topic: schema_names.get(ch.schema_id, "") for ch in channels.values()}
        if scan.reached_footer:
            error = "; ".join(e for e in (self.error, scan.error) if e) or None
        else:
            # the operator's terms: where it stops, not the reader's complaint about the bytes
            # after that point (a length of 7165073554179883008 read from a zero-filled tail)
            error = f"truncated at byte {scan.good_offset} of {size}"
            if scan.skipped_chunks:
                error += f"; {scan.skipped_chunks} damaged chunk(s) skipped"
        return RecordingInfo(str(self.path), size, scan.reached_footer and not scan.error,
                             start, end, total,
                             dict(sorted(counts_c.items())), metadata, error, scan.chunks,
                             schemas)
