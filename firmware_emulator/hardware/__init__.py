"""Physical models of the emulated robot: pure numerics, no I/O.

One module per concept, each advancing a *block* of 100 us ticks per call (normally one 10 ms
servo period) with numpy, deterministic given its state, inputs and the random draws from a
``numpy.random.Generator`` the caller passes in:

- :mod:`.gyro` - ADXRS150 rate gyro (voltage out, 40 Hz analogue filter, bias, drift, noise)
- :mod:`.adc` - ADS1256 24-bit ADC (voltage to codes)
- :mod:`.motor` - brushless motor controller with serial-link delay and wheel encoders
- :mod:`.robot` - differential-drive body and the TRUE pose (REP-103)
- :mod:`.temperature` - board temperature
- :mod:`.streams` - random-stream splitting and slow held Gauss-Markov processes
- :mod:`.blockfilter` - exact first-order recursion over a block
- :mod:`.plant` - all of the above composed into one :class:`Plant`
"""

from .adc import Adc, AdcParams, codes_to_volts, volts_to_codes
from .blockfilter import FirstOrderBlock
from .gyro import Gyro, GyroParams
from .motor import MotorController, MotorParams
from .plant import Plant, PlantBlock, PlantParams, PlantTruth, epoch_rng
from .robot import Robot, RobotBlock, RobotParams
from .streams import HeldGaussMarkov, split_rng
from .temperature import BoardTemperature, TemperatureParams, TemperatureSensorParams
from .timebase import TICK_RATE_HZ, TICK_S, TICKS_PER_SERVO

__all__ = [
    "TICKS_PER_SERVO",
    "TICK_RATE_HZ",
    "TICK_S",
    "Adc",
    "AdcParams",
    "BoardTemperature",
    "FirstOrderBlock",
    "Gyro",
    "GyroParams",
    "HeldGaussMarkov",
    "MotorController",
    "MotorParams",
    "Plant",
    "PlantBlock",
    "PlantParams",
    "PlantTruth",
    "Robot",
    "RobotBlock",
    "RobotParams",
    "TemperatureParams",
    "TemperatureSensorParams",
    "codes_to_volts",
    "epoch_rng",
    "split_rng",
    "volts_to_codes",
]
