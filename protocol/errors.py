"""Typed errors of the protocol package.

The streaming decoder never raises these: it *yields* them next to the messages it decodes, so a
receiver can count each kind and keep going. Encoding and explicit helpers raise them.
"""

from __future__ import annotations


class ProtocolError(Exception):
    """Base of every error the protocol package reports."""

    kind = "protocol"

    def __init__(self, message: str, *, raw: bytes = b"") -> None:
        super().__init__(message)
        self.raw = raw  # the offending frame (COBS-encoded, without delimiter) when known


class FrameError(ProtocolError):
    """A received frame could not be turned into a message."""

    kind = "frame"


class FramingError(FrameError):
    """The bytes between two delimiters are not valid COBS."""

    kind = "framing"


class LengthError(FrameError):
    """A frame is shorter than a header, longer than the maximum, or disagrees with its length."""

    kind = "length"


class CrcError(FrameError):
    """The CRC-16/CCITT-FALSE trailer does not match header and payload."""

    kind = "crc"


class VersionError(FrameError):
    """A CRC-valid frame carries another protocol major version: a mismatch, not lost sync."""

    kind = "version"

    def __init__(self, message: str, *, version: int, msg_id: int, payload: bytes,
                 raw: bytes = b"") -> None:
        super().__init__(message, raw=raw)
        self.version = version
        self.msg_id = msg_id
        self.payload = payload


class UnknownMessageError(FrameError):
    """A CRC-valid frame of our major version carries a message id this table does not know."""

    kind = "unknown_id"

    def __init__(self, message: str, *, msg_id: int, raw: bytes = b"",
                 seq: int | None = None) -> None:
        super().__init__(message, raw=raw)
        self.msg_id = msg_id
        self.seq = seq  # the frame's sequence number: it passed the CRC, so it counts as seen


class EncodeError(ProtocolError):
    """A message cannot be encoded: a value does not fit its wire type, or a field is unknown."""

    kind = "encode"


class ValidationError(ProtocolError):
    """A field value lies outside the range the message table gives it."""

    kind = "validation"

    def __init__(self, message: str, *, field: str, index: int, value: object) -> None:
        super().__init__(message)
        self.field = field
        self.index = index
        self.value = value
