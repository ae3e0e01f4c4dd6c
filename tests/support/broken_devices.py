"""Deliberately broken devices: the emulator with one SPEC rule violated each.

They prove that each conformance check can fail. Each factory takes an EmulatorConfig and returns
a Device, for ``EmulatorServer(device_factory=...)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from cobs import cobs

from firmware_emulator.device import Device
from firmware_emulator.firmware.dedup import DuplicateTable
from protocol import CrcError, FramingError, StreamDecoder, decode_frame
from protocol.framing import seal


class _NeverDuplicate(DuplicateTable):
    def __contains__(self, key: object) -> bool:
        return False  # every repeat executes again


class _CrcBlindDecoder(StreamDecoder):
    """Accepts frames whatever their CRC says."""

    def feed(self, data: bytes) -> list[Any]:
        out = []
        for item in super().feed(data):
            if isinstance(item, CrcError):
                body = cobs.decode(item.raw)[:-2]
                try:
                    item = decode_frame(seal(body)[:-1])  # the same frame, its CRC made right
                    self.stats.crc_errors -= 1
                except Exception:  # noqa: BLE001 - keep the original error
                    pass
            out.append(item)
        return out


class _LosesSync(StreamDecoder):
    """Stops decoding for good after the first framing error (start-byte parsers' failure)."""

    lost = False

    def feed(self, data: bytes) -> list[Any]:
        if self.lost:
            return []
        items = super().feed(data)
        if any(isinstance(i, FramingError) for i in items):
            self.lost = True
        return items


def executes_duplicates(config: Any) -> Device:
    dev = Device(replace(config, firmware="model"))  # breaks the Python model's internals
    dev.firmware.dedup = _NeverDuplicate()
    return dev


def ignores_crc(config: Any) -> Device:
    dev = Device(replace(config, firmware="model"))  # breaks the Python model's internals
    dev.firmware.decoder = _CrcBlindDecoder()
    return dev


def never_failsafe(config: Any) -> Device:
    dev = Device(replace(config, firmware="model"))  # breaks the Python model's internals
    dev.firmware._enter_failsafe = lambda: None  # type: ignore[method-assign]
    return dev


def loses_sync(config: Any) -> Device:
    dev = Device(replace(config, firmware="model"))  # breaks the Python model's internals
    dev.firmware.decoder = _LosesSync()
    return dev


#: name -> (factory, the conformance checks it must fail)
BROKEN: dict[str, tuple[Callable[[Any], Device], set[str]]] = {
    "executes-duplicates": (executes_duplicates, {"duplicates"}),
    "ignores-crc": (ignores_crc, {"corruption"}),
    "never-failsafe": (never_failsafe, {"failsafe"}),
    "loses-sync": (loses_sync, {"corruption"}),
}
