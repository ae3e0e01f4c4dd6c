"""Differential testing of the two firmwares: the Python model and the C firmware (native).

:func:`run` drives one :class:`~firmware_emulator.device.Device` through a command script,
period by period, and records what the firmware put on the host line (the bytes it queued,
drained at a fixed budget per period) and on the motor link (every wheel command and cut, with
its tick). :func:`assert_same` runs the same seed and script on ``model`` and ``native`` and,
at the first difference, names the period, the frame and the field that differ (both sides
decoded).

A script is a list of ``(period, action)``: ``bytes`` (raw host bytes: encoded frames, or
deliberately broken ones), a :class:`~protocol.Message` (encoded by the host's own
FrameEncoder, so both runs see identical bytes), or :class:`Overruns` (the UART lost bytes).
The host heartbeats every ``heartbeat_every`` periods (echoing the device time) unless
``silent`` covers that period, so failsafe can be provoked.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from protocol import FrameEncoder, Heartbeat, Message, StreamDecoder, u32
from protocol.framing import Frame


@dataclass(frozen=True)
class Overruns:
    """The UART's RX FIFO lost ``n`` bytes."""

    n: int


Action = bytes | Message | Overruns


@dataclass
class Trace:
    """What one firmware did: per period, the host-line bytes and the motor-link events."""

    firmware: str
    host: list[bytes] = field(default_factory=list)
    motor: list[list[tuple[Any, ...]]] = field(default_factory=list)
    device: Any = None
    """The device that ran (tests read its state)."""


def run(firmware: str, script: Iterable[tuple[int, Action]], periods: int, *,
        config: EmulatorConfig | None = None, drain: int = 1 << 20, heartbeat_every: int = 10,
        silent: range | None = None) -> Trace:
    """Run ``periods`` servo periods of ``script`` on ``firmware`` (see the module docstring)."""
    cfg = replace(config or EmulatorConfig(), firmware=firmware)
    return drive(Device(cfg), Trace(firmware), script, periods, tx_budget=drain,
                 heartbeat_every=heartbeat_every, silent=silent)


def drive(dev: Any, trace: Trace, script: Iterable[tuple[int, Action]], periods: int, *,
          tx_budget: int, heartbeat_every: int, silent: range | None,
          drain_periods: int = 0) -> Trace:
    """The one stepping loop of every differential harness: ``script`` into ``dev`` period by
    period, heartbeats, then ``drain_periods`` more (heartbeats only) whose host bytes are kept
    and whose motor events are not; each period's host bytes (at most ``tx_budget``) and
    motor-link events (every wheel command and cut, with its tick) go into ``trace``."""
    events: list[tuple[Any, ...]] = []
    plant = dev.plant
    command, cut = plant.command_wheels, plant.emergency_cut

    def record_command(left: int, right: int, tick: int | None = None) -> int:
        events.append(("command", tick, left, right))
        return command(left, right, tick)

    def record_cut() -> None:
        events.append(("cut", dev.tick))
        cut()

    plant.command_wheels = record_command
    plant.emergency_cut = record_cut
    by_period: dict[int, list[Action]] = {}
    for k, action in script:
        by_period.setdefault(k, []).append(action)
    enc = FrameEncoder()
    for k in range(periods + drain_periods):
        for action in by_period.get(k, ()):
            if isinstance(action, Overruns):
                dev.note_uart_overruns(action.n)
            elif isinstance(action, bytes):
                dev.receive(action)
            else:
                dev.receive(enc.encode(action))
        if heartbeat_every and k % heartbeat_every == 0 and not (silent and k in silent):
            dev.receive(enc.encode(Heartbeat(u32(dev.time_ms), 0, 0, 0)))
        dev.advance()
        trace.host.append(dev.take_tx(tx_budget))
        if k < periods:
            trace.motor.append(list(events))
        events.clear()
    trace.device = dev
    return trace


def _frames(data: bytes) -> list[Any]:
    return [item.msg if isinstance(item, Frame) else item for item in StreamDecoder().feed(data)]


def _field_diff(a: Any, b: Any, names: tuple[str, str]) -> str:
    if type(a) is not type(b) or not isinstance(a, Message):
        return f"{a!r} != {b!r}"
    for name in (f.name for f in a.DEF.fields):
        va, vb = getattr(a, name), getattr(b, name)
        if va != vb:
            return f"{a.DEF.name}.{name}: {names[0]} {va!r}, {names[1]} {vb!r}"
    return f"same fields, different bytes: {a!r}"


def first_difference(a: Trace, b: Trace) -> str | None:
    """None if the traces are identical, else where and how they first differ."""
    for k, (ha, hb, ma, mb) in enumerate(zip(a.host, b.host, a.motor, b.motor, strict=True)):
        if ha != hb:
            fa, fb = _frames(ha), _frames(hb)
            for i, (x, y) in enumerate(zip(fa, fb, strict=False)):
                if x != y:
                    names = (a.firmware, b.firmware)
                    return (f"period {k}: host line, frame {i}: {_field_diff(x, y, names)}\n"
                            f"  {a.firmware}: {x!r}\n  {b.firmware}: {y!r}")
            return (f"period {k}: host line, {len(fa)} frames ({a.firmware}) vs {len(fb)} "
                    f"({b.firmware}); first extra: {(fa + fb)[min(len(fa), len(fb))]!r}"
                    if len(fa) != len(fb) else f"period {k}: host bytes differ")
        if ma != mb:
            return f"period {k}: motor link {a.firmware} {ma} vs {b.firmware} {mb}"
    return None


def assert_same(script: Sequence[tuple[int, Action]], periods: int, **kw: Any) -> Trace:
    """Run both firmwares on the same seed and script; fail at the first difference."""
    model = run("model", script, periods, **kw)
    native = run("native", script, periods, **kw)
    diff = first_difference(model, native)
    assert diff is None, diff
    return model


def messages(trace: Trace) -> list[Message]:
    """Every message on a trace's host line, in order."""
    return [m for m in _frames(b"".join(trace.host)) if isinstance(m, Message)]
