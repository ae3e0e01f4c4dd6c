"""Typed exceptions of the LPC2294 emulator (all derive from the package's EmulatorError)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import EmulatorError

if TYPE_CHECKING:
    from .faults import FaultReport


class ArmError(EmulatorError):
    """Base of everything the ARM emulator raises on purpose."""


class ImageError(ArmError):
    """The firmware image cannot be loaded (missing, not an ARM ELF, outside flash/RAM)."""


class ArmFault(ArmError):
    """The emulated firmware did something the chip would fault or hang on.

    ``report`` holds everything a firmware developer needs (one report per fault);
    ``str(fault)`` is its text.
    """

    def __init__(self, report: FaultReport) -> None:
        super().__init__(report.text())
        self.report = report
