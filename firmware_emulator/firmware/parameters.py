"""The firmware's parameter store, built from the protocol's parameter table.

Values are raw integers (``raw * 10**scale_exp`` in the parameter's unit). The derived,
read-only gains pid_a/pid_b/pid_c are computed on read from kp, ti and td (eq. 10).
"""

from __future__ import annotations

from collections.abc import Mapping

from protocol import PARAMS, PARAMS_BY_ID, PARAMS_BY_NAME, ParamDef, ResultCode

from ..errors import ConfigError
from .pid import gain_q16_to_raw, pid_gains_q16

LIVE_TUNABLE: frozenset[str] = frozenset(
    {"kp", "ti", "td", "dead_zone", "max_du", "telemetry_rate"}
)
"""Parameters that may change while a move runs (SPEC section 8, check 5)."""

SERVO_RATE_HZ = 100


def telemetry_divisor(rate_hz: int) -> int:
    """k = round(100 / rate) (half up), the TELEMETRY period in servo periods; 0: off."""
    if rate_hz <= 0:
        return 0
    return max(1, (2 * SERVO_RATE_HZ + rate_hz) // (2 * rate_hz))


def telemetry_rate_in_force(rate_hz: int) -> int:
    """The rate actually produced for a requested rate, rounded to whole Hz (0: off)."""
    k = telemetry_divisor(rate_hz)
    return 0 if k == 0 else (2 * SERVO_RATE_HZ + k) // (2 * k)


def override_def(name: str, raw: int) -> ParamDef:
    """The definition of a start value ``name=raw`` given in place of the default; ConfigError
    when there is no such parameter, it is read-only or the value is out of its range."""
    pdef = PARAMS_BY_NAME.get(name)
    if pdef is None:
        raise ConfigError(f"unknown parameter {name!r}")
    if pdef.read_only:
        raise ConfigError(f"parameter {name!r} is read-only")
    if not pdef.min <= int(raw) <= pdef.max:
        raise ConfigError(f"parameter {name}={raw} outside {pdef.min}..{pdef.max}")
    return pdef


class ParamStore:
    """Raw parameter values by name; ``set`` applies the table's access rules and ranges."""

    def __init__(self, overrides: Mapping[str, int] | None = None) -> None:
        self.values: dict[str, int] = {p.name: p.default for p in PARAMS if not p.read_only}
        for name, raw in (overrides or {}).items():
            pdef = override_def(name, raw)
            self.values[name] = self._normalise(pdef, int(raw))

    def __getitem__(self, name: str) -> int:
        return self.values[name]

    @staticmethod
    def _normalise(pdef: ParamDef, raw: int) -> int:
        if pdef.name == "telemetry_rate":
            return telemetry_rate_in_force(raw)
        return raw

    def read(self, pdef: ParamDef) -> int:
        """The raw value in force, derived ones included."""
        if pdef.read_only:
            a, b, c = pid_gains_q16(self.values["kp"], self.values["ti"], self.values["td"])
            return gain_q16_to_raw({"pid_a": a, "pid_b": b, "pid_c": c}[pdef.name])
        return self.values[pdef.name]

    def check_set(self, param_id: int, raw: int, *, moving: bool) -> tuple[ResultCode, int]:
        """Refusal (code, detail) for PARAM_SET, or (COMPLETED, 0) if it may be applied.

        Order: unknown id, read-only, out of range (detail = the violated limit), busy.
        """
        pdef = PARAMS_BY_ID.get(param_id)
        if pdef is None:
            return ResultCode.UNKNOWN_PARAM, 0
        if pdef.read_only:
            return ResultCode.READ_ONLY, 0
        if raw < pdef.min:
            return ResultCode.INVALID_ARGUMENT, pdef.min
        if raw > pdef.max:
            return ResultCode.INVALID_ARGUMENT, pdef.max
        if moving and pdef.name not in LIVE_TUNABLE:
            return ResultCode.REJECTED_BUSY, 0
        return ResultCode.COMPLETED, 0

    def set(self, name: str, raw: int) -> int:
        """Store a checked value; returns the value in force (telemetry_rate is rounded)."""
        value = self._normalise(PARAMS_BY_NAME[name], raw)
        self.values[name] = value
        return value
