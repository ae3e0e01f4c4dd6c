"""The link layer: the sans-I/O host session, transports, the threads around them, stats.

Typical use (the UI and the CLI do exactly this)::

    from groundstation.link import open_link
    with open_link(port=None, speedup="max", seed=1) as link:   # None: embedded emulator
        link.calibrate(1.0).wait(30)
        result = link.straight(2.0, 0.48).wait(120)
        rows = link.store.telemetry.latest(500)                   # numpy structured array
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from groundstation.link.commands import CommandHandle, CommandManager, CommandResult, CommandState
from groundstation.link.embedded import EmbeddedEmulator, EmbeddedTransport
from groundstation.link.link import Link, LinkListener, LinkState, QueueListener
from groundstation.link.session import HostSession
from groundstation.link.stats import LinkStats, RttSummary
from groundstation.link.transport import (
    DEFAULT_BAUD,
    MemoryTransport,
    SerialTransport,
    Transport,
)
from groundstation.store import Store


def make_transport(port: str | None = None, baud: int = DEFAULT_BAUD, *,
                   speedup: float | str = 1, seed: int = 0,
                   emulator_args: Sequence[str] = ()) -> Transport:
    """A transport for ``port`` (a path or pyserial URL), or the embedded emulator if ``None``."""
    if port is None:
        emulator = EmbeddedEmulator(speedup=speedup, seed=seed, baud=baud,
                                    extra_args=emulator_args)
        return EmbeddedTransport(emulator, baud)
    return SerialTransport(port, baud)


def open_link(port: str | None = None, baud: int = DEFAULT_BAUD, *, speedup: float | str = 1,
              seed: int = 0, emulator_args: Sequence[str] = (), store: Store | None = None,
              listeners: Iterable[LinkListener] = (), handshake: bool = True,
              **link_options: object) -> Link:
    """Open a port (or start the embedded emulator), run the handshake, start heartbeats."""
    transport = make_transport(port, baud, speedup=speedup, seed=seed,
                               emulator_args=emulator_args)
    link = Link(transport, store=store, listeners=listeners, **link_options)
    link.open(handshake=handshake)
    return link


__all__ = [
    "DEFAULT_BAUD", "CommandHandle", "CommandManager", "CommandResult", "CommandState",
    "EmbeddedEmulator", "EmbeddedTransport", "HostSession", "Link", "LinkListener", "LinkState",
    "LinkStats", "MemoryTransport", "QueueListener", "RttSummary", "SerialTransport", "Store",
    "Transport", "make_transport", "open_link",
]
