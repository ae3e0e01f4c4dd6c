/* Wheel odometry from encoder counts, in integers (model: odometry.py).
 *
 * Widths: counts since reset int64, path length s and pose x, y in um (int64), headings in
 * mdeg (int64: the model's yaw is unbounded; the wire saturates to int32). Products of counts
 * and per-count constants go through fx_mul_rshift_round (exact, saturated to int64).
 */
#ifndef GYROBOT_ODOMETRY_H
#define GYROBOT_ODOMETRY_H

#include <stdbool.h>
#include <stdint.h>

typedef struct geometry {
    int64_t b_um;
    int64_t um_per_count_q16;       /* pi D / N, Q16 um (< 2**34) */
    int64_t enc_mdeg_per_count_q32; /* heading per count of difference, Q32 mdeg (< 2**50) */
    int64_t turn_udeg_per_um_s_q16; /* 2 T / b, Q16 udeg per um/s (< 2**21) */
} geometry_t;

typedef struct pose {
    int64_t x_um, y_um, theta_mdeg;
} pose_t;

typedef struct odometry {
    int64_t counts_left, counts_right;
    int64_t s_um;
    bool moved;
    bool have_last;
    int32_t last_left, last_right;
} odometry_t;

void geometry_init(geometry_t *g, int32_t wheel_diameter_raw, int32_t wheelbase_raw,
                   int32_t encoder_cpr);
int64_t geometry_turn_arc_um(const geometry_t *g, int64_t udeg);
int64_t geometry_turn_step_udeg(const geometry_t *g, int64_t wheel_um_s);

void pose_reset(pose_t *p);
void pose_advance(pose_t *p, int64_t ds_um, int64_t theta_mdeg);

void odometry_init(odometry_t *o);
void odometry_reset(odometry_t *o);
int64_t odometry_update(odometry_t *o, const geometry_t *g, int32_t raw_left, int32_t raw_right);
int64_t odometry_heading_mdeg(const odometry_t *o, const geometry_t *g);
int64_t odometry_path_um(const odometry_t *o, const geometry_t *g);

#endif /* GYROBOT_ODOMETRY_H */
