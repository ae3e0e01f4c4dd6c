"""Recording: MCAP write rate with crash-safe flushing, seek in a one-hour file, replay rate.

- **write**: a synthetic session as the link delivers it (TELEMETRY 100 Hz, SIM_TRUTH 50 Hz,
  HEARTBEAT 10 Hz both ways, DEVICE_STATUS 1 Hz) fed to ``groundstation.recording.Recorder``
  with its defaults (32 KiB chunks, zstd, raw + decoded JSON + pose channels) and
  ``Recorder.flush()`` once per second *of data*: what its flush thread does once per wall
  second at real time (the thread itself is parked, or running faster than real time would
  flush far less often per message). The peer is mcap's plain ``Writer`` with its defaults
  (1 MiB chunks, zstd, never flushed) writing exactly the records the Recorder wrote
  (read back from its file): the floor of writing those bytes. A second pair isolates the
  crash safety alone: plain Writer with 32 KiB chunks and a flush per data second against the
  plain defaults, same records.
- **seek**: a synthetic one-hour recording (written directly with mcap's Writer in the
  Recorder's layout and chunk size: raw frames plus decoded TELEMETRY and SIM_TRUTH JSON),
  then the time until the first message at t = 1800 s with the indexed reader's
  ``start_time``, against the same from t = 0 and against a non-indexed streaming scan.
- **replay**: ``Player(path, speed=inf)`` over the written session: load (re-decode every raw
  frame) and delivery into a Store, messages per second and times real time.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from benchmarks.codec import telemetry_messages
from benchmarks.report import Section
from benchmarks.timing import paired_ratio, progress
from groundstation.recording import Player, Recorder, Recording
from groundstation.recording import schemas as sc
from groundstation.recording.timeline import PARTIAL_FRAMES
from groundstation.recording.writer import CHUNK_SIZE
from groundstation.ui.replay_data import load_replay
from protocol import (
    DeviceStatus,
    FrameEncoder,
    Heartbeat,
    SimTruth,
    StreamDecoder,
    Telemetry,
    encode_frame,
)

T0_NS = 1_765_000_000_000_000_000  # a fixed host clock origin (Dec 2025), ns


# --- the synthetic session ------------------------------------------------------------------

def session(seconds: float) -> list[tuple[str, Any, int]]:
    """(kind, item, t_ns) in arrival order: ("rx", Frame) or ("tx", (msg, wire))."""
    return list(session_iter(seconds))


def session_iter(seconds: float) -> Iterator[tuple[str, Any, int]]:
    """:func:`session`, one item at a time (an hour of it is 700,000 items)."""
    tel = telemetry_messages(500)
    dev, host = FrameEncoder(), FrameEncoder()
    decoder = StreamDecoder()
    last = "tx"
    for k in range(int(seconds * 100)):
        t = 10 * k
        wires = [dev.encode(tel[k % len(tel)]._replace(time_ms=t, x_mm=5 * k))]
        if k % 2 == 0:
            wires.append(dev.encode(SimTruth(t, 4_800 * k, 1_000, 0, 12, 3, 480, 481)))
        if k % 10 == 0:
            wires.append(dev.encode(Heartbeat(t, t, 2, 0x23)))
        if k % 100 == 0:
            wires.append(dev.encode(DeviceStatus(time_ms=t, state=2, flags=0x23,
                                                 frames_rx=k)))
        for wire in wires:
            for item in decoder.feed(wire):
                last = "rx"
                yield "rx", item, T0_NS + t * 1_000_000 + 2_000_000
            if t % 100 == 0 and last == "rx":
                hb = Heartbeat(t, t, 0, 0)
                last = "tx"
                yield "tx", (hb, host.encode(hb)), T0_NS + t * 1_000_000 + 3_000_000


def record(path: Path, items: Iterable[tuple[str, Any, int]]) -> tuple[float, int]:
    """Feed ``items`` to a Recorder flushing once per data second; (wall s, MCAP messages)."""
    rec = Recorder(path, flush_interval_s=3600.0)  # we flush, per data second (module doc)
    next_flush: int | None = None
    t0 = time.perf_counter()
    for kind, item, t_ns in items:
        if next_flush is None:
            next_flush = t_ns + 1_000_000_000
        if kind == "rx":
            rec.on_frame(item, t_ns)
        else:
            msg, wire = item
            rec.on_tx(msg, wire, 0, t_ns)
        if t_ns >= next_flush:
            rec.flush()
            next_flush += 1_000_000_000
    rec.close()
    return time.perf_counter() - t0, rec.messages


def read_records(path: Path) -> tuple[list[tuple[str, str, bytes]], dict[str, tuple[str, str]],
                                      list[tuple[str, int, bytes, int, int]]]:
    """Schemas, channels and messages of a file in file order (for the peer to rewrite)."""
    schemas: dict[int, tuple[str, str, bytes]] = {}
    channels: dict[str, tuple[str, str]] = {}
    messages: list[tuple[str, int, bytes, int, int]] = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if schema is not None:
                schemas[schema.id] = (schema.name, schema.encoding, schema.data)
            channels[channel.topic] = (channel.message_encoding,
                                       schema.name if schema is not None else "")
            messages.append((channel.topic, msg.log_time, msg.data, msg.publish_time,
                             msg.sequence))
    return list(schemas.values()), channels, messages


def plain_write(path: Path, records: Any, *, chunk_size: int = 1024 * 1024,
                flush_every_ns: int | None = None) -> float:
    """Write the records with a plain mcap Writer; wall seconds."""
    schemas, channels, messages = records
    t0 = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start(profile=sc.PROFILE, library="benchmark")
        sid = {name: w.register_schema(name, enc, data) for name, enc, data in schemas}
        cid = {topic: w.register_channel(topic, enc, sid.get(sname, 0))
               for topic, (enc, sname) in channels.items()}
        next_flush = messages[0][1] + (flush_every_ns or 0)
        for topic, log_time, data, publish, seq in messages:
            w.add_message(cid[topic], log_time, data, publish, seq)
            if flush_every_ns is not None and log_time >= next_flush:
                w.flush()
                next_flush += flush_every_ns
        w.finish()
    return time.perf_counter() - t0


# --- the one-hour file ----------------------------------------------------------------------

_TEL_JSON = ('{"time_ms":%d,"yaw_mdeg":%d,"yaw_rate_mdeg_s":%d,"cmd_left_mm_s":470,'
             '"cmd_right_mm_s":490,"meas_left_mm_s":%d,"meas_right_mm_s":%d,'
             '"pid_error_mdeg":%d,"pid_output_um_s":%d,"x_mm":%d,"y_mm":%d,"theta_mdeg":%d,'
             '"state":2,"flags":35}')
_TRUTH_JSON = ('{"time_ms":%d,"x_um":%d,"y_um":1000,"theta_mdeg":%d,"yaw_rate_mdeg_s":12,'
               '"gyro_bias_mdeg_s":3,"left_mm_s":480,"right_mm_s":481}')


def write_long(path: Path, seconds: int) -> float:
    """A synthetic recording of ``seconds`` in the Recorder's layout; wall seconds to write."""
    t0 = time.perf_counter()
    tel = telemetry_messages(1000)
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        w.start(profile=sc.PROFILE, library="groundstation")
        raw_s = w.register_schema(sc.RAW_SCHEMA_NAME, sc.RAW_SCHEMA_ENCODING,
                                  sc.raw_schema_bytes())
        raw = w.register_channel(sc.RAW_RX, sc.RAW_ENCODING, raw_s, {"direction": "rx"})
        tel_c = w.register_channel(sc.topic_for(Telemetry.DEF, True), "json", w.register_schema(
            sc.schema_name(Telemetry.DEF), "jsonschema", sc.message_schema_bytes(Telemetry.DEF)))
        tru_c = w.register_channel(sc.topic_for(SimTruth.DEF, True), "json", w.register_schema(
            sc.schema_name(SimTruth.DEF), "jsonschema", sc.message_schema_bytes(SimTruth.DEF)))
        add = w.add_message
        seq = 0
        for k in range(seconds * 100):
            t_ms = 10 * k
            log = T0_NS + t_ms * 1_000_000
            pub = t_ms * 1_000_000
            m = tel[k % 1000]
            add(raw, log, encode_frame(m._replace(time_ms=t_ms), seq), pub, seq)
            add(tel_c, log, (_TEL_JSON % (t_ms, m.yaw_mdeg, m.yaw_rate_mdeg_s, m.meas_left_mm_s,
                                          m.meas_right_mm_s, m.pid_error_mdeg,
                                          m.pid_output_um_s, 5 * k, m.y_mm, m.theta_mdeg)
                                ).encode(), pub, seq)
            seq = (seq + 1) & 0xFF
            if k % 2 == 0:
                add(raw, log, encode_frame(SimTruth(t_ms, 4_800 * k), seq), pub, seq)
                add(tru_c, log, (_TRUTH_JSON % (t_ms, 4_800 * k, m.theta_mdeg)).encode(), pub,
                    seq)
                seq = (seq + 1) & 0xFF
        w.finish()
    return time.perf_counter() - t0


def _first_at(path: Path, start_ns: int, window_ns: int) -> tuple[float, float, int]:
    """Indexed reader from ``start_ns``: (s to the first message, s to read the window, n)."""
    t0 = time.perf_counter()
    first = None
    n = 0
    with open(path, "rb") as f:
        for _schema, _channel, msg in make_reader(f).iter_messages(start_time=start_ns):
            if first is None:
                first = time.perf_counter() - t0
                if msg.log_time < start_ns:
                    raise AssertionError("the reader returned a message before start_time")
            if msg.log_time >= start_ns + window_ns:
                break
            n += 1
    return first or 0.0, time.perf_counter() - t0, n


def _api_first_at(path: Path, start_ns: int) -> float:
    t0 = time.perf_counter()
    for _m in Recording(path).messages(start_ns=start_ns):
        break
    return time.perf_counter() - t0


def _scan_to(path: Path, start_ns: int) -> float:
    """A reader without the index: stream every record until the first at ``start_ns``."""
    from mcap.records import Chunk
    from mcap.stream_reader import breakup_chunk

    t0 = time.perf_counter()
    with open(path, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                if rec.message_end_time < start_ns:
                    continue  # even a streaming reader may skip a chunk by its header
                for inner in breakup_chunk(rec):
                    if getattr(inner, "log_time", -1) >= start_ns:
                        return time.perf_counter() - t0
    return time.perf_counter() - t0


OPEN_TARGET_S = 1.0  # issue 17 item 5 (issue 13 item 20): a recording opens for replay in < 1 s
LONG_OPEN_LIMIT_S = 120.0  # the 60-minute open runs in a child process stopped after this
OPEN_ROUNDS = 3

_OPEN_CHILD = """
import asyncio, json, sys
from pathlib import Path
from benchmarks.recording import ui_open_times
print(json.dumps(asyncio.run(ui_open_times(Path(sys.argv[1]), int(sys.argv[2])))))
"""


async def ui_open_times(path: Path, rounds: int) -> dict[str, Any]:
    """Open ``path`` ``rounds`` times in the UI as an operator does (``GroundStationApp
    .open_replay``, what ctrl+o calls with the chosen file), headless at 160x48 over the fake
    backend. Per open: seconds from the call until the replay screen has drawn the recording
    (its first part, for a long one: ``app.replay_drawn``, set after the screen's refresh) and
    until it has drawn all of it; and the progress the status bar showed meanwhile. The first
    open also composes the replay screen."""
    import asyncio

    from groundstation.ui.app import GroundStationApp
    from groundstation.ui.fake import FakeBackend
    from groundstation.ui.screens.replay import ReplayScreen

    app = GroundStationApp(FakeBackend(), log_dir=path.parent)
    shown_s: list[float] = []
    whole_s: list[float] = []
    steps: list[str] = []
    async with app.run_test(size=(160, 48)) as pilot:
        await pilot.pause()
        for _ in range(rounds):
            old = app.replay_drawn
            t0 = time.perf_counter()
            app.open_replay(path)
            first: float | None = None
            while True:
                drawn = app.replay_drawn
                if first is None and drawn is not old:
                    first = time.perf_counter() - t0  # the screen has drawn it
                if drawn is not old and drawn is not None and drawn.loaded \
                        and not app.replay_loading:
                    break
                if app.replay_loading and (not steps or steps[-1] != app.replay_loading):
                    steps.append(app.replay_loading)
                await asyncio.sleep(0.002)
            shown_s.append(first)
            whole_s.append(time.perf_counter() - t0)
            await pilot.pause()
        screen = app.screen
        assert isinstance(screen, ReplayScreen) and screen.player is not None
        duration = screen.player.data.duration
    return {"shown_s": shown_s, "whole_s": whole_s, "progress_shown": steps,
            "duration_s": duration}


def _ui_open_figures(sec: Section, tmp: Path, quick: bool) -> dict[str, Any]:
    """The UI's open of a 3-minute session written by the Recorder, and of a 60-minute one
    (the same synthetic session, an hour of it)."""
    import asyncio

    minutes = 1 if quick else 3
    progress(f"recording: opening a {minutes}-minute recording as the UI does")
    path = tmp / "ui-open.mcap"
    record(path, session_iter(60 * minutes))
    size = path.stat().st_size
    short = asyncio.run(ui_open_times(path, OPEN_ROUNDS))
    open_s = statistics.median(short["shown_s"])
    whole_s = statistics.median(short["whole_s"])
    t0 = time.perf_counter()
    load_replay(path)
    load_s = time.perf_counter() - t0
    sec.add(f"ui_open_s_{minutes}min", f"UI: open a {minutes}-minute recording for replay",
            open_s, "s",
            f"GroundStationApp.open_replay until the replay screen has drawn it (its first "
            f"{PARTIAL_FRAMES} frames; the rest is read on, with progress in the status bar), "
            f"headless 160x48, median of {OPEN_ROUNDS} (the first, which also composes the "
            f"screen: {short['shown_s'][0]:.2f} s); all of it on screen after "
            f"{whole_s:.2f} s; a {size / 1e6:.1f} MB Recorder file of "
            f"{short['duration_s']:.0f} s (raw + JSON + poses, 32 KiB zstd chunks); "
            f"groundstation.ui.replay_data.load_replay alone {load_s:.2f} s; warm page cache",
            ("<", OPEN_TARGET_S))
    sec.add(f"ui_open_whole_s_{minutes}min", f"UI: a {minutes}-minute recording wholly loaded",
            whole_s, "s", "the same opens, until the replay screen holds every sample")
    out: dict[str, Any] = {"short": short, "short_bytes": size, "short_load_s": load_s}
    if quick:
        return out
    long_min = 60
    progress(f"recording: writing and opening a {long_min}-minute recording as the UI does "
             f"(stopped after {LONG_OPEN_LIMIT_S:g} s)")
    long_path = tmp / "ui-open-long.mcap"
    record(long_path, session_iter(60 * long_min))
    long_size = long_path.stat().st_size
    long_long = None
    try:
        proc = subprocess.run([sys.executable, "-c", _OPEN_CHILD, str(long_path), "2"],
                              capture_output=True, text=True, timeout=LONG_OPEN_LIMIT_S,
                              check=True, cwd=Path(__file__).resolve().parent.parent)
        long_long = json.loads(proc.stdout.splitlines()[-1])
        long_open = long_long["shown_s"][1]
        steps = long_long["progress_shown"]
        detail = (f"the same open on a {long_size / 1e6:.0f} MB Recorder file of "
                  f"{long_long['duration_s']:.0f} s, in a child process, second of two opens "
                  f"(the first, which also composes the screen: "
                  f"{long_long['shown_s'][0]:.2f} s); wholly loaded after "
                  f"{long_long['whole_s'][1]:.1f} s, the status bar showing "
                  f"{len(steps) // 2} progress steps meanwhile"
                  + (f" ({steps[0]!r} … {steps[-1]!r})" if steps else ""))
    except subprocess.TimeoutExpired:
        long_open = None
        detail = f"not finished within {LONG_OPEN_LIMIT_S:g} s (stopped)"
    except subprocess.CalledProcessError as exc:
        long_open = None
        detail = f"failed: {exc.stderr.strip().splitlines()[-1] if exc.stderr else exc}"
    # issue 17 item 5 sets no target here: "show progress for anything longer, and report
    # open time for a 60-minute recording" (the < 1 s target is the 3-minute one's)
    sec.add(f"ui_open_s_{long_min}min",
            f"UI: open a {long_min}-minute recording (progress shown while it loads)",
            long_open, "s", detail)
    sec.add(f"ui_open_whole_s_{long_min}min",
            f"UI: a {long_min}-minute recording wholly loaded",
            long_long["whole_s"][1] if long_long else None, "s",
            "the same open, until the replay screen holds every sample (progress shown)")
    out["long"] = long_long
    out["long_bytes"] = long_size
    return out


def run(quick: bool) -> Section:
    sec = Section("recording", "Recording: MCAP write, seek and replay")
    tmp = Path(tempfile.mkdtemp(prefix="bench-rec-"))
    try:
        return _run(sec, tmp, quick)
    finally:
        for p in tmp.iterdir():
            p.unlink()
        tmp.rmdir()


def _run(sec: Section, tmp: Path, quick: bool) -> Section:
    seconds = 10 if quick else 60
    rounds = 2 if quick else 5
    progress(f"recording: write ({seconds} s of data x {rounds} rounds)")
    items = session(seconds)
    frames = sum(1 for kind, _, _ in items if kind == "rx")
    rec_path = tmp / "session.mcap"
    record(rec_path, items[: len(items) // 4])  # warm-up
    records = read_records(rec_path)
    rec_rates, plain_rates, safe_rates, default_rates, mb_rates = [], [], [], [], []
    n_msgs = 0
    for r in range(rounds):
        dt, n_msgs = record(rec_path, items)
        size = rec_path.stat().st_size
        if r == 0:
            records = read_records(rec_path)  # the exact records of a full session
        rec_rates.append(n_msgs / dt)
        mb_rates.append(size / dt / 1e6)
        plain_rates.append(len(records[2]) / plain_write(tmp / "plain.mcap", records))
        safe_rates.append(len(records[2]) / plain_write(
            tmp / "safe.mcap", records, chunk_size=CHUNK_SIZE, flush_every_ns=1_000_000_000))
        default_rates.append(len(records[2]) / plain_write(tmp / "default.mcap", records))
    rec_size = rec_path.stat().st_size
    sec.add("write_messages_per_s", "Recorder write rate, crash-safe (32 KiB chunks, 1 Hz flush)",
            statistics.median(rec_rates), "msg/s",
            f"{n_msgs} MCAP messages from {frames} received frames + host heartbeats per "
            f"{seconds} s session (raw, JSON, poses); = "
            f"{statistics.median(rec_rates) * frames / n_msgs:,.0f} frames/s, "
            f"{statistics.median(rec_rates) * frames / n_msgs / (frames / seconds):.0f}x "
            "real time")
    sec.add("write_mb_per_s", "Recorder write rate, file bytes", statistics.median(mb_rates),
            "MB/s", f"{rec_size / 1e6:.2f} MB for {seconds} s of session (zstd)")
    sec.add("write_ratio_vs_plain_writer", "Recorder / plain mcap Writer (same records)",
            paired_ratio(rec_rates, plain_rates), "x",
            "Recorder (frames in: JSON encoding, poses, locks, flushes) vs mcap Writer defaults "
            "(1 MiB chunks, zstd, no flush) fed the Recorder's finished records; median of "
            "per-round ratios")
    sec.add("crash_safety_cost_ratio", "plain Writer: 32 KiB + 1 Hz flush / defaults",
            paired_ratio(safe_rates, default_rates), "x",
            "the crash-safe chunking and flushing alone, same records, same writer")

    # seek in a one-hour file ---------------------------------------------------------------
    long_s = 300 if quick else 3600
    mid_ns = T0_NS + long_s // 2 * 1_000_000_000
    progress(f"recording: writing a synthetic {long_s} s file")
    long_path = tmp / "long.mcap"
    gen_s = write_long(long_path, long_s)
    _first_at(long_path, mid_ns, 1)  # page cache and imports warm for every reader below
    seeks, starts, reads, apis, n_read = [], [], [], [], 0
    for _ in range(3 if quick else 5):
        first, total, n_read = _first_at(long_path, mid_ns, 1_000_000_000)
        seeks.append(first)
        reads.append(total)
        starts.append(_first_at(long_path, T0_NS, 1_000_000_000)[0])
        apis.append(_api_first_at(long_path, mid_ns))
    scan = _scan_to(long_path, mid_ns)
    seek_ms = statistics.median(seeks) * 1e3
    sec.add("seek_first_message_ms", f"seek to t = {long_s // 2} s in a {long_s // 60}-minute "
            "file: first message", seek_ms, "ms",
            f"make_reader(f).iter_messages(start_time=...), warm page cache; file "
            f"{long_path.stat().st_size / 1e6:.0f} MB, {long_s * 300:,} messages, written in "
            f"{gen_s:.1f} s")
    sec.add("seek_read_1s_ms", "seek, then read 1 s of messages", statistics.median(reads) * 1e3,
            "ms", f"{n_read} messages (raw + JSON)")
    sec.add("seek_vs_start_ratio", "seek to the middle / open at the start",
            paired_ratio(seeks, starts), "x", "time to the first message; ~1 means the "
            "index makes a seek cost what opening the file costs")
    sec.add("seek_api_ms", "Recording.messages(start_ns=...): first message",
            statistics.median(apis) * 1e3, "ms", "the ground station's own reader API")
    sec.add("scan_vs_seek_ratio", "non-indexed streaming scan to the same time / seek",
            scan / statistics.median(seeks), "x",
            f"StreamReader over the records (skipping chunks by their header times) took "
            f"{scan * 1e3:.0f} ms")

    # replay ------------------------------------------------------------------------------
    progress("recording: replay")
    loads, plays, delivered = [], [], 0
    for _ in range(2 if quick else 3):
        t0 = time.perf_counter()
        player = Player(rec_path, speed=float("inf"))
        t1 = time.perf_counter()
        player.run()
        t2 = time.perf_counter()
        delivered = len(player.items)
        loads.append(t1 - t0)
        plays.append(t2 - t1)
    total = statistics.median(a + b for a, b in zip(loads, plays, strict=True))
    sec.add("replay_messages_per_s", "Player as fast as possible (load + deliver)",
            delivered / total, "frames/s",
            f"{delivered} frames of a {seconds} s session: load {statistics.median(loads):.2f} s "
            f"(re-decode /raw/*), deliver {statistics.median(plays):.2f} s into a Store; "
            f"= {seconds / total:.0f}x real time")
    sec.add("replay_deliver_messages_per_s", "Player delivery alone", delivered
            / statistics.median(plays), "frames/s", "after loading")
    # opening a recording in the UI --------------------------------------------------------
    ui_open = _ui_open_figures(sec, tmp, quick)

    sec.details = {"ui_open": ui_open, "write_rates": {"recorder": rec_rates, "plain": plain_rates,
                                   "crash_safe_plain": safe_rates, "default_plain": default_rates,
                                   "mb_per_s": mb_rates},
                   "seek": {"first_s": seeks, "from_start_s": starts, "read_1s_s": reads,
                            "api_s": apis, "scan_s": scan, "file_bytes":
                                long_path.stat().st_size, "generate_s": gen_s},
                   "replay": {"load_s": loads, "play_s": plays, "items": delivered},
                   "session": {"frames": frames, "mcap_messages": n_msgs, "bytes": rec_size}}
    sec.notes.append(
        "The Recorder writes three MCAP messages for most frames (raw bytes, decoded JSON, and "
        "a foxglove.PoseInFrame for TELEMETRY and SIM_TRUTH); rates are MCAP messages per "
        "second unless they say frames. Its JSON encoding (json.dumps per message) is most of "
        "the difference to the plain writer.")
    return sec
