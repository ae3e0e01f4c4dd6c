"""The handshake (SPEC §6) is the protocol's host session's: :mod:`protocol.host.handshake`."""

from groundstation.link.session import HOST_NAME
from protocol.host.handshake import (
    HELLO_ATTEMPTS,
    HELLO_BUDGET_S,
    HELLO_INTERVAL_S,
    Handshake,
    HandshakeAnswer,
    answer_of_version_error,
    hello,
)

__all__ = ["HELLO_ATTEMPTS", "HELLO_BUDGET_S", "HELLO_INTERVAL_S", "HOST_NAME", "Handshake",
           "HandshakeAnswer", "answer_of_version_error", "hello"]
