"""Differential testing of the ARM image on the emulated LPC2294 against the native build.

Both run the same C; the arm run adds the start-up code, drivers, interrupts and the chip's
timing. :func:`run_arm` drives an :class:`~firmware_emulator.arm.ArmDevice` through a script
exactly as ``differential.run`` drives a Device (same host encoder, heartbeats, periods), and
records the host-line bytes and every wheel command and cut with its tick. The host line is
compared as a stream of frames, not per period: UART0 sends at its own baud through a 16-byte
FIFO, so a frame may reach the host a period later than the native firmware's, which hands its
bytes over at once. For the same reason the two interleave control and bulk frames differently:
a control frame goes ahead of the bulk frames still queued (SPEC section 10), and on the chip
more are still queued. So the control frames are compared as one stream and the bulk frames
(TELEMETRY, SIM_TRUTH) as another, and the chip's line must still number its frames without a
gap. DEVICE_INFO's board and serial_number (the build id) differ by design, and so do
DEVICE_STATUS.bytes_tx and frames_tx, the bytes and frames the firmware has handed to its UART
so far: on the chip as the 16-byte TX FIFO empties at 115200 baud, natively all at once.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

from differential import Action, Trace, _field_diff, _frames, drive
from differential import run as run_device

from firmware_emulator.arm import ArmDevice
from firmware_emulator.config import EmulatorConfig
from protocol import DeviceInfo, DeviceStatus, Message, StreamDecoder
from protocol import Frame as ProtoFrame
from protocol.messages import BULK_MESSAGES

BY_DESIGN = ("board", "serial_number", "bytes_tx", "frames_tx")
BULK = tuple(BULK_MESSAGES)
DRAIN_PERIODS = 25
"""Enough for a full TX buffer (2048 bytes) to leave UART0 after the script."""


def run_arm(script: Iterable[tuple[int, Action]], periods: int, *,
            config: EmulatorConfig | None = None, elf: Path | None = None,
            heartbeat_every: int = 10, silent: range | None = None,
            drain: int = DRAIN_PERIODS) -> Trace:
    """``periods`` of the script, then ``drain`` more (heartbeats only) whose host bytes are
    kept and whose motor events are not: what UART0 still had to send at the script's end
    (at 115200 baud a period carries 113 bytes; the native run hands its bytes over at once)."""
    cfg = replace(config or EmulatorConfig(), firmware="model")
    return drive(ArmDevice(cfg, elf=elf), Trace("arm"), script, periods, tx_budget=1 << 20,
                 heartbeat_every=heartbeat_every, silent=silent, drain_periods=drain)


def normalise(msg: Any) -> Any:
    """``msg`` without the fields that differ by design (BY_DESIGN)."""
    if isinstance(msg, DeviceInfo):
        return msg._replace(board="", serial_number=0)
    if isinstance(msg, DeviceStatus):
        return msg._replace(bytes_tx=0, frames_tx=0)
    return msg


def by_kind(msgs: Iterable[Any]) -> tuple[list[Any], list[Any]]:
    """The control frames and the bulk frames, each in line order, normalised."""
    control: list[Any] = []
    bulk: list[Any] = []
    for m in msgs:
        (bulk if isinstance(m, BULK) else control).append(normalise(m))
    return control, bulk


def _timed_frames(trace: Trace) -> list[tuple[int, Any]]:
    """(period in which it reached the host, frame) for every frame of the host line."""
    dec = StreamDecoder()
    out = []
    for k, chunk in enumerate(trace.host):
        out += [(k, item.msg if isinstance(item, ProtoFrame) else item)
                for item in dec.feed(chunk)]
    assert dec.stats.seq_gaps == 0 and dec.stats.seq_repeats == 0, (trace.firmware, dec.stats)
    return out


def first_difference(native: Trace, arm: Trace) -> str | None:
    """None when both put the same frames on the host line (up to the BY_DESIGN fields) and
    the same wheel commands with the same ticks on the motor link; else the first difference:
    the frame (with the period each run sent it in) and field, or the motor event and its
    period."""
    tn = _timed_frames(native)
    ta = _timed_frames(arm)
    for kind, bulk in (("control", False), ("bulk", True)):
        fn = [(k, m) for k, m in tn if isinstance(m, BULK) == bulk]
        fa = [(k, m) for k, m in ta if isinstance(m, BULK) == bulk]
        # the arm run drained UART0 for a few periods more: its first len(fn) frames count
        for i, ((kn, x), (ka, y)) in enumerate(zip(fn, fa, strict=False)):
            if normalise(x) != normalise(y):
                return (f"host line, {kind} frame {i} (native period {kn}, arm period {ka}): "
                        f"{_field_diff(x, y, ('native', 'arm'))}\n"
                        f"  native: {x!r}\n  arm:    {y!r}")
        if len(fa) < len(fn):
            return f"host line: arm sent {len(fa)} {kind} frames, native {len(fn)}"
    mn = [(k, e) for k, period in enumerate(native.motor) for e in period]
    ma = [(k, e) for k, period in enumerate(arm.motor) for e in period]
    for i, ((kn, x), (ka, y)) in enumerate(zip(mn, ma, strict=False)):
        if x != y:
            return f"motor link, event {i}: native {x} in period {kn}, arm {y} in period {ka}"
    if len(mn) != len(ma):
        return f"motor link: native {len(mn)} events, arm {len(ma)}"
    return None


def assert_same_as_native(script: list[tuple[int, Action]], periods: int, *,
                          elf: Path | None = None, **kw: Any) -> tuple[Trace, Trace]:
    native = run_device("native", script, periods, **kw)
    arm = run_arm(script, periods, elf=elf, **kw)
    diff = first_difference(native, arm)
    assert diff is None, diff
    return native, arm


def arm_messages(trace: Trace) -> list[Message]:
    return [m for m in _frames(b"".join(trace.host)) if isinstance(m, Message)]
