"""Host heartbeats (SPEC §7) are the protocol's host session's: :mod:`protocol.host.heartbeat`."""

from protocol.host.heartbeat import (
    DEVICE_PERIOD_MS,
    HEARTBEAT_PERIOD_S,
    LOCKSTEP_STEP_MS,
    STALL_PERIOD_S,
    HeartbeatService,
)

__all__ = ["DEVICE_PERIOD_MS", "HEARTBEAT_PERIOD_S", "LOCKSTEP_STEP_MS", "STALL_PERIOD_S",
           "HeartbeatService"]
