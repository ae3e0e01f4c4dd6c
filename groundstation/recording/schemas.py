"""MCAP schemas and channel names, generated from the protocol's message table.

Channels of a recording:

* ``/raw/rx``, ``/raw/tx``: every frame as it travelled, message encoding ``gyrobot-frame``: the
  COBS bytes plus the 0x00 delimiter, so feeding the messages of a channel in order to a
  :class:`protocol.StreamDecoder` re-decodes the session bit for bit (bad frames included).
* ``/device/<message>`` (received) and ``/host/<message>`` (sent), e.g. ``/device/telemetry``:
  JSON objects with exactly the message's fields as raw wire integers. Field names carry their
  units (``distance_mm``), so raw integers are unambiguous; each field's JSON-Schema description
  gives its unit, the factor to SI, its range and meaning. Enum and flag fields stay integers.
* ``/pose/odom`` (from TELEMETRY) and ``/pose/truth`` (from SIM_TRUTH, emulators only):
  ``foxglove.PoseInFrame`` in SI units, frame ``odom``, for Foxglove's 3D panel.

Times: ``log_time`` is the host receive (or send) time in ns since the Unix epoch;
``publish_time`` the device time in ns since its boot (the message's ``time_ms`` when it has
one, else the latest device time seen).
"""

from __future__ import annotations

import json
from typing import Any

from protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    Direction,
    MessageDef,
    WireField,
)
from protocol.hashing import canonical_schema

RAW_RX = "/raw/rx"
RAW_TX = "/raw/tx"
POSE_ODOM = "/pose/odom"
POSE_TRUTH = "/pose/truth"
RAW_ENCODING = "gyrobot-frame"
RAW_SCHEMA_NAME = "gyrobot.Frame"
RAW_SCHEMA_ENCODING = "gyrobot-spec"  # the schema data is the canonical message table
PROFILE = ""  # no MCAP well-known profile fits a custom serial protocol
POSE_SCHEMA_NAME = "foxglove.PoseInFrame"
ODOM_FRAME = "odom"


def topic_for(mdef: MessageDef, received: bool) -> str:
    """``/device/telemetry`` for a received TELEMETRY, ``/host/heartbeat`` for a sent one."""
    return f"/{'device' if received else 'host'}/{mdef.name.lower()}"


def _describe(f: WireField) -> str:
    parts = [f.doc.rstrip(".") + "."] if f.doc else []
    if f.unit:
        parts.append(f"Unit: {f.unit}.")
    if f.scale is not None and f.si_unit:
        parts.append(f"1 LSB = {f.scale:g} {f.si_unit}.")
    if f.enum is not None:
        names = ", ".join(f"{m.value}={m.name}" for m in f.enum)
        parts.append(f"{f.enum.__name__}: {names}.")
    if not f.is_text:
        lo, hi = f.range
        parts.append(f"Range {lo} .. {hi}.")
    parts.append(f"Wire type {f.type}.")
    return " ".join(parts)


def _field_schema(f: WireField) -> dict[str, Any]:
    if f.is_text:
        return {"type": "string", "maxLength": f.size, "description": _describe(f)}
    lo, hi = f.type_range
    return {"type": "integer", "minimum": lo, "maximum": hi, "description": _describe(f)}


def message_json_schema(mdef: MessageDef) -> dict[str, Any]:
    """The JSON Schema of one message type's JSON channel."""
    direction = {Direction.TO_DEVICE: "host to device", Direction.TO_HOST: "device to host",
                 Direction.BOTH: "both ways"}[mdef.direction]
    doc = f"{mdef.doc} (message 0x{mdef.msg_id:02X}, {direction}"
    doc += ", simulation only)" if mdef.sim_only else ")"
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"gyrobot.{mdef.name}",
        "description": doc,
        "type": "object",
        "properties": {f.name: _field_schema(f) for f in mdef.fields},
        "required": [f.name for f in mdef.fields],
        "additionalProperties": False,
    }


def schema_name(mdef: MessageDef) -> str:
    return f"gyrobot.{mdef.name}"


def message_schema_bytes(mdef: MessageDef) -> bytes:
    return json.dumps(message_json_schema(mdef), indent=1).encode("utf-8")


def raw_schema_bytes() -> bytes:
    """The raw channel's schema: how to read a message, then the canonical table (SPEC §15)."""
    head = (f"Gyrobot serial protocol {PROTOCOL_MAJOR}.{PROTOCOL_MINOR}, schema hash "
            f"0x{SCHEMA_HASH:08X}. Each message is one frame as it travelled on the wire: "
            "COBS-encoded (header version,msg_id,seq,flags,length; payload; CRC-16/CCITT-FALSE "
            "little-endian) followed by its 0x00 delimiter. Normative text: protocol/SPEC.md. "
            "Message table:\n")
    return (head + canonical_schema()).encode("utf-8")


_NUMBER = {"type": "number"}

POSE_IN_FRAME_SCHEMA: dict[str, Any] = {
    "title": POSE_SCHEMA_NAME,
    "description": "A timestamped pose for an object or reference frame in 3D space",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object", "title": "time", "description": "Timestamp of pose",
            "properties": {"sec": {"type": "integer", "minimum": 0},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
        },
        "frame_id": {"type": "string",
                     "description": "Frame of reference for pose position and orientation"},
        "pose": {
            "title": "foxglove.Pose", "description": "Pose in 3D space", "type": "object",
            "properties": {
                "position": {
                    "title": "foxglove.Vector3", "type": "object",
                    "description": "Point denoting position in 3D space",
                    "properties": {k: {**_NUMBER, "description": f"{k} coordinate length"}
                                   for k in ("x", "y", "z")},
                    "required": ["x", "y", "z"],
                },
                "orientation": {
                    "title": "foxglove.Quaternion", "type": "object",
                    "description": "Quaternion denoting orientation in 3D space",
                    "properties": {k: {**_NUMBER, "description": f"{k} value"}
                                   for k in ("x", "y", "z", "w")},
                    "required": ["x", "y", "z", "w"],
                },
            },
            "required": ["position", "orientation"],
        },
    },
    "required": ["timestamp", "frame_id", "pose"],
}


def pose_schema_bytes() -> bytes:
    return json.dumps(POSE_IN_FRAME_SCHEMA, indent=1).encode("utf-8")
