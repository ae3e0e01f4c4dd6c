/* Odometry (see odometry.h); mirrors firmware_emulator/firmware/odometry.py. */
#include "odometry.h"

#include "fixedpoint.h"

#define SERVO_PERIOD_MS 10

void geometry_init(geometry_t *g, int32_t wheel_diameter_raw, int32_t wheelbase_raw,
                   int32_t encoder_cpr)
{
    int64_t d_um = (int64_t)wheel_diameter_raw * 10; /* raw unit 0.01 mm */
    g->b_um = (int64_t)wheelbase_raw * 100;           /* raw unit 0.1 mm */
    g->um_per_count_q16 = fx_div_round(FX_PI_Q30 * d_um, (int64_t)encoder_cpr << 14);
    /* um_per_count_q16 * MDEG_PER_RAD_Q16 reaches 2**66 at the parameter limits: split it */
    g->enc_mdeg_per_count_q32 = fx_muldiv_round(g->um_per_count_q16, FX_MDEG_PER_RAD_Q16,
                                                g->b_um);
    g->turn_udeg_per_um_s_q16 = fx_div_round(2 * SERVO_PERIOD_MS * FX_MDEG_PER_RAD_Q16, g->b_um);
}

int64_t geometry_turn_arc_um(const geometry_t *g, int64_t udeg)
{
    return fx_div_round(udeg * 65536, 100 * g->turn_udeg_per_um_s_q16);
}

int64_t geometry_turn_step_udeg(const geometry_t *g, int64_t wheel_um_s)
{
    return fx_rshift_round(wheel_um_s * g->turn_udeg_per_um_s_q16, 16);
}

void pose_reset(pose_t *p)
{
    p->x_um = p->y_um = 0;
    p->theta_mdeg = 0;
}

void pose_advance(pose_t *p, int64_t ds_um, int64_t theta_mdeg)
{
    if (ds_um != 0) {
        int32_t s, c;
        /* (theta0 + theta1) in half-millidegrees: the exact midpoint */
        fx_sin_cos_q30(p->theta_mdeg + theta_mdeg, 720000, &s, &c);
        p->x_um += fx_mul_rshift_round(ds_um, c, 30);
        p->y_um += fx_mul_rshift_round(ds_um, s, 30);
    }
    p->theta_mdeg = theta_mdeg;
}

void odometry_init(odometry_t *o)
{
    o->counts_left = o->counts_right = 0;
    o->s_um = 0;
    o->moved = false;
    o->have_last = false;
    o->last_left = o->last_right = 0;
}

void odometry_reset(odometry_t *o)
{
    o->counts_left = o->counts_right = 0;
    o->s_um = 0;
}

int64_t odometry_path_um(const odometry_t *o, const geometry_t *g)
{
    return fx_mul_rshift_round(o->counts_left + o->counts_right, g->um_per_count_q16, 17);
}

int64_t odometry_update(odometry_t *o, const geometry_t *g, int32_t raw_left, int32_t raw_right)
{
    bool had = o->have_last;
    int32_t l0 = o->last_left, r0 = o->last_right;
    o->have_last = true;
    o->last_left = raw_left;
    o->last_right = raw_right;
    if (!had) {
        o->moved = false;
        return 0;
    }
    /* 32-bit hardware counters: the difference modulo 2**32 */
    int32_t dl = fx_wrap32((int64_t)raw_left - l0);
    int32_t dr = fx_wrap32((int64_t)raw_right - r0);
    o->moved = dl != 0 || dr != 0;
    if (!o->moved)
        return 0;
    o->counts_left += dl;
    o->counts_right += dr;
    int64_t s = odometry_path_um(o, g);
    int64_t ds = s - o->s_um;
    o->s_um = s;
    return ds;
}

int64_t odometry_heading_mdeg(const odometry_t *o, const geometry_t *g)
{
    return fx_mul_rshift_round(o->counts_right - o->counts_left, g->enc_mdeg_per_count_q32, 32);
}
