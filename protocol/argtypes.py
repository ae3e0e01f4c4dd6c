"""argparse types shared by both command lines (``groundstation`` and ``firmware-emulator``).

Here rather than in either CLI so that each imports it without the other's dependencies (the
ground station must not load the emulator's physics). One wording for every refusal:
``expected <what> from LO to HI UNIT, got 'TEXT'``; argparse prefixes the option's name, so the
operator reads the field, its allowed range in their units and what they typed. ``nan`` and
``inf`` are refused everywhere: no field of the protocol has room for them.

Ranges of command fields come from the message table (:func:`field_number`), so the CLI and the
wire agree on them, but in the operator's units (m/s, m, degrees) rather than the wire's.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable

from protocol.schema import Message

__all__ = [
    "ArgumentParser",
    "field_integer",
    "field_number",
    "format_number",
    "integer",
    "number",
    "parse_finite",
    "probability",
    "range_text",
    "speedup",
]


#: What argparse must read as a value, not an option: -1, -.5, -1e3, -inf, -nan. Python 3.11's
#: own pattern knows only the first two, so ``--distance -1e3`` or ``params set kp -inf`` were
#: "expected one argument" instead of a value to check.
_NEGATIVE_NUMBER = re.compile(r"^-(\d[\d_]*(\.\d*)?|\.\d+)([eE][+-]?\d+)?$|^-(inf|infinity|nan)$",
                              re.IGNORECASE)


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser, reading every negative number (``-1e3``, ``-inf``) as a value.

    The one use of argparse's private ``_negative_number_matcher`` (tests/protocol/
    test_argtypes.py fails loudly if argparse stops reading it); sub-parsers inherit the class.
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._negative_number_matcher = _NEGATIVE_NUMBER


def format_number(value: float) -> str:
    """A number as an operator writes it: 0.001, 2, 3600, 1e+06."""
    return f"{value:.6g}"


def range_text(lo: float | None, hi: float | None, unit: str = "", *,
               lo_open: bool = False) -> str:
    """``from 0.001 to 2 m/s``, ``> 0 s``, ``>= 0``, ``(finite)``: the allowed values."""
    u = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        return f"from {format_number(lo)} to {format_number(hi)}{u}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {format_number(lo)}{u}"
    if hi is not None:
        return f"<= {format_number(hi)}{u}"
    return f"(finite){u}"


def _refuse(what: str, text: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"expected {what}, got {text!r}")


def parse_finite(text: str) -> float | None:
    """``float(text)`` if it is a finite number, else ``None`` (nan, inf, not a number)."""
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def number(lo: float | None = None, hi: float | None = None, unit: str = "", *,
           lo_open: bool = False, what: str = "a number",
           words: dict[str, float] | None = None) -> Callable[[str], float]:
    """A finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); ``words`` map names
    such as ``max`` to a value returned as is."""
    words = {k.lower(): v for k, v in (words or {}).items()}
    allowed = range_text(lo, hi, unit, lo_open=lo_open)
    extra = "".join(f" or '{w}'" for w in words)

    def parse(text: str) -> float:
        key = text.strip().lower()
        if key in words:
            return words[key]
        value = parse_finite(text)
        if (value is None or (lo is not None and (value <= lo if lo_open else value < lo))
                or (hi is not None and value > hi)):
            raise _refuse(f"{what} {allowed}{extra}", text)
        return value

    parse.__name__ = what.split()[-1]  # argparse's fallback wording names the type
    return parse


def integer(lo: int | None = None, hi: int | None = None, unit: str = "", *,
            what: str = "an integer") -> Callable[[str], int]:
    """An integer in ``[lo, hi]`` (decimal, or 0x.. / 0o.. / 0b..)."""
    allowed = range_text(lo, hi, unit)

    def parse(text: str) -> int:
        try:
            value = int(text, 0)
        except ValueError:
            value = None
        if value is None or (lo is not None and value < lo) or (hi is not None and value > hi):
            raise _refuse(f"{what} {allowed}", text)
        return value

    parse.__name__ = "integer"
    return parse


def probability() -> Callable[[str], float]:
    return number(0.0, 1.0, what="a probability")


def speedup() -> Callable[[str], float | str]:
    """A positive speed-up factor, or ``max`` (as fast as the host keeps up)."""
    factor = number(0.0, None, lo_open=True, what="a speed-up factor")

    def parse(text: str) -> float | str:
        if text.strip().lower() == "max":
            return "max"
        try:
            return factor(text)
        except argparse.ArgumentTypeError:
            raise _refuse("a speed-up factor > 0 or 'max'", text) from None

    parse.__name__ = "speedup"
    return parse


def field_number(msg: type[Message], field: str, unit: str, per_lsb: float, *,
                 what: str = "a number", nonzero: bool = False) -> Callable[[str], float]:
    """A value for ``msg``'s wire ``field`` given in ``unit`` (``per_lsb`` units per LSB).

    The allowed range is the message table's, converted; a value is refused if it does not
    round into that range on the wire (0.0004 m/s is 0 mm/s), so nothing valid here is later
    refused by the encoder in wire units.
    """
    f = next((f for f in msg.DEF.fields if f.name == field), None)
    if f is None:
        raise KeyError(f"{msg.__name__} has no field {field!r}")
    raw_lo, raw_hi = f.range
    lo, hi = raw_lo * per_lsb, raw_hi * per_lsb
    allowed = range_text(lo, hi, unit) + (", not 0" if nonzero else "")

    def parse(text: str) -> float:
        value = parse_finite(text)
        raw = None if value is None else round(value / per_lsb)
        if raw is None or not raw_lo <= raw <= raw_hi or (nonzero and raw == 0):
            raise _refuse(f"{what} {allowed}", text)
        assert value is not None
        return value

    parse.__name__ = what.split()[-1]
    return parse


def field_integer(msg: type[Message], field: str, unit: str = "") -> Callable[[str], int]:
    """A count for ``msg``'s wire ``field`` (no scale), in the message table's range."""
    f = next((f for f in msg.DEF.fields if f.name == field), None)
    if f is None:
        raise KeyError(f"{msg.__name__} has no field {field!r}")
    return integer(*f.range, unit)
