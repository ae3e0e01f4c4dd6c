"""MCAP recording: read back with the real mcap reader, raw re-decodes to the JSON channels,
schemas, poses, metadata, truncation and recovery, CSV export, replay."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from run_once import built_once

from groundstation.link import EmbeddedEmulator, EmbeddedTransport, Link
from groundstation.recording import Player, Recorder, Recording, export_csv, recover
from groundstation.recording import schemas as sc
from groundstation.store import Store
from protocol import REGISTRY, SCHEMA_HASH, Frame, StreamDecoder


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, int]]:
    """A real session with the emulator (a child process) at full speed: calibrate, a 1 m
    straight, a parameter read. Returns the file and the live decoder's counters. Made once
    per run (by the first xdist worker that asks); the tests only read it."""

    def record(out: Path) -> dict[str, Any]:
        path = out / "session.mcap"
        rec = Recorder(path, command_line="pytest", metadata={"emulator": {"seed": 0}})
        link = Link(EmbeddedTransport(EmbeddedEmulator(speedup="max")), listeners=[rec])
        try:
            link.open()
            link.calibrate(0.5).wait(30, check=True)
            link.straight(1.0, 0.48).wait(60, check=True)
            link.param_get("kp").wait(30)
        finally:
            link.close()
            rec.close()
        return {"path": str(path), "counters": link.stats.rx.as_dict()}

    made = built_once(tmp_path_factory, "gs_recording", record)
    return Path(made["path"]), made["counters"]


@pytest.fixture(scope="module")
def session_file(recorded: tuple[Path, dict[str, int]]) -> Path:
    return recorded[0]


def _validate(value: object, schema: dict) -> None:
    """The subset of JSON Schema our schemas use (no jsonschema dependency)."""
    kind = schema.get("type")
    if kind == "object":
        assert isinstance(value, dict)
        props = schema.get("properties", {})
        assert set(schema.get("required", [])) <= set(value)
        if schema.get("additionalProperties") is False:
            assert set(value) <= set(props)
        for k, v in value.items():
            if k in props:
                _validate(v, props[k])
    elif kind == "integer":
        assert isinstance(value, int) and not isinstance(value, bool)
        assert schema.get("minimum", value) <= value <= schema.get("maximum", value)
    elif kind == "number":
        assert isinstance(value, int | float)
    elif kind == "string":
        assert isinstance(value, str) and len(value) <= schema.get("maxLength", len(value))


def test_real_mcap_reader_reads_every_channel_with_schemas(session_file: Path) -> None:
    with open(session_file, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {ch.topic: ch for ch in summary.channels.values()}
        for topic in (sc.RAW_RX, sc.RAW_TX, "/device/telemetry", "/device/sim_truth",
                      "/device/ack", "/device/move_result", "/host/cmd_straight",
                      "/host/heartbeat", sc.POSE_ODOM, sc.POSE_TRUTH):
            assert topic in topics, topic
        assert topics[sc.RAW_RX].message_encoding == sc.RAW_ENCODING
        schemas = summary.schemas
        tel_schema = schemas[topics["/device/telemetry"].schema_id]
        assert tel_schema.encoding == "jsonschema" and tel_schema.name == "gyrobot.TELEMETRY"
        assert schemas[topics[sc.POSE_ODOM].schema_id].name == "foxglove.PoseInFrame"
        checked = 0
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "json":
                continue
            assert schema is not None
            _validate(json.loads(message.data), json.loads(schema.data))
            checked += 1
        assert checked > 1000


def test_raw_channels_redecode_into_the_json_messages(
        recorded: tuple[Path, dict[str, int]]) -> None:
    session_file, live = recorded
    rec = Recording(session_file)
    for raw, prefix in ((sc.RAW_RX, "/device/"), (sc.RAW_TX, "/host/")):
        decoder = StreamDecoder()
        frames = []
        for m in rec.messages([raw]):
            frames += [i for i in decoder.feed(m.data) if isinstance(i, Frame)]
        decoded_topics = [t for t in rec.info().counts if t.startswith(prefix)]
        json_msgs = list(rec.messages(decoded_topics))
        assert len(frames) == len(json_msgs) > 10
        # same messages in the same order (recorded under one lock, same log times)
        by_time = sorted(json_msgs, key=lambda m: m.log_time_ns)
        for frame, m in zip(frames, by_time, strict=True):
            assert m.topic == sc.topic_for(frame.msg.DEF, prefix == "/device/")
            assert m.json() == frame.msg.as_dict()
            assert m.sequence == frame.seq
        if raw == sc.RAW_RX:  # bit for bit: bad frames too, so the counters come out the same
            again = decoder.stats.as_dict()
            for key in ("frames", "crc_errors", "framing_errors", "length_errors",
                        "unknown_ids", "version_errors", "seq_gaps"):
                assert again[key] == live[key], key


def test_times_metadata_and_poses(session_file: Path) -> None:
    rec = Recording(session_file)
    meta = rec.metadata()
    assert meta["session"]["schema_hash"] == f"0x{SCHEMA_HASH:08X}"
    assert meta["session"]["command_line"] == "pytest"
    assert meta["device_info"]["firmware_name"]
    assert meta["emulator"]["seed"] == "0"
    tel = list(rec.messages(["/device/telemetry"]))
    assert all(m.publish_time_ns == m.json()["time_ms"] * 1_000_000 for m in tel)
    poses = list(rec.messages([sc.POSE_ODOM]))
    assert len(poses) == len(tel)
    last_tel, last_pose = tel[-1].json(), poses[-1].json()
    assert last_pose["frame_id"] == "odom"
    assert last_pose["pose"]["position"]["x"] == pytest.approx(last_tel["x_mm"] / 1e3)
    assert last_pose["timestamp"]["sec"] * 1000 + last_pose["timestamp"]["nsec"] // 1_000_000 \
        == last_tel["time_ms"]
    truth = list(rec.messages([sc.POSE_TRUTH]))
    assert truth and truth[-1].json()["pose"]["position"]["x"] > 0.9  # drove 1 m
    info = rec.info()
    assert info.complete and info.duration_s > 0
    assert info.counts["/device/telemetry"] == len(tel)


def test_every_message_type_has_a_schema_matching_the_table() -> None:
    for mdef in REGISTRY.values():
        schema = sc.message_json_schema(mdef)
        assert list(schema["properties"]) == [f.name for f in mdef.fields]
        assert schema["title"] == f"gyrobot.{mdef.name}"
    tel = sc.message_json_schema(REGISTRY[0x40])["properties"]["yaw_mdeg"]["description"]
    assert "Unit: mdeg." in tel and "rad" in tel


def test_truncated_file_is_read_up_to_the_break_and_recovered(session_file: Path,
                                                               tmp_path: Path) -> None:
    data = session_file.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    broken = Recording(cut)
    assert not broken.complete
    partial = broken.info()
    full = Recording(session_file).info()
    assert 0 < partial.message_count < full.message_count
    assert partial.error is not None
    fixed = tmp_path / "fixed.mcap"
    report = recover(cut, fixed)
    assert report.messages == partial.message_count and report.reason
    with open(fixed, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == report.messages
        assert sum(1 for _ in reader.iter_messages()) == report.messages
    meta = Recording(fixed).metadata()
    assert "recovery" in meta and meta["session"]["command_line"] == "pytest"


def test_a_wrong_call_is_an_error_not_a_damaged_file(session_file: Path) -> None:
    """mcap raises a bad time range as ValueError; the reader must not take it for damage."""
    rec = Recording(session_file)
    with pytest.raises(ValueError, match="before start_ns"):
        list(rec.messages(start_ns=10, end_ns=5))
    assert not rec.damaged and rec.error is None
    assert next(iter(rec.messages(["/device/telemetry"]))).topic == "/device/telemetry"


def test_csv_export_one_file_per_topic(session_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "csv"
    report = export_csv(session_file, out, ["telemetry", "/pose/truth"])
    assert set(report.files) == {"/device/telemetry", "/pose/truth"}
    with open(out / "device_telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and list(rows[0])[:4] == ["log_time_ns", "t_s", "device_time_s", "time_ms"]
    assert len(rows) == report.rows["/device/telemetry"]
    assert float(rows[-1]["device_time_s"]) == int(rows[-1]["time_ms"]) / 1000
    with open(out / "pose_truth.csv", newline="") as f:
        header = next(csv.reader(f))
    assert "pose.position.x" in header and "pose.orientation.w" in header


def test_player_replays_into_a_store_with_seek_and_step(session_file: Path) -> None:
    store = Store()
    player = Player(session_file, store=store, speed=0)
    player.run()
    total = store.telemetry.total
    assert total == Recording(session_file).info().counts["/device/telemetry"]
    mid = player.duration_s / 2
    player.seek(mid)  # backwards: the store is rebuilt up to mid
    assert 0 < store.telemetry.total < total
    assert player.position_s >= mid - 1e-6
    before = player.index
    assert player.step(5) == 5 and player.index == before + 5


def test_player_paces_at_the_requested_speed_within_a_window(session_file: Path) -> None:
    import time

    probe = Player(session_file, speed=0)
    span = probe.duration_s
    start, end = span * 0.25, span * 0.75
    player = Player(session_file, speed=4.0, start_s=start, end_s=end)
    assert player.start_s >= start and player.duration_s < end
    t0 = time.monotonic()
    player.run()
    wall = time.monotonic() - t0
    expected = (player.duration_s - player.start_s) / 4.0
    # paced, not as fast as possible: never early beyond the timer's granularity (a window of
    # a few ms at --speedup max makes a relative bound meaningless); the upper bound is loose
    # because a loaded CI machine may deschedule the player
    assert wall >= 0.9 * expected - 0.005
    assert wall < expected + 2.0
    device = Player(session_file, speed=0, clock="device")
    assert device.duration_s > span  # at --speedup max, device time ran faster than the host's


def test_default_recording_path_is_timestamped_under_logs() -> None:
    import datetime as dt

    from groundstation.recording import default_path

    path = default_path("straight", now=dt.datetime(2026, 12, 12, 8, 30, 0))
    assert str(path) == "logs/2026-12-12T08-30-00_straight.mcap"
