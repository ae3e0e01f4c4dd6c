/* Gyro processing: calibration at rest, per-period rate, integrated yaw (model: gyro.py).
 *
 * ADXRS150 12.5 mV/(deg/s) read by an ADS1256 (+-5 V = +-2**23 codes): one deg/s is 2**23/400
 * counts, so the conversions are exact multiply-and-shift operations. Widths: the null in Q8
 * counts (int32: |null| < 2**23 << 8); the 100-sample period sum (int32: 100 * 2**23 < 2**31);
 * d = 256 sum - 100 null_q8 (int64); the yaw accumulator acc = sum of d (int64).
 *
 * Optional corrections (issue 15; off by default, then the arithmetic is the uncorrected one):
 * gyro_tc (micro-deg/s per K) moves the null by tc (temp - temp_cal) / 2625 Q8 counts, the
 * division a multiply by GYRO_TC_MUL = round(2**32 / 2625) and a shift (int64: |tc| <= 2**18,
 * |dT| clamped to 2**20 codes, GYRO_TC_MUL < 2**21: < 2**59); gyro_scale (ppm) multiplies d by
 * scale_q20 = round(ppm 2**20 / 1e6), set with the parameter (int64: |d| < 2**37,
 * scale_q20 < 2**21: < 2**58).
 */
#ifndef GYROBOT_GYRO_H
#define GYROBOT_GYRO_H

#include <stdbool.h>
#include <stdint.h>

#define GYRO_SAMPLES_PER_PERIOD 100
#define GYRO_NULL_FRAC_BITS 8
#define GYRO_SAT_LOW_CODE 167772
#define GYRO_SAT_HIGH_CODE 8220835
/* (counts per deg/s)**2 = 2**46 / 160000: std of the 10 ms means above 1 deg/s */
#define GYRO_CAL_VAR_LIMIT (((int64_t)1 << 46) / 160000)
#define GYRO_SCALE_SHIFT 20
#define GYRO_SCALE_ONE ((int32_t)1 << GYRO_SCALE_SHIFT)
#define GYRO_TC_MUL 1636178 /* round(2**32 / 2625) */
#define GYRO_TC_SHIFT 32
#define GYRO_TC_DT_LIMIT ((int32_t)1 << 20)

typedef struct gyro {
    bool calibrated;
    int32_t null_q8;
    int64_t acc;
    int32_t rate_mdeg_s;
    int32_t scale_q20;  /* gyro_scale in Q20 (2**20 = 1) */
    int32_t tc_udps_k;  /* gyro_tc */
    int32_t temp_cal;   /* mean TEMP code of the last calibration */
} gyro_t;

typedef struct gyro_cal {
    uint32_t periods;  /* >= 1 */
    uint32_t n;
    int64_t total;     /* 6000 periods x 2**31 < 2**44 */
    int32_t first;
    int64_t sum_m;     /* 10 ms means relative to the first, |m| < 2**24 */
    int64_t sum_m2;    /* < 6000 * 2**48 */
    int64_t temp_total; /* TEMP codes: 6000 periods x 2**23 */
} gyro_cal_t;

/* yaw [mdeg] = acc * 5 / 2**28, rounded; exact for every int64 acc (no overflow). */
int64_t gyro_acc_to_mdeg(int64_t acc);
void gyro_init(gyro_t *g);
void gyro_set_scale_ppm(gyro_t *g, int32_t ppm);
void gyro_integrate(gyro_t *g, int32_t period_sum, int32_t temp_code);
int32_t gyro_null_counts(const gyro_t *g);

void gyro_cal_init(gyro_cal_t *c, uint32_t periods);
bool gyro_cal_done(const gyro_cal_t *c);
uint32_t gyro_cal_progress_percent(const gyro_cal_t *c);
void gyro_cal_add(gyro_cal_t *c, int32_t period_sum, int32_t temp_code);
int32_t gyro_cal_temp_mean(const gyro_cal_t *c);
int64_t gyro_cal_std_mdeg_s(const gyro_cal_t *c);
bool gyro_cal_moved(const gyro_cal_t *c);
int32_t gyro_cal_null_q8(const gyro_cal_t *c);

#endif /* GYROBOT_GYRO_H */
