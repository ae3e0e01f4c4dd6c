"""The parameter tables the report prints: the emulator's hardware models (exported by
:mod:`firmware_emulator.model_sources`, which loads the physics only when called) and the
firmware's parameter table (protocol.PARAMS), each with its default read from the code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from firmware_emulator.model_sources import Source, hardware_sources
from protocol import PARAMS

__all__ = ["FirmwareParam", "Source", "firmware_parameters", "format_value", "hardware_sources"]


@dataclass(frozen=True)
class FirmwareParam:
    name: str
    value: float
    unit: str
    doc: str


def firmware_parameters() -> list[FirmwareParam]:
    """The firmware's writable parameters with their defaults (protocol.PARAMS)."""
    return [FirmwareParam(p.name, p.to_unit(p.default), p.unit or "—", p.doc)
            for p in PARAMS if not p.read_only]


def format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
