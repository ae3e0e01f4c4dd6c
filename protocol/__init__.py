"""Protocol v1 of the gyro-stabilised robot's control module (normative text: SPEC.md).

Typical use::

    from protocol import FrameEncoder, StreamDecoder, CmdStraight
    enc = FrameEncoder()
    wire = enc.encode(CmdStraight(request_id=1, distance_mm=10_000, speed_mm_s=480))
    for item in StreamDecoder().feed(wire):
        ...  # a Frame, or a FrameError subclass to count and skip
"""

from protocol.codec import decode_payload, encode_payload, validate
from protocol.constants import (
    MAX_ENCODED,
    MAX_PAYLOAD,
    MAX_WIRE,
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
)
from protocol.crc import crc16
from protocol.enums import (
    Capability,
    EventCode,
    FrameFlags,
    MoveKind,
    MoveState,
    ParamType,
    ResultCode,
    Severity,
    StatusFlags,
)
from protocol.errors import (
    CrcError,
    EncodeError,
    FrameError,
    FramingError,
    LengthError,
    ProtocolError,
    UnknownMessageError,
    ValidationError,
    VersionError,
)
from protocol.framing import (
    DecoderStats,
    Frame,
    FrameEncoder,
    StreamDecoder,
    decode_frame,
    encode_frame,
)
from protocol.hashing import schema_hash
from protocol.messages import (
    ALL_MESSAGES,
    Ack,
    CmdCalibrate,
    CmdClearEstop,
    CmdEstop,
    CmdPolygon,
    CmdResetPose,
    CmdSetTelemetryRate,
    CmdStop,
    CmdStraight,
    CmdTurn,
    DeviceInfo,
    DeviceStatus,
    Event,
    Heartbeat,
    Hello,
    MoveProgress,
    MoveResult,
    ParamGet,
    ParamList,
    ParamSet,
    ParamValue,
    SimTruth,
    Telemetry,
)
from protocol.params import PARAMS, PARAMS_BY_ID, PARAMS_BY_NAME, ParamDef
from protocol.schema import REGISTRY, Direction, Message, MessageDef, WireField
from protocol.timing import next_request_id, u32, u32_after, u32_diff, u32_signed

SCHEMA_HASH: int = schema_hash()

__all__ = [
    "ALL_MESSAGES", "MAX_ENCODED", "MAX_PAYLOAD", "MAX_WIRE", "PARAMS", "PARAMS_BY_ID",
    "PARAMS_BY_NAME", "PROTOCOL_MAJOR", "PROTOCOL_MINOR", "REGISTRY", "SCHEMA_HASH", "Ack",
    "Capability", "CmdCalibrate", "CmdClearEstop", "CmdEstop", "CmdPolygon", "CmdResetPose",
    "CmdSetTelemetryRate", "CmdStop", "CmdStraight", "CmdTurn", "CrcError", "DecoderStats",
    "DeviceInfo", "DeviceStatus", "Direction", "EncodeError", "Event", "EventCode", "Frame",
    "FrameEncoder", "FrameError", "FrameFlags", "FramingError", "Heartbeat", "Hello",
    "LengthError", "Message", "MessageDef", "MoveKind", "MoveProgress", "MoveResult",
    "MoveState", "ParamDef", "ParamGet", "ParamList", "ParamSet", "ParamType", "ParamValue",
    "ProtocolError", "ResultCode", "Severity", "SimTruth", "StatusFlags", "StreamDecoder",
    "Telemetry", "UnknownMessageError", "ValidationError", "VersionError", "WireField",
    "crc16", "decode_frame", "decode_payload", "encode_frame", "encode_payload",
    "next_request_id", "schema_hash", "u32", "u32_after", "u32_diff", "u32_signed", "validate",
]
