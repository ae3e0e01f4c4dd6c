"""The SPEC's clock arithmetic and timing rules, in one place for both ends of the link.

``time_ms`` is a u32 that wraps (SPEC §1): compare two times by their difference modulo 2^32,
read as "at or after" when it is below 2^31. Request ids run 1 … 65535 and wrap to 1 (§8).
The timing constants are the figures of SPEC §6-8; the device model, the emulator runtime and
the host session read them from here, so a change to the SPEC is one edit.
"""

from __future__ import annotations

U32_MASK = 0xFFFFFFFF
U32_HALF = 0x80000000
REQUEST_ID_MAX = 0xFFFF

# --- SPEC §6: handshake -----------------------------------------------------------------------
HELLO_INTERVAL_MS = 250
"""The host repeats HELLO this often until it has an answer (host clock)."""
HELLO_BUDGET_MS = 10_000
"""The ground station's default budget for the HELLOs (40 sends at the interval)."""
DEVICE_INFO_WITHIN_MS = 50
"""The device answers every HELLO within this."""

# --- SPEC §7: heartbeat, failsafe and lockstep ------------------------------------------------
HEARTBEAT_PERIOD_MS = 100
"""Both peers send a HEARTBEAT this often."""
FAILSAFE_TIMEOUT_MS = 500
"""Default of parameter 9 (failsafe_timeout): no valid host frame for this long."""
LINK_LOST_MS = 500
"""The host treats the link as lost when nothing valid arrived for this long."""
LOCKSTEP_WINDOW_MS = 100
"""An accelerated device starts no servo period later than this after the latest echo."""
LOCKSTEP_HOST_GONE_MS = 1000
"""Wall time without a valid host frame after which the lockstep window is released."""
LOCKSTEP_STEP_MS = 50
"""Host rule: a HEARTBEAT each time the device clock seen advances this much (half the
window)."""
LOCKSTEP_STALL_MS = 20
"""Host rule: repeat the HEARTBEAT this often while the device clock seen lags ours."""

# --- SPEC §8: commands ------------------------------------------------------------------------
ACK_WITHIN_MS = 10
"""The device answers each command within one servo period."""
RETRY_INTERVAL_MS = 250
"""No ACK within this: retransmit."""
MAX_RETRIES = 7
"""Retransmissions of one command at most (8 sends in all; 3 in SPEC 1.0)."""
PROBE_AFTER_MS = 1000
"""A running long command silent for this long is probed every retry interval."""
COMMAND_LOST_MS = 3000
"""A running long command silent for this long is lost."""
DUPLICATE_MEMORY = 16
"""The device remembers the last this many (request_id, command_id) pairs."""


def u32(value: int) -> int:
    """``value`` modulo 2^32: a time as it goes on the wire."""
    return value & U32_MASK


def u32_diff(later: int, earlier: int) -> int:
    """``later - earlier`` modulo 2^32 (0 … 2^32 - 1)."""
    return (later - earlier) & U32_MASK


def u32_signed(later: int, earlier: int) -> int:
    """``later - earlier`` modulo 2^32 as a signed 32-bit value (negative: went backwards)."""
    d = (later - earlier) & U32_MASK
    return d - (1 << 32) if d >= U32_HALF else d


def u32_after(later: int, earlier: int) -> bool:
    """Whether ``later`` is at or after ``earlier`` on the wrapping u32 clock."""
    return (later - earlier) & U32_MASK < U32_HALF


def next_request_id(request_id: int) -> int:
    """The id after ``request_id``: 1 … 65535, wrapping to 1 (0 is reserved; 0 gives 1)."""
    return request_id % REQUEST_ID_MAX + 1
