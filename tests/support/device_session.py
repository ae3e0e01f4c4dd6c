"""A device on the in-process message transport and its host, for the emulator's tests."""

from __future__ import annotations

from typing import Any

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.simulate import InProcessHost


def session(*, hello: bool = True, **cfg: Any) -> tuple[Device, InProcessHost]:
    """``cfg`` as EmulatorConfig's (transport ``messages`` unless given); the host has sent
    HELLO and stepped once, or, without ``hello``, neither greets nor sends heartbeats."""
    cfg.setdefault("transport", "messages")
    dev = Device(EmulatorConfig(**cfg))
    host = InProcessHost(dev, heartbeats=hello)
    if hello:
        host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
        host.step()
    return dev, host
