/* Integer helpers that need more than a line (see fixedpoint.h). */
#include "fixedpoint.h"

#include "sin_table.h"

typedef struct u128 {
    uint64_t hi;
    uint64_t lo;
} u128_t;

static u128_t mul_u64(uint64_t a, uint64_t b)
{
    uint64_t a0 = a & 0xFFFFFFFFu, a1 = a >> 32;
    uint64_t b0 = b & 0xFFFFFFFFu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFu) + (p10 & 0xFFFFFFFFu);
    u128_t r;
    r.lo = (mid << 32) | (p00 & 0xFFFFFFFFu);
    r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    return r;
}

int64_t fx_mul_rshift_round(int64_t x, int64_t y, unsigned s)
{
    int neg = (x < 0) != (y < 0);
    uint64_t ux = x < 0 ? 0u - (uint64_t)x : (uint64_t)x;
    uint64_t uy = y < 0 ? 0u - (uint64_t)y : (uint64_t)y;
    u128_t p = mul_u64(ux, uy);
    /* floor((p + h) / 2**s) for +p; for -p, floor((-p + h) / 2**s) = -floor((p + h - 1) / 2**s) */
    uint64_t h = (uint64_t)1 << (s - 1);
    uint64_t add = neg ? h - 1 : h;
    uint64_t lo = p.lo + add;
    uint64_t hi = p.hi + (lo < p.lo ? 1u : 0u);
    uint64_t q_lo = (lo >> s) | (s < 64 ? hi << (64 - s) : 0u);
    uint64_t q_hi = hi >> s;
    if (neg) {
        if (q_hi != 0 || q_lo > (uint64_t)INT64_MAX + 1u)
            return INT64_MIN;
        return q_lo == (uint64_t)INT64_MAX + 1u ? INT64_MIN : -(int64_t)q_lo;
    }
    if (q_hi != 0 || q_lo > (uint64_t)INT64_MAX)
        return INT64_MAX;
    return (int64_t)q_lo;
}

int64_t fx_muldiv_round(int64_t u, int64_t m, int64_t d)
{
    int64_t q = u / d, r = u % d;
    return q * m + (r * m + (d >> 1)) / d;
}

uint64_t fx_isqrt64(uint64_t x)
{
    uint64_t res = 0;
    uint64_t bit = (uint64_t)1 << 62;
    while (bit > x)
        bit >>= 2;
    while (bit != 0) {
        if (x >= res + bit) {
            x -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return res;
}

uint32_t fx_bam_from_angle(int64_t angle, int64_t per_turn)
{
    int64_t m = angle % per_turn;
    if (m < 0)
        m += per_turn;
    return (uint32_t)(((uint64_t)m << 32) / (uint64_t)per_turn);
}

int32_t fx_sin_bam_q30(uint32_t bam)
{
    uint32_t i = bam >> FX_SIN_FRAC_BITS;
    int64_t lo = fx_sin_q30_table[i];
    int64_t diff = (int64_t)fx_sin_q30_table[i + 1] - lo;
    return (int32_t)(lo + ((diff * (int64_t)(bam & FX_SIN_FRAC_MASK)) >> FX_SIN_FRAC_BITS));
}

void fx_sin_cos_q30(int64_t angle, int64_t per_turn, int32_t *sin_q30, int32_t *cos_q30)
{
    uint32_t bam = fx_bam_from_angle(angle, per_turn);
    *sin_q30 = fx_sin_bam_q30(bam);
    *cos_q30 = fx_sin_bam_q30(bam + 0x40000000u); /* a quarter turn on, modulo a turn */
}
