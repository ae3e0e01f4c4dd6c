"""Integer arithmetic helpers of the firmware (the LPC2294 has no FPU).

Everything here works on Python ints but stays inside the ranges the C firmware would use
(int32 values, int64 intermediates); the docstrings say which. Tables are built once at import,
which stands for constant tables in flash.
"""

from __future__ import annotations

import math

INT32_MIN = -(1 << 31)
INT32_MAX = (1 << 31) - 1
INT16_MIN = -(1 << 15)
INT16_MAX = (1 << 15) - 1
INT64_MIN = -(1 << 63)
INT64_MAX = (1 << 63) - 1

Q16 = 16
ONE_Q16 = 1 << Q16

PI_Q30 = 3_373_259_426
"""pi * 2**30, rounded (fits uint32)."""
MDEG_PER_RAD_Q16 = 3_754_936_206
"""180000 / pi * 2**16, rounded: millidegrees per radian in Q16 (fits uint32)."""
MDEG_PER_TURN = 360_000


def rshift_round(x: int, s: int) -> int:
    """``x / 2**s`` rounded half up (an arithmetic shift with a rounding bias), s >= 1."""
    return (x + (1 << (s - 1))) >> s


def mul_rshift_round(x: int, y: int, s: int) -> int:
    """``x * y / 2**s`` rounded half up, saturated to int64: the C firmware computes the
    product exactly (128 bits from 32-bit limbs) where ``x * y`` itself would overflow int64."""
    return sat64(rshift_round(x * y, s))


def div_round(n: int, d: int) -> int:
    """``n / d`` rounded half away from zero, for ``d > 0`` (a C division with a bias)."""
    half = d >> 1
    return (n + half) // d if n >= 0 else -((half - n) // d)


def clamp(x: int, lo: int, hi: int) -> int:
    """``x`` limited to ``lo .. hi``."""
    return lo if x < lo else hi if x > hi else x


def sat32(x: int) -> int:
    """Saturate to int32."""
    return clamp(x, INT32_MIN, INT32_MAX)


def sat64(x: int) -> int:
    """Saturate to int64."""
    return clamp(x, INT64_MIN, INT64_MAX)


def sat16(x: int) -> int:
    """Saturate to int16."""
    return clamp(x, INT16_MIN, INT16_MAX)


def wrap32(x: int) -> int:
    """Two's-complement wrap to int32 (what a 32-bit counter difference gives)."""
    return ((x + (1 << 31)) & 0xFFFFFFFF) - (1 << 31)


# ---- sine table --------------------------------------------------------------------------------

_SIN_BITS = 12  # 4096 steps per turn: linear interpolation error < 3e-7
_FRAC_BITS = 32 - _SIN_BITS
_FRAC_MASK = (1 << _FRAC_BITS) - 1
_SIN_Q30: tuple[int, ...] = tuple(
    round(math.sin(2.0 * math.pi * i / (1 << _SIN_BITS)) * (1 << 30))
    for i in range((1 << _SIN_BITS) + 1)
)
_QUARTER_BAM = 1 << 30


def bam_from_mdeg(mdeg: int, per_turn: int = MDEG_PER_TURN) -> int:
    """Binary angle (a turn = 2**32) of an angle in units of 1/``per_turn`` turn (millidegrees
    by default), 0 .. 2**32 - 1."""
    return ((mdeg % per_turn) << 32) // per_turn


def sin_bam_q30(bam: int) -> int:
    """sin of a 32-bit binary angle, Q30, by table lookup and linear interpolation."""
    bam &= 0xFFFFFFFF
    i = bam >> _FRAC_BITS
    lo = _SIN_Q30[i]
    return lo + (((_SIN_Q30[i + 1] - lo) * (bam & _FRAC_MASK)) >> _FRAC_BITS)


def sin_cos_q30(angle: int, per_turn: int = MDEG_PER_TURN) -> tuple[int, int]:
    """(sin, cos) of an angle in millidegrees (or 1/``per_turn`` turns), each Q30."""
    bam = bam_from_mdeg(angle, per_turn)
    return sin_bam_q30(bam), sin_bam_q30(bam + _QUARTER_BAM)


def rotate_q30(x: int, y: int, sin_q30: int, cos_q30: int) -> tuple[int, int]:
    """Rotate the vector (x, y) by the angle whose sin/cos are given (Q30), rounded."""
    return (
        rshift_round(x * cos_q30 - y * sin_q30, 30),
        rshift_round(x * sin_q30 + y * cos_q30, 30),
    )
