"""The hardware models' defaults and their documented sources, for reports.

Each hardware dataclass documents where its defaults come from in its docstring ("Sources of
the defaults:" and one bullet per field or group of fields). :func:`hardware_sources` pairs
every field's default *value from the code* with the bullet (or sentence) that names it, so a
report's table can never drift from the models.

Importing this module is cheap: the physics (:mod:`firmware_emulator.hardware`, with numpy) is
imported on the first call, so a ground-station command that never prints the table never
loads it.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from firmware_emulator.hardware import GyroParams, RobotParams, TemperatureParams


@dataclass(frozen=True)
class Source:
    model: str
    field: str
    value: Any
    source: str


def robot_defaults() -> RobotParams:
    """The body-and-floor model with its default error model."""
    from firmware_emulator.hardware import RobotParams

    return RobotParams()


def gyro_defaults() -> GyroParams:
    """The ADXRS150 model with its defaults."""
    from firmware_emulator.hardware import GyroParams

    return GyroParams()


def temperature_defaults() -> TemperatureParams:
    """The board temperature model with its defaults."""
    from firmware_emulator.hardware import TemperatureParams

    return TemperatureParams()


def _models() -> tuple[tuple[str, type], ...]:
    from firmware_emulator.hardware import (
        AdcParams,
        GyroParams,
        MotorParams,
        RobotParams,
        TemperatureParams,
        TemperatureSensorParams,
    )

    return (
        ("gyro (ADXRS150)", GyroParams),
        ("ADC (ADS1256)", AdcParams),
        ("motor controller and encoders", MotorParams),
        ("body and floor", RobotParams),
        ("board temperature", TemperatureParams),
        ("gyro temperature output", TemperatureSensorParams),
    )


def _clean(text: str) -> str:
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    text = re.sub(r":(?:class|attr|mod|func|meth):`~?\.?([^`]+)`", r"`\1`", text)
    return re.sub(r"\s+", " ", text).strip()


def _bullets(doc: str) -> list[str]:
    """The ``- `` bullets of a docstring, continuation lines joined."""
    out: list[str] = []
    current: list[str] | None = None
    for line in doc.splitlines():
        stripped = line.strip()
        if stripped.startswith("- "):
            if current is not None:
                out.append(" ".join(current))
            current = [stripped[2:]]
        elif current is not None and stripped and line.startswith((" ", "\t")):
            current.append(stripped)
        elif current is not None:
            out.append(" ".join(current))
            current = None
    if current is not None:
        out.append(" ".join(current))
    return out


def _sentences(doc: str) -> list[str]:
    return [s for s in re.split(r"(?<=[.:])\s+(?=``|[A-Z])", " ".join(doc.split())) if s]


def _source_of(name: str, bullets: list[str], sentences: list[str]) -> str:
    tag = f"``{name}``"
    for text in bullets:
        if tag in text:
            return _clean(text)
    hits = [s for s in sentences if tag in s]
    if hits:
        return _clean(" ".join(hits))
    if name == "tick_s":  # the shared clock is documented once, in the timebase module
        from firmware_emulator.hardware import timebase

        paragraphs = (inspect.getdoc(timebase) or "").split("\n\n")
        return "timebase: " + _clean(paragraphs[1] if len(paragraphs) > 1 else paragraphs[0])
    return "—"


def hardware_sources() -> list[Source]:
    """Every field of every hardware model: its default in the code and its documented source."""
    out: list[Source] = []
    for model, cls in _models():
        doc = inspect.getdoc(cls) or ""
        bullets, sentences = _bullets(doc), _sentences(doc)
        instance = cls()
        for f in dataclasses.fields(cls):
            out.append(Source(model, f.name, getattr(instance, f.name),
                              _source_of(f.name, bullets, sentences)))
    return out
