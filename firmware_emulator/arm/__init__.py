"""The LPC2294 emulated at register level: the firmware's ARM image on unicorn, with the
chip's peripherals modelled from NXP UM10114 and the plant behind its pins (issue 12)."""

from .device import DEFAULT_ELF, ArmDevice
from .errors import ArmError, ArmFault, ImageError
from .faults import FaultReport

__all__ = ["DEFAULT_ELF", "ArmDevice", "ArmError", "ArmFault", "FaultReport", "ImageError"]
