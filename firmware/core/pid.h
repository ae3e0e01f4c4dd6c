/* Incremental PID with a dead zone, the paper's eq. 9-16 (model: pid.py).
 *
 * e in mdeg, du in um/s, gains A, B, C in Q16 um/s per mdeg. Widths: gains saturated to int32
 * and e clamped to +-2**30 mdeg (3000 turns), so each product is below 2**61 and the sum
 * A e - B e1 + C e2 below 2**63: 64-bit products (SMULL on the ARM7), no overflow. du is
 * clamped to +-max_du (at most 1e6 um/s, an int32).
 */
#ifndef GYROBOT_PID_H
#define GYROBOT_PID_H

#include <stdbool.h>
#include <stdint.h>

#define PID_SERVO_PERIOD_MS 10
#define PID_E_LIMIT ((int64_t)1 << 30)

typedef struct fw_pid {
    int32_t a, b, c;
    int32_t dead_zone_mdeg;
    int32_t max_du_um_s;
    int32_t du_um_s;
    int32_t e1, e2;
    bool in_dead_zone;
} fw_pid_t;

/* A, B, C of eq. 10 in Q16 from kp [um/s/deg], ti [ms], td [ms] (int64: < 2**40). */
void pid_gains_q16(int32_t kp_raw, int32_t ti_ms, int32_t td_ms, int64_t out[3]);
/* A gain in Q16 as the PARAM_VALUE raw value (1e-3 mm/s/deg), saturated to int32. */
int32_t pid_gain_q16_to_raw(int64_t gain_q16);

void pid_init(fw_pid_t *p);
void pid_configure(fw_pid_t *p, int32_t kp_raw, int32_t ti_ms, int32_t td_ms,
                   int32_t dead_zone_mdeg, int32_t max_du_mm_s);
void pid_reset(fw_pid_t *p);
int32_t pid_step(fw_pid_t *p, int64_t e_mdeg);

#endif /* GYROBOT_PID_H */
