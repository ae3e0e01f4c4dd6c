"""The emulator's runtime: one simulated clock, the UART model, link faults, pty/TCP serving.

- :mod:`.clock` - wall-clock pacing of the simulated clock (real time, speed-up, max)
- :mod:`.lockstep` - SPEC section 7's lockstep rule for accelerated modes
- :mod:`.uart` - the 8N1 line both ways in simulated time, the 16-byte RX FIFO and its ISR
- :mod:`.outqueue` - the bounded buffer of bytes on their way to the host
- :mod:`.faults` - seeded drops, bit flips, duplicates, delay and cuts; the ``FaultyLine`` controls
- :mod:`.engine` - one servo period of device plus link (deterministic, no I/O)
- :mod:`.pty_port`, :mod:`.tcp_port` - the ports pyserial opens
- :mod:`.server` - :class:`EmulatorServer`, the clock thread tying it together
"""

from .clock import PaceClock, Speedup, parse_speedup
from .errors import (
    EmulatorRuntimeError,
    PortClosed,
    RuntimeConfigError,
    ServePortError,
    ServerStateError,
)
from .faults import FaultConfig, FaultDirection, FaultStats, FaultyLine
from .lockstep import HOST_GONE_S, LOCKSTEP_WINDOW_MS, Lockstep
from .server import Blocked, EmulatorServer
from .uart import FIFO_DEPTH, LineTiming

__all__ = [
    "FIFO_DEPTH",
    "HOST_GONE_S",
    "LOCKSTEP_WINDOW_MS",
    "Blocked",
    "EmulatorRuntimeError",
    "EmulatorServer",
    "FaultConfig",
    "FaultDirection",
    "FaultStats",
    "FaultyLine",
    "LineTiming",
    "Lockstep",
    "PaceClock",
    "PortClosed",
    "RuntimeConfigError",
    "ServePortError",
    "ServerStateError",
    "Speedup",
    "parse_speedup",
]
