"""Deliberately broken devices: the emulator with one SPEC rule violated each.

They prove that each conformance check can fail. Each factory takes an EmulatorConfig and returns
a Device, for ``EmulatorServer(device_factory=...)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from cobs import cobs

import protocol as p
from firmware_emulator.device import Device
from firmware_emulator.firmware.dedup import DuplicateTable
from firmware_emulator.firmware.link import LinkCounters
from firmware_emulator.firmware.parameters import ParamStore
from firmware_emulator.firmware.txqueue import TxQueue
from protocol.framing import seal


class _NeverDuplicate(DuplicateTable):
    def __contains__(self, key: object) -> bool:
        return False  # every repeat executes again


class _CrcBlindDecoder(p.StreamDecoder):
    """Accepts frames whatever their CRC says."""

    def feed(self, data: bytes) -> list[Any]:
        out = []
        for item in super().feed(data):
            if isinstance(item, p.CrcError):
                body = cobs.decode(item.raw)[:-2]
                try:
                    item = p.decode_frame(seal(body)[:-1])  # the same frame, its CRC made right
                    self.stats.crc_errors -= 1
                except Exception:  # noqa: BLE001 - keep the original error
                    pass
            out.append(item)
        return out


class _LosesSync(p.StreamDecoder):
    """Stops decoding for good after the first framing error (start-byte parsers' failure)."""

    lost = False

    def feed(self, data: bytes) -> list[Any]:
        if self.lost:
            return []
        items = super().feed(data)
        if any(isinstance(i, p.FramingError) for i in items):
            self.lost = True
        return items


def _model(config: Any, **parts: Any) -> Device:
    """The Python model, whose internals a broken device replaces: ``parts`` are set on its
    firmware."""
    dev = Device(replace(config, firmware="model"))
    for name, value in parts.items():
        setattr(dev.firmware, name, value)
    return dev


def executes_duplicates(config: Any) -> Device:
    return _model(config, dedup=_NeverDuplicate())


def ignores_crc(config: Any) -> Device:
    return _model(config, decoder=_CrcBlindDecoder())


def never_failsafe(config: Any) -> Device:
    return _model(config, _enter_failsafe=lambda: None)


def loses_sync(config: Any) -> Device:
    return _model(config, decoder=_LosesSync())


#: name -> (factory, the conformance checks it must fail)
BROKEN: dict[str, tuple[Callable[[Any], Device], set[str]]] = {
    "executes-duplicates": (executes_duplicates, {"duplicates"}),
    "ignores-crc": (ignores_crc, {"corruption"}),
    "never-failsafe": (never_failsafe, {"failsafe"}),
    "loses-sync": (loses_sync, {"corruption"}),
}


# --- protocol 1.1 rules (issue 14): one device each that breaks a new check -------------------


class _UnknownIdsAreLosses(LinkCounters):
    """1.0's fault: an unknown id's sequence number is not recorded, so it shows as a gap."""

    def host_frame(self, seq: int | None, *, new_session: bool) -> None:
        self.frames_rx += 1
        if seq is not None:
            LinkCounters.host_seq(self, seq, new_session=new_session)

    def host_seq(self, seq: int, *, new_session: bool = False) -> None:
        pass  # called for unknown ids only (valid frames go through host_frame above)


def unknown_ids_are_losses(config: Any) -> Device:
    return _model(config, link=_UnknownIdsAreLosses())


def always_lockstep(config: Any) -> Device:
    """Advertises LOCKSTEP whatever the runtime has in force (1.0's fault at 1x)."""
    dev = _model(config)
    dev.firmware.capabilities |= int(p.Capability.LOCKSTEP)
    return dev


def late_acks(config: Any) -> Device:
    """Handles every command five servo periods after it arrived."""
    dev = _model(config)
    fw = dev.firmware
    handle = fw.handle_command
    receive = fw._receive
    waiting: list[tuple[int, Any]] = []

    def defer(msg: Any) -> None:
        waiting.append((fw.period_index + 5, msg))

    def receive_then_due() -> None:
        receive()
        due = [m for period, m in waiting if period <= fw.period_index]
        waiting[:] = [(period, m) for period, m in waiting if period > fw.period_index]
        for msg in due:
            handle(msg)

    fw.handle_command = defer
    fw._receive = receive_then_due
    return dev


class _UnpacedQueue(TxQueue):
    __slots__ = ()  # the same layout: a queue can become one

    @property
    def pending(self) -> int:
        return 0  # the PARAM_LIST pacing never sees the queue fill


def unpaced_param_list(config: Any) -> Device:
    """1.0's PARAM_LIST: no ACCEPTED first, two values per period however full the buffer."""
    dev = _model(config)
    fw = dev.firmware
    fw.tx.__class__ = _UnpacedQueue  # keeps what is queued (the boot EVENT)
    ack = fw.ack

    def no_accepted(request_id: int, command_id: int, result: Any, *args: Any,
                    **kw: Any) -> Any:
        if command_id == p.ParamList.MSG_ID and result == p.ResultCode.ACCEPTED:
            return None
        return ack(request_id, command_id, result, *args, **kw)

    fw.ack = no_accepted
    return dev


class _ForgetsResults(DuplicateTable):
    def attach(self, key: tuple[int, int], result: Any) -> None:
        pass  # 1.0's memory: only the ACK


def forgets_results(config: Any) -> Device:
    """1.0's duplicate memory: a retransmitted ended move gets only its final ACK."""
    return _model(config, dedup=_ForgetsResults())


def unknown_param_for_zero(config: Any) -> Device:
    """Answers PARAM_GET param_id 0 UNKNOWN_PARAM instead of the range check's refusal."""
    dev = _model(config)
    fw = dev.firmware
    handle = fw.handle_command

    def zero_unknown(msg: Any) -> None:
        if isinstance(msg, p.ParamGet) and msg.param_id == 0:
            fw.ack(msg.request_id, msg.MSG_ID, p.ResultCode.UNKNOWN_PARAM)
            return
        handle(msg)

    fw.handle_command = zero_unknown
    return dev


def ignores_foreign_hello(config: Any) -> Device:
    """Does not answer a HELLO framed in another major version."""
    return _model(config, _foreign_hello=lambda err: None)


class _SmallBuffer(p.StreamDecoder):
    """A receiver whose buffer holds 200 bytes: a longer frame, legal up to 255 encoded
    bytes (SPEC section 3), is dropped as oversized."""

    def feed(self, data: bytes) -> list[Any]:
        out = []
        for item in super().feed(data):
            if isinstance(item, p.Frame) and len(item.encoded) > 200:
                self.stats.length_errors += 1
                continue
            out.append(item)
        return out


def small_rx_buffer(config: Any) -> Device:
    return _model(config, decoder=_SmallBuffer())


def stale_echo(config: Any) -> Device:
    """Echoes the first host HEARTBEAT.time_ms for ever, not the latest."""
    dev = _model(config)
    fw = dev.firmware
    handle = fw._host_frame

    def keep_first(msg: Any, seq: int | None, flags: int) -> None:
        first = fw.host_time_ms
        handle(msg, seq, flags)
        if first:
            fw.host_time_ms = first

    fw._host_frame = keep_first
    return dev


def unflagged_memory(config: Any) -> Device:
    """1.0's answers from the duplicate memory: without flag RETRANSMIT."""
    dev = _model(config)
    fw = dev.firmware
    fw.resend_from_memory = fw._send
    return dev


class _BootGains(ParamStore):
    """pid_a/b/c computed once, from the values at boot: a change of kp is not followed."""

    boot: dict[str, int]

    def read(self, pdef: p.ParamDef) -> int:
        if not pdef.read_only:
            return super().read(pdef)
        values, self.values = self.values, self.boot
        try:
            return super().read(pdef)
        finally:
            self.values = values


def derived_at_boot(config: Any) -> Device:
    dev = _model(config)
    params = dev.firmware.params
    params.__class__ = _BootGains
    params.boot = dict(params.values)
    return dev


def runs_free_at_start(config: Any) -> Device:
    """Accelerated, advertising LOCKSTEP, but not held at t = 0: served at max with the
    runtime's lockstep off, it runs free before any host frame (issue 14's item 6: stale frames
    flood the line for the host that opens the port). Max, not 10x: the check fails a clock
    faster than 2x ours + 0.5 s, which a 10x device starved of CPU on a loaded machine stayed
    under (+2.4 s in 1 s at a load average of 10); at max it needs a few % of a core to pass it."""
    return always_lockstep(config)


BROKEN.update({
    "runs-free-at-start": (runs_free_at_start, {"hold-at-start"}),
    "small-rx-buffer": (small_rx_buffer, {"frame-size"}),
    "stale-echo": (stale_echo, {"heartbeat"}),
    "derived-at-boot": (derived_at_boot, {"derived-params"}),
    "unflagged-memory": (unflagged_memory, {"running-retransmission", "result-recovery"}),
    "unknown-ids-are-losses": (unknown_ids_are_losses, {"unknown-id-sequence"}),
    "late-acks": (late_acks, {"ack-deadline"}),
    "unpaced-param-list": (unpaced_param_list, {"param-list-accepted"}),
    "forgets-results": (forgets_results, {"result-recovery"}),
    "unknown-param-for-zero": (unknown_param_for_zero, {"zero-ids"}),
    "ignores-foreign-hello": (ignores_foreign_hello, {"foreign-hello"}),
    "always-lockstep": (always_lockstep, {"lockstep-advertised"}),
})

#: server options a broken device needs to show its fault (default: speedup max)
SERVER_OPTIONS: dict[str, dict[str, Any]] = {
    "always-lockstep": {"speedup": 1.0},  # at 1x the rule is off, so LOCKSTEP is a lie
    "runs-free-at-start": {"speedup": "max", "lockstep": False},  # no hold, but LOCKSTEP
}
