/* Gyro pipeline (see gyro.h); every line mirrors firmware_emulator/firmware/gyro.py. */
#include "gyro.h"

#include "fixedpoint.h"

#define YAW_MUL 5
#define YAW_SHIFT 28
#define RATE_MUL 125
#define RATE_SHIFT 26
#define STD_MUL 3125
#define STD_SHIFT 16

int64_t gyro_acc_to_mdeg(int64_t acc)
{
    /* acc = A 2**28 + B (0 <= B < 2**28): round(acc 5 / 2**28) = 5 A + round(5 B / 2**28) */
    int64_t a = acc >> YAW_SHIFT;
    int64_t b = acc - a * ((int64_t)1 << YAW_SHIFT);
    return a * YAW_MUL + fx_rshift_round(b * YAW_MUL, YAW_SHIFT);
}

void gyro_init(gyro_t *g)
{
    g->calibrated = false;
    g->null_q8 = 0;
    g->acc = 0;
    g->rate_mdeg_s = 0;
    g->scale_q20 = GYRO_SCALE_ONE;
    g->tc_udps_k = 0;
    g->temp_cal = 0;
}

void gyro_set_scale_ppm(gyro_t *g, int32_t ppm)
{
    /* one rounding division when the parameter is set, none per period (ppm > 0) */
    g->scale_q20 = (int32_t)(((int64_t)ppm * 2 * GYRO_SCALE_ONE + 1000000) / 2000000);
}

void gyro_integrate(gyro_t *g, int32_t period_sum, int32_t temp_code)
{
    if (!g->calibrated)
        return;
    int64_t null = g->null_q8;
    if (g->tc_udps_k != 0) {
        int64_t dt = (int64_t)temp_code - g->temp_cal;
        if (dt > GYRO_TC_DT_LIMIT)
            dt = GYRO_TC_DT_LIMIT;
        else if (dt < -GYRO_TC_DT_LIMIT)
            dt = -GYRO_TC_DT_LIMIT;
        null += fx_rshift_round((int64_t)g->tc_udps_k * dt * GYRO_TC_MUL, GYRO_TC_SHIFT);
    }
    int64_t d = (int64_t)period_sum * (1 << GYRO_NULL_FRAC_BITS)
                - (int64_t)GYRO_SAMPLES_PER_PERIOD * null;
    if (g->scale_q20 != GYRO_SCALE_ONE)
        d = fx_rshift_round(d * g->scale_q20, GYRO_SCALE_SHIFT);
    g->acc += d;
    g->rate_mdeg_s = (int32_t)fx_rshift_round(d * RATE_MUL, RATE_SHIFT);
}

int32_t gyro_null_counts(const gyro_t *g)
{
    return g->calibrated ? (int32_t)fx_rshift_round(g->null_q8, GYRO_NULL_FRAC_BITS) : 0;
}

void gyro_cal_init(gyro_cal_t *c, uint32_t periods)
{
    c->periods = periods < 1 ? 1 : periods;
    c->n = 0;
    c->total = 0;
    c->first = 0;
    c->sum_m = 0;
    c->sum_m2 = 0;
    c->temp_total = 0;
}

bool gyro_cal_done(const gyro_cal_t *c)
{
    return c->n >= c->periods;
}

uint32_t gyro_cal_progress_percent(const gyro_cal_t *c)
{
    uint32_t p = c->n * 100u / c->periods;
    return p > 100u ? 100u : p;
}

void gyro_cal_add(gyro_cal_t *c, int32_t period_sum, int32_t temp_code)
{
    c->temp_total += temp_code;
    if (c->n == 0)
        c->first = period_sum;
    int64_t m = fx_floor_div((int64_t)period_sum - c->first, GYRO_SAMPLES_PER_PERIOD);
    c->n += 1;
    c->total += period_sum;
    c->sum_m += m;
    c->sum_m2 += m * m;
}

static int64_t variance(const gyro_cal_t *c)
{
    int64_t n = c->n < 1 ? 1 : (int64_t)c->n;
    int64_t mean = fx_floor_div(c->sum_m, n);
    int64_t v = fx_floor_div(c->sum_m2, n) - mean * mean;
    return v < 0 ? 0 : v;
}

int64_t gyro_cal_std_mdeg_s(const gyro_cal_t *c)
{
    return fx_rshift_round((int64_t)fx_isqrt64((uint64_t)variance(c)) * STD_MUL, STD_SHIFT);
}

bool gyro_cal_moved(const gyro_cal_t *c)
{
    return variance(c) > GYRO_CAL_VAR_LIMIT;
}

int32_t gyro_cal_temp_mean(const gyro_cal_t *c)
{
    int64_t n = c->n < 1 ? 1 : (int64_t)c->n;
    return (int32_t)fx_floor_div(2 * c->temp_total + n, 2 * n);
}

int32_t gyro_cal_null_q8(const gyro_cal_t *c)
{
    int64_t den = (int64_t)GYRO_SAMPLES_PER_PERIOD * (c->n < 1 ? 1 : (int64_t)c->n);
    return (int32_t)fx_floor_div(c->total * (2 << GYRO_NULL_FRAC_BITS) + den, den * 2);
}
