"""CSV export: one CSV file per topic in an output directory.

Why per topic: each message type has its own columns, so one file per topic gives every file a
fixed header that pandas or a spreadsheet reads directly (``pd.read_csv("device_telemetry.csv")``);
a single file with a topic column would be mostly empty cells.

File ``<dir>/<topic with / -> _>.csv`` (``/device/telemetry`` -> ``device_telemetry.csv``).
Columns: ``log_time_ns`` (host receive time, ns since the Unix epoch), ``t_s`` (seconds since the
recording's first message), ``device_time_s`` (the publish time: device seconds since boot), then
the message's fields in table order as raw wire integers (the names carry units). Nested JSON
(the poses) is flattened with dots: ``pose.position.x``. Raw frame channels are exported only if
asked for by name, as hex.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from groundstation.errors import RecordingError
from groundstation.recording import schemas as sc
from groundstation.recording.reader import Recording


def _flatten(value: Any, prefix: str, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    else:
        out[prefix] = value


def topic_file_name(topic: str) -> str:
    return topic.strip("/").replace("/", "_") + ".csv"


def resolve_topics(requested: list[str] | None, available: list[str]) -> list[str]:
    """Full topic names from names like ``telemetry`` (-> ``/device/telemetry``) or topics."""
    json_topics = [t for t in available if not t.startswith("/raw/")]
    if not requested:
        return json_topics
    out = []
    for name in requested:
        if name in available:
            out.append(name)
            continue
        matches = [t for t in available if t.rsplit("/", 1)[-1] == name.lower()]
        device = [t for t in matches if t.startswith("/device/")]
        if device:
            out.append(device[0])
        elif matches:
            out.append(matches[0])
        else:
            raise RecordingError(f"no topic {name!r} in the recording (have: "
                                 f"{', '.join(available)})")
    return out


@dataclass
class ExportReport:
    directory: str
    files: dict[str, str] = field(default_factory=dict)  # topic -> file
    rows: dict[str, int] = field(default_factory=dict)
    #: Why the source was only partly readable (truncated, damaged chunks); None if whole.
    damage: str | None = None
    #: Seconds since the recording's first message of the first and last exported row.
    span_s: tuple[float, float] | None = None

    def as_dict(self) -> dict[str, Any]:
        return {"directory": self.directory, "files": self.files, "rows": self.rows,
                "damage": self.damage, "span_s": self.span_s}


def export_csv(path: str | os.PathLike[str], out_dir: str | os.PathLike[str],
               topics: list[str] | None = None) -> ExportReport:
    rec = Recording(path)
    info = rec.info()
    chosen = resolve_topics(topics, list(info.counts))
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"{out}: {exc.strerror or exc}") from None
    report = ExportReport(str(out))
    handles: dict[str, tuple[IO[str], csv.DictWriter[str]]] = {}
    t0 = info.start_ns or 0
    first = last = None
    try:
        for m in rec.messages(chosen):
            row: dict[str, Any] = {"log_time_ns": m.log_time_ns,
                                   "t_s": f"{(m.log_time_ns - t0) / 1e9:.6f}",
                                   "device_time_s": f"{m.publish_time_ns / 1e9:.3f}"}
            if m.encoding == sc.RAW_ENCODING:
                row["frame_hex"] = m.data.hex()
            else:
                _flatten(m.json(), "", row)
            entry = handles.get(m.topic)
            if entry is None:
                name = out / topic_file_name(m.topic)
                try:
                    f = open(name, "w", newline="", encoding="utf-8")  # noqa: SIM115 - closed below
                except OSError as exc:
                    raise RecordingError(f"{name}: {exc.strerror or exc}") from None
                writer = csv.DictWriter(f, fieldnames=list(row), extrasaction="ignore")
                writer.writeheader()
                entry = handles[m.topic] = (f, writer)
                report.files[m.topic] = str(name)
                report.rows[m.topic] = 0
            first = m.log_time_ns if first is None else min(first, m.log_time_ns)
            last = m.log_time_ns if last is None else max(last, m.log_time_ns)
            try:
                entry[1].writerow(row)
            except OSError as exc:  # the disk full under the export
                raise RecordingError(f"{report.files[m.topic]}: {exc.strerror or exc}") from None
            report.rows[m.topic] += 1
    finally:
        for f, _ in handles.values():
            f.close()
    if first is not None and last is not None:
        report.span_s = ((first - t0) / 1e9, (last - t0) / 1e9)
    if not info.complete or rec.damaged:
        report.damage = info.error or rec.error or "damaged"
    return report
