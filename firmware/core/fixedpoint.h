/* Integer arithmetic of the firmware (the LPC2294 has no FPU and no divide instruction).
 *
 * The Python model (firmware_emulator/firmware/fixedpoint.py) defines every operation here;
 * these give the same results bit for bit. Widths: values int32 unless a name says otherwise,
 * intermediates int64. Right shifts of negative int64 are arithmetic (floor), as in Python:
 * C99 leaves that implementation-defined, and every compiler this code is built with (clang
 * through ziglang, gcc) defines it so. Divisions here are by constants or parameters and run
 * once per 10 ms period at most, never on the 100 us path.
 */
#ifndef GYROBOT_FIXEDPOINT_H
#define GYROBOT_FIXEDPOINT_H

#include <stdint.h>

#define FX_MDEG_PER_TURN 360000
#define FX_PI_Q30 INT64_C(3373259426)          /* pi * 2**30, rounded */
#define FX_MDEG_PER_RAD_Q16 INT64_C(3754936206) /* 180000 / pi * 2**16, rounded */

/* x / 2**s rounded half up, 1 <= s <= 62 (x + 2**(s-1) must fit int64). */
static inline int64_t fx_rshift_round(int64_t x, unsigned s)
{
    return (x + ((int64_t)1 << (s - 1))) >> s;
}

/* n / d rounded half away from zero, d > 0. */
static inline int64_t fx_div_round(int64_t n, int64_t d)
{
    int64_t half = d >> 1;
    /* The same quotient in 32 bits when it fits: the ARM7 has no divide instruction, and
     * compiler-rt's 64-bit division costs about 300 instructions to its 32-bit one's 50
     * (on the path to the wheel command, firmware/README.md "Interrupts"). */
    if (d > 0 && d <= (int64_t)UINT32_MAX) {
        if (n >= 0 && n <= (int64_t)UINT32_MAX - half)
            return (int64_t)((uint32_t)(n + half) / (uint32_t)d);
        if (n < 0 && n >= half - (int64_t)UINT32_MAX)
            return -(int64_t)((uint32_t)(half - n) / (uint32_t)d);
    }
    return n >= 0 ? (n + half) / d : -((half - n) / d);
}

/* floor(n / d), d > 0: Python's n // d (C's / truncates towards zero). */
static inline int64_t fx_floor_div(int64_t n, int64_t d)
{
    int64_t q = n / d;
    return (n % d < 0) ? q - 1 : q;
}

static inline int64_t fx_clamp(int64_t x, int64_t lo, int64_t hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

static inline int32_t fx_sat32(int64_t x)
{
    return (int32_t)fx_clamp(x, INT32_MIN, INT32_MAX);
}

static inline int16_t fx_sat16(int64_t x)
{
    return (int16_t)fx_clamp(x, INT16_MIN, INT16_MAX);
}

static inline int64_t fx_abs64(int64_t x)
{
    return x < 0 ? -x : x;
}

/* Two's-complement wrap to int32 (a 32-bit hardware counter's difference), without relying on
 * an implementation-defined conversion. */
static inline int32_t fx_wrap32(int64_t x)
{
    uint32_t u = (uint32_t)((uint64_t)x & 0xFFFFFFFFu);
    return u >= 0x80000000u ? (int32_t)(u - 0x80000000u) - INT32_MAX - 1 : (int32_t)u;
}

/* round_half_up(x * y / 2**s), 1 <= s <= 63, computed exactly (a 128-bit product from 32-bit
 * limbs) and saturated to int64: the model's mul_rshift_round(). */
int64_t fx_mul_rshift_round(int64_t x, int64_t y, unsigned s);

/* round_half_away(u * m / d) for u >= 0, m >= 0, d > 0 with m * (d - 1) + d / 2 < 2**63: exact
 * even where u * m would overflow (u = q d + r, so u m = q m d + r m). */
int64_t fx_muldiv_round(int64_t u, int64_t m, int64_t d);

/* floor(sqrt(x)): Python's math.isqrt on a non-negative int64 (bit by bit, no division). */
uint64_t fx_isqrt64(uint64_t x);

/* Binary angle (a turn = 2**32) of angle / per_turn turns; per_turn > 0. */
uint32_t fx_bam_from_angle(int64_t angle, int64_t per_turn);

/* sin of a binary angle in Q30 by table and linear interpolation (sin_table.c). */
int32_t fx_sin_bam_q30(uint32_t bam);

/* (sin, cos) of angle / per_turn turns, Q30. */
void fx_sin_cos_q30(int64_t angle, int64_t per_turn, int32_t *sin_q30, int32_t *cos_q30);

#endif /* GYROBOT_FIXEDPOINT_H */
