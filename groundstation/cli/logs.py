"""Recording sub-commands: ``record``, ``replay``, ``info``, ``export``, ``recover``."""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from groundstation.cli.common import (
    add_connection_options,
    add_force_option,
    add_output_options,
    emit,
    opt,
    positive_seconds,
    recording_outcome,
    recording_path,
    refuse_csv_directory,
    refuse_existing,
    session,
    warn,
)
from groundstation.errors import GroundStationError
from groundstation.link.link import LinkListener, LinkState
from groundstation.recording import Player, Recording, export_csv, recover
from protocol import REGISTRY, Frame, FrameError, Message, argtypes

#: ``max`` or 0 for as fast as possible, else a factor > 0.
REPLAY_SPEED = argtypes.number(0.0, None, what="a speed factor", words={"max": 0.0})
#: A time into the recording, >= 0 s.
SECONDS_IN = argtypes.number(0.0, None, "s", what="a time")


def message_names(text: str) -> frozenset[str]:
    """``ACK,move_result``: message names of the table (or ERROR:<kind> for bad frames)."""
    known = {d.name for d in REGISTRY.values()}
    names = frozenset(n.strip().upper() for n in text.split(",") if n.strip())
    unknown = sorted(n for n in names if n not in known and not n.startswith("ERROR:"))
    if unknown:
        raise argparse.ArgumentTypeError(
            f"expected message names, got {', '.join(map(repr, unknown))} (one of "
            f"{', '.join(sorted(known))})")
    return names


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("record", help="record whatever the device sends (MCAP)",
                       description="Connect, keep the link alive with heartbeats and record "
                       "both directions for a while.")
    p.add_argument("file", nargs="?", default="",
                   help="output .mcap (default logs/<time>_record.mcap)")
    p.add_argument("--duration", type=positive_seconds, required=True, metavar="S",
                   help="seconds of wall-clock time to record")
    add_force_option(p)
    add_connection_options(p, suppress=True)
    add_output_options(p, suppress=True)
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("replay", help="print a recording's decoded stream, paced",
                       description="Re-decode the raw frames of a recording and print them, "
                       "paced at SPEED times the recorded rate; a summary follows.")
    p.add_argument("file", help="recording (.mcap)")
    p.add_argument("--speed", type=REPLAY_SPEED, default=1.0, metavar="X",
                   help="replay speed factor; 0 or 'max': as fast as possible (default 1)")
    p.add_argument("--start", type=SECONDS_IN, default=None, metavar="S",
                   help="start at S seconds into the recording")
    p.add_argument("--end", type=SECONDS_IN, default=None, metavar="S",
                   help="stop at S seconds into the recording")
    p.add_argument("--clock", choices=("host", "device"), default="host",
                   help="pace on the host's receive times (default) or on device time (a "
                   "--speedup max recording then replays at the robot's pace); --start/--end "
                   "are on this clock")
    p.add_argument("--messages", type=message_names, default=frozenset(), metavar="NAMES",
                   help="only these messages, comma-separated (e.g. ACK,MOVE_RESULT)")
    p.add_argument("--rx-only", action="store_true", help="only frames from the device")
    p.add_argument("--quiet", action="store_true", help="print the summary only")
    add_output_options(p, suppress=True)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("info", help="summarise a recording",
                       description="Duration, message counts per topic, metadata and the "
                       "device info of a recording (finished or truncated).")
    p.add_argument("file", help="recording (.mcap)")
    add_output_options(p, suppress=True)
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("export", help="export topics to CSV",
                       description="Write one CSV per topic into the directory OUT "
                       "(/device/telemetry -> OUT/device_telemetry.csv): log_time_ns, t_s, "
                       "device_time_s, then the message fields as raw integers (names carry "
                       "units).")
    p.add_argument("file", help="recording (.mcap)")
    p.add_argument("--csv", required=True, metavar="OUT", help="output directory")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="topics or message names (telemetry, /pose/truth, ...); "
                   "default every decoded topic")
    add_force_option(p)
    add_output_options(p, suppress=True)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("recover", help="rebuild a valid file from a truncated recording",
                       description="Copy everything readable from a recording whose writer "
                       "was killed into a new, finished and indexed file.")
    p.add_argument("file", help="truncated recording")
    p.add_argument("out", help="output .mcap")
    add_force_option(p)
    add_output_options(p, suppress=True)
    p.set_defaults(func=cmd_recover)


# --- record ---------------------------------------------------------------------------------------


def cmd_record(args: argparse.Namespace) -> int:
    path = recording_path(args.file, "record")
    assert path is not None
    refuse_existing(path, args.force)
    with session(args, record=path, label="record") as s:
        # Record for the duration, or until the port fails (a device unplugged mid-session):
        # then stop at once; the recorder is still finished by the session's cleanup.
        if s.link.wait_for(lambda: s.link.state == LinkState.FAILED, args.duration):
            raise GroundStationError(
                f"{s.link.port}: {s.link.error or 'port failed'}; recording stopped and "
                f"finished in {path}")
        data = {"file": str(path), "duration_s": args.duration,
                "messages": s.recorder.messages if s.recorder else 0,
                "rx_frames": s.link.stats.rx.frames, "tx_frames": s.link.stats.tx_frames,
                "link": s.link.stats.snapshot()}
        recorder = s.recorder
    status, line = recording_outcome(recorder, 0)
    data["recording_complete"] = recorder is not None and recorder.write_error is None
    emit(args, data, f"recorded {data['messages']} messages ({data['rx_frames']} frames in, "
         f"{data['tx_frames']} out) in {args.duration:g} s to {path}"
         + (f"\n{line}" if status else ""))
    return status


# --- replay ---------------------------------------------------------------------------------------


class _Printer(LinkListener):
    def __init__(self, t0_ns: int, json_lines: bool, only: set[str], rx_only: bool,
                 quiet: bool, device_time: Callable[[], float]) -> None:
        self.t0 = t0_ns
        self.device_time = device_time  # the timeline's device axis at the frame shown
        self.json = json_lines
        self.only = only
        self.rx_only = rx_only
        self.quiet = quiet
        self.counts: Counter[str] = Counter()
        self.errors: Counter[str] = Counter()
        self.out = sys.stdout

    def _emit(self, t_ns: int, direction: str, name: str, payload: dict[str, Any] | str,
              seq: int | None) -> None:
        if self.quiet or (self.only and name not in self.only):
            return
        t = (t_ns - self.t0) / 1e9
        if self.json:
            rec: dict[str, Any] = {"t": round(t, 6), "device_t": round(self.device_time(), 6),
                                   "dir": direction, "msg": name, "seq": seq}
            if isinstance(payload, dict):
                rec["fields"] = payload
            else:
                rec["error"] = payload
            self.out.write(json.dumps(rec) + "\n")
        else:
            body = _fields_text(payload)
            self.out.write(f"{t:10.3f} {direction} {name:<22} {body}\n")

    def on_frame(self, frame: Frame, t_ns: int) -> None:
        name = frame.msg.DEF.name
        self.counts[f"rx {name}"] += 1
        self._emit(t_ns, "rx", name, frame.msg.as_dict(), frame.seq)

    def on_error(self, error: FrameError, t_ns: int) -> None:
        self.errors[error.kind] += 1
        self._emit(t_ns, "rx", f"ERROR:{error.kind}", str(error), None)

    def on_tx(self, msg: Message, wire: bytes, flags: int, t_ns: int) -> None:
        if self.rx_only:
            return
        name = msg.DEF.name
        self.counts[f"tx {name}"] += 1
        self._emit(t_ns, "tx", name, msg.as_dict(), None)


def _fields_text(payload: dict[str, Any] | str) -> str:
    if isinstance(payload, str):
        return payload
    return " ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"
                    for k, v in payload.items())


def cmd_replay(args: argparse.Namespace) -> int:
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise GroundStationError("--end must be after --start")
    only = set(args.messages)
    json_lines = opt(args, "json", False)
    player = Player(args.file, speed=args.speed, start_s=args.start, end_s=args.end,
                    clock=args.clock)
    printer = _Printer(player.items[0].t_ns, json_lines, only, args.rx_only, args.quiet,
                       lambda: player.current.device_s)
    player.listeners.append(printer)
    wall0 = time.monotonic()
    try:
        player.run()
    except BrokenPipeError:  # `| head`: stop quietly
        return 0
    wall = time.monotonic() - wall0
    span = player.duration_s - player.start_s
    summary = {"summary": {"file": args.file, "clock": args.clock, "recorded_s": span,
                           "replayed_in_s": wall,
                           "speed": args.speed if args.speed > 0 else "max",
                           "frames": sum(printer.counts.values()),
                           "errors": dict(printer.errors),
                           "damage": player.timeline.damage,
                           "counts": dict(sorted(printer.counts.items()))}}
    if json_lines:
        sys.stdout.write(json.dumps(summary) + "\n")
    else:
        s = summary["summary"]
        lines = [f"-- replayed {s['frames']} frames, {span:.2f} s of recording in {wall:.2f} s"
                 f" (speed {s['speed']})"]
        lines += [f"   {k:<28} {v}" for k, v in s["counts"].items()]
        if printer.errors:
            lines.append(f"   bad frames: {dict(printer.errors)}")
        sys.stdout.write("\n".join(lines) + "\n")
    if player.timeline.damage:
        sys.stderr.write(f"groundstation: warning: {args.file}: {player.timeline.damage}\n")
    return 0


# --- info, export, recover ------------------------------------------------------------------------


def _time(ns: int | None) -> str:
    if ns is None:
        return "—"
    return _dt.datetime.fromtimestamp(ns / 1e9, _dt.UTC).isoformat(timespec="milliseconds")


def cmd_info(args: argparse.Namespace) -> int:
    info = Recording(args.file).info()
    lines = [f"{info.path}: {info.size_bytes} bytes, "
             f"{'finished' if info.complete else 'NOT finished (' + (info.error or '?') + ')'}",
             f"duration {info.duration_s:.3f} s, {info.message_count} messages, "
             f"{info.chunks} chunks",
             f"from {_time(info.start_ns)} to {_time(info.end_ns)}",
             "messages per topic:"]
    lines += [f"  {topic:<30} {n:>8}" for topic, n in info.counts.items()]
    for name, values in info.metadata.items():
        lines.append(f"metadata {name}:")
        lines += [f"  {k}: {v}" for k, v in values.items()]
    dev = info.metadata.get("device_info")
    if dev:
        lines.append(f"device: {dev.get('firmware_name', '?')} {dev.get('fw_major')}."
                     f"{dev.get('fw_minor')}.{dev.get('fw_patch')} on {dev.get('board', '?')}")
    if not info.complete:
        lines.append(f"hint: `groundstation recover {args.file} FIXED.mcap` can salvage "
                     f"{info.duration_s:.2f} s ({info.message_count} messages)"
                     if info.message_count else "nothing in it can be salvaged")
    emit(args, info.as_dict(), "\n".join(lines))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    refuse_csv_directory(Path(args.csv), args.force)
    report = export_csv(args.file, args.csv, args.topics)
    if not report.files:
        raise GroundStationError(f"{args.file}: nothing readable to export"
                                 + (f" ({report.damage})" if report.damage else ""))
    lines = [f"{report.rows[t]:>8} rows  {f}" for t, f in report.files.items()]
    emit(args, report.as_dict(), "\n".join(lines))
    if report.damage:
        lo, hi = report.span_s or (0.0, 0.0)
        warn(f"{args.file}: {report.damage}; the CSVs hold only the readable part, "
             f"{lo:.2f} s to {hi:.2f} s")
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    refuse_existing(Path(args.out), args.force)
    report = recover(args.file, args.out)
    if report.messages == 0:
        Path(args.out).unlink(missing_ok=True)  # an empty file would only look like a rescue
        raise GroundStationError(f"{args.file}: nothing readable to recover"
                                 + (f" ({report.reason})" if report.reason else ""))
    emit(args, report.as_dict(),
         f"recovered {report.messages} messages ({report.duration_s:.2f} s, "
         f"{report.chunks} chunks) into {report.output}"
         + (f"; source: {report.reason}" if report.reason else "; source was complete"))
    return 0
