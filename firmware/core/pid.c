/* The heading controller (see pid.h); mirrors firmware_emulator/firmware/pid.py. */
#include "pid.h"

#include "fixedpoint.h"

void pid_gains_q16(int32_t kp_raw, int32_t ti_ms, int32_t td_ms, int64_t out[3])
{
    int64_t num = (int64_t)kp_raw * 65536;
    int64_t p = fx_div_round(num, 1000);
    int64_t i = ti_ms > 0 ? fx_div_round(num * PID_SERVO_PERIOD_MS, (int64_t)1000 * ti_ms) : 0;
    int64_t d = fx_div_round(num * td_ms, (int64_t)1000 * PID_SERVO_PERIOD_MS);
    out[0] = p + i + d;
    out[1] = p + 2 * d;
    out[2] = d;
}

int32_t pid_gain_q16_to_raw(int64_t gain_q16)
{
    return fx_sat32(fx_div_round(gain_q16 * 1000, 65536));
}

void pid_init(fw_pid_t *p)
{
    p->a = p->b = p->c = 0;
    p->dead_zone_mdeg = 0;
    p->max_du_um_s = 0;
    p->du_um_s = 0;
    p->e1 = p->e2 = 0;
    p->in_dead_zone = false;
}

void pid_configure(fw_pid_t *p, int32_t kp_raw, int32_t ti_ms, int32_t td_ms,
                   int32_t dead_zone_mdeg, int32_t max_du_mm_s)
{
    int64_t g[3];
    pid_gains_q16(kp_raw, ti_ms, td_ms, g);
    p->a = fx_sat32(g[0]);
    p->b = fx_sat32(g[1]);
    p->c = fx_sat32(g[2]);
    p->dead_zone_mdeg = dead_zone_mdeg;
    p->max_du_um_s = max_du_mm_s * 1000;
    p->du_um_s = (int32_t)fx_clamp(p->du_um_s, -p->max_du_um_s, p->max_du_um_s);
}

void pid_reset(fw_pid_t *p)
{
    p->e1 = p->e2 = 0;
    p->du_um_s = 0;
    p->in_dead_zone = false;
}

int32_t pid_step(fw_pid_t *p, int64_t e_mdeg)
{
    int32_t e = (int32_t)fx_clamp(e_mdeg, -PID_E_LIMIT, PID_E_LIMIT);
    if (-p->dead_zone_mdeg <= e && e <= p->dead_zone_mdeg) {
        p->in_dead_zone = true; /* eq. 14 not applied: du(k) = du(k-1) */
    } else {
        p->in_dead_zone = false;
        int64_t inc = fx_rshift_round((int64_t)p->a * e - (int64_t)p->b * p->e1
                                      + (int64_t)p->c * p->e2, 16); /* eq. 11 */
        int64_t du = (int64_t)p->du_um_s + inc;
        p->du_um_s = (int32_t)fx_clamp(du, -p->max_du_um_s, p->max_du_um_s);
    }
    p->e2 = p->e1; /* eq. 15 */
    p->e1 = e;     /* eq. 16 */
    return p->du_um_s;
}
