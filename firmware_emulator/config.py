"""Emulator configuration: the seed, the plant's error model, firmware parameter overrides.

:func:`add_error_model_args` and :func:`config_from_args` give every command line that builds a
device (the serving CLI and ``simulate``) the same error-model options. An option left out keeps
the hardware model's documented default (see ``firmware_emulator.hardware``).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

from protocol import PARAMS_BY_NAME, PROTOCOL_MINOR
from protocol.versions import MINORS

from .errors import ConfigError
from .firmware.core import DEFAULT_CAPABILITIES
from .firmware.parameters import override_def
from .hardware import PlantParams

TRANSPORTS = ("wire", "messages")
FIRMWARES = ("model", "native")
DEFAULT_FIRMWARE = os.environ.get("GYROBOT_FIRMWARE", "native")
"""``native`` (the default): the C firmware (firmware/core, the code the LPC2294 runs) built for
the host and loaded with ctypes; ``model``: its Python reference model (firmware_emulator/
firmware), which tests of the model's own internals ask for by name. The environment variable
GYROBOT_FIRMWARE changes the default (``GYROBOT_FIRMWARE=model make test`` runs the whole suite
on the model)."""
if DEFAULT_FIRMWARE not in FIRMWARES:
    raise ConfigError(f"GYROBOT_FIRMWARE must be one of {FIRMWARES}, not {DEFAULT_FIRMWARE!r}")


@dataclass(frozen=True)
class EmulatorConfig:
    """Everything that defines an emulated device.

    - ``seed``: the one seed of the run (plant unit, process noise, epochs);
    - ``plant``: the hardware error model (its own ``seed`` field is replaced by ``seed``);
    - ``params``: raw firmware parameter overrides by name, e.g. ``{"gyro_enabled": 0}``;
    - ``tx_buffer_bytes``: the firmware's software TX buffer (SPEC section 10);
    - ``transport``: ``"wire"`` (bytes through :meth:`Device.take_tx`) or ``"messages"``
      (message objects through :meth:`Device.drain_messages`, no encoding: in-process use);
    - ``capabilities``: DEVICE_INFO capability bits (also gate CMD_CALIBRATE / closure);
    - ``serial_number``: DEVICE_INFO serial number;
    - ``firmware``: ``"model"`` (the Python reference model) or ``"native"`` (the C firmware
      of firmware/core; with the messages transport it is fed and read through frames);
    - ``protocol_minor``: the protocol minor version the device speaks (1.0 kept to prove that
      peers of different minor versions interoperate, SPEC section 5).
    """

    seed: int = 0
    plant: PlantParams = field(default_factory=PlantParams)
    params: Mapping[str, int] = field(default_factory=dict)
    tx_buffer_bytes: int = 1024
    transport: str = "wire"
    capabilities: int = DEFAULT_CAPABILITIES
    serial_number: int = 0
    firmware: str = DEFAULT_FIRMWARE
    protocol_minor: int = PROTOCOL_MINOR

    def __post_init__(self) -> None:
        if self.protocol_minor not in MINORS:
            raise ConfigError(f"protocol_minor must be one of {MINORS}")
        if self.transport not in TRANSPORTS:
            raise ConfigError(f"transport must be one of {TRANSPORTS}, not {self.transport!r}")
        if self.firmware not in FIRMWARES:
            raise ConfigError(f"firmware must be one of {FIRMWARES}, not {self.firmware!r}")
        if self.tx_buffer_bytes < 64:
            raise ConfigError("tx_buffer_bytes must be at least 64")
        if not 0 <= self.serial_number <= 0xFFFFFFFF:
            raise ConfigError("serial_number must fit a u32")
        for name, raw in self.params.items():
            override_def(name, raw)
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))


# ---- command line --------------------------------------------------------------------------

# option -> (sub-model, field, type, help)
_ERROR_MODEL: tuple[tuple[str, str, str, type, str], ...] = (
    ("--wheel-ratio", "robot", "wheel_diameter_ratio", float,
     "E_d = D_R / D_L (UMBmark), e.g. 1.005"),
    ("--wheelbase-ratio", "robot", "wheelbase_ratio", float, "E_b = b_true / b_nominal"),
    ("--mean-diameter-ratio", "robot", "mean_diameter_ratio", float,
     "true mean wheel diameter / nominal (distance scale error)"),
    ("--load-compression-left", "robot", "load_compression_left", float,
     "relative rolling-radius loss of the left tyre under load"),
    ("--load-compression-right", "robot", "load_compression_right", float,
     "relative rolling-radius loss of the right tyre under load"),
    ("--floor-sigma", "robot", "floor_sigma", float,
     "std of the floor map's relative ground-speed change under a wheel"),
    ("--floor-length-m", "robot", "floor_length_m", float,
     "correlation length of the floor map (m)"),
    ("--friction", "robot", "friction_coefficient", float, "tyre/floor friction coefficient"),
    ("--gyro-bias-sigma-dps", "gyro", "turn_on_bias_sigma_dps", float,
     "std of the gyro's turn-on bias (deg/s; removed by calibration)"),
    ("--gyro-drift-dps", "gyro", "drift_sigma_dps", float,
     "std of the Gauss-Markov bias drift (deg/s)"),
    ("--gyro-drift-tau-s", "gyro", "drift_tau_s", float, "correlation time of the drift (s)"),
    ("--gyro-noise-density", "gyro", "noise_density_dps_rt_hz", float,
     "rate noise density (deg/s/sqrt(Hz))"),
    ("--gyro-scale-error", "gyro", "scale_factor_error", float,
     "extra fixed gyro scale-factor error on top of the unit's (0.003 = 0.3 %%)"),
    ("--gyro-sensitivity-sigma", "gyro", "sensitivity_sigma", float,
     "std of the unit's sensitivity about 12.5 mV/(deg/s), a fraction (clipped at +-10 %%)"),
    ("--warmup-c", "temperature", "warmup_c", float, "board warm-up after power-on (deg C)"),
    ("--warmup-tau-s", "temperature", "warmup_tau_s", float, "warm-up time constant (s)"),
    ("--gyro-temp-slope", "gyro", "temp_slope_dps_per_c", float,
     "gyro null temperature slope (deg/s per deg C)"),
    ("--temp-c", "temperature", "initial_c", float, "board temperature at boot (deg C)"),
    ("--temp-ramp", "temperature", "ramp_c_per_s", float, "board warm-up ramp (deg C/s)"),
    ("--adc-noise-uv", "adc", "noise_uv_rms", float, "ADC input noise (uV rms)"),
    ("--motor-tau-ms", "motor", "tau_s", float, "motor speed-loop time constant (ms)"),
    ("--motor-accel", "motor", "accel_limit_m_s2", float,
     "motor controller acceleration limit (m/s^2)"),
)
_SCALE = {"tau_s": 1e-3}  # options given in friendlier units than the field


def _dest(option: str) -> str:
    return "em_" + option.lstrip("-").replace("-", "_")


def _param_override(text: str) -> tuple[str, int]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=RAW, got {text!r}")
    if name not in PARAMS_BY_NAME:
        raise argparse.ArgumentTypeError(f"unknown parameter {name!r}")
    try:
        return name, int(value, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: {value!r} is not an integer") from None


def add_error_model_args(parser: argparse.ArgumentParser) -> None:
    """Add the error-model and device options (defaults: the hardware models' defaults)."""
    group = parser.add_argument_group("error model (defaults: the documented hardware values)")
    group.add_argument("--ideal", action="store_true", dest="em_ideal",
                       help="start from an error-free gyro, ADC and body")
    defaults = PlantParams()
    for option, model, fname, typ, text in _ERROR_MODEL:
        # show the model's own default in the option's unit, so --help documents every value
        default = getattr(getattr(defaults, model), fname) / _SCALE.get(fname, 1.0)
        group.add_argument(option, type=typ, default=None, dest=_dest(option), metavar="X",
                           help=f"{text} (default: {default:g})")
    group.add_argument("--no-slip", action="store_true", dest="em_no_slip",
                       help="no wheel slip at hard starts")
    dev = parser.add_argument_group("device")
    dev.add_argument("--no-gyro", action="store_true", dest="em_no_gyro",
                     help="gyro_enabled=0: the encoder-only baseline")
    dev.add_argument("--param", action="append", type=_param_override, default=[],
                     dest="em_params", metavar="NAME=RAW",
                     help="firmware parameter override (raw value), repeatable")
    dev.add_argument("--tx-buffer", type=int, default=None, dest="em_tx_buffer",
                     metavar="BYTES", help="firmware TX buffer size (1024)")
    if "--firmware" in parser._option_string_actions:  # noqa: SLF001 - a parser that already
        return  # offers more firmwares (the serving CLI's --firmware arm); read in config_from_args
    dev.add_argument("--firmware", choices=FIRMWARES, default=None, dest="em_firmware",
                     help="which firmware runs against the plant: 'model', the Python "
                          "reference model, or 'native', the C firmware of firmware/core (the "
                          "code the LPC2294 runs), built for this host on first use "
                          f"(default: {DEFAULT_FIRMWARE})")


def plant_from_args(args: argparse.Namespace) -> PlantParams:
    """The PlantParams the error-model options describe."""
    plant = PlantParams.ideal() if getattr(args, "em_ideal", False) else PlantParams()
    changes: dict[str, dict[str, Any]] = {}
    for option, model, fname, _typ, _text in _ERROR_MODEL:
        value = getattr(args, _dest(option), None)
        if value is not None:
            changes.setdefault(model, {})[fname] = value * _SCALE.get(fname, 1.0)
    if getattr(args, "em_no_slip", False):
        changes.setdefault("robot", {})["slip_enabled"] = False
    try:
        for model, fields in changes.items():
            plant = replace(plant, **{model: replace(getattr(plant, model), **fields)})
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return plant


def config_from_args(args: argparse.Namespace, **overrides: Any) -> EmulatorConfig:
    """An EmulatorConfig from :func:`add_error_model_args` options (plus ``seed`` and
    ``telemetry_rate`` if the parser has them); keyword arguments override fields."""
    params: dict[str, int] = dict(getattr(args, "em_params", None) or [])
    if getattr(args, "em_no_gyro", False):
        params["gyro_enabled"] = 0
    rate = getattr(args, "telemetry_rate", None)
    if rate is not None:
        params["telemetry_rate"] = int(rate)
    kw: dict[str, Any] = {"seed": int(getattr(args, "seed", 0) or 0),
                          "plant": plant_from_args(args), "params": params}
    tx = getattr(args, "em_tx_buffer", None)
    if tx is not None:
        kw["tx_buffer_bytes"] = tx
    firmware = getattr(args, "em_firmware", None) or getattr(args, "firmware", None)
    if firmware in FIRMWARES:  # (another choice, e.g. 'arm', builds its own device)
        kw["firmware"] = firmware
    kw.update(overrides)
    return EmulatorConfig(**kw)
