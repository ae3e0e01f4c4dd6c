/* Moves: a plan of segments (straight runs and turns on the spot) run one after another
 * (model: moves.py and segments.py). Angles are relative to the move's start; psi [mdeg] and
 * s [um] are int64, wheel commands are um/s (int64 until eq. 8's rounding to mm/s).
 */
#ifndef GYROBOT_MOVES_H
#define GYROBOT_MOVES_H

#include <stdbool.h>
#include <stdint.h>

#include "odometry.h"
#include "pid.h"

#define SEG_SLOWED_PERIODS 10

enum seg_kind { SEG_STRAIGHT = 0, SEG_TURN = 1 };

typedef struct segment {
    uint8_t kind;          /* enum seg_kind */
    bool done, failed, stopping;
    int32_t accel_um_s2;   /* max_accel * 1000 (<= 5e6) */
    int32_t accel_step;    /* um/s per period */
    int64_t v_um_s;        /* magnitude of the profile speed */
    int64_t error_mdeg;
    int32_t rest_wait;
    int32_t direction;     /* +1 / -1 */
    int64_t speed_um_s;
    /* straight */
    int64_t distance_um, ref_mdeg, s0_um;
    bool settling;
    /* turn */
    int64_t start_mdeg, target_mdeg, ref_udeg, tolerance_mdeg;
    int32_t lead_ms;        /* turn_lead: the feed-forward's lead (0 .. 1000 ms) */
    int32_t settle_periods; /* >= 0 once the reference reached the target */
    bool halting;
    uint32_t k;
    int64_t history[SEG_SLOWED_PERIODS];
} segment_t;

typedef struct move_settings {
    geometry_t geometry;
    int32_t max_accel_mm_s2;
    int32_t turn_tolerance_mdeg;
    int32_t turn_lead_ms;
} move_settings_t;

typedef struct move {
    uint8_t kind;          /* MoveKind */
    uint8_t state;         /* MoveState */
    uint16_t request_id;
    uint8_t command_id;
    uint32_t start_ms;
    uint32_t start_period;
    move_settings_t settings;
    fw_pid_t *pid;
    int64_t speed_um_s;
    int64_t target_mm, turn_mdeg, side_mm;
    bool closure;
    bool stop_requested;
    bool has_result;
    uint8_t result;        /* ResultCode, valid when has_result */
    uint32_t index;
    uint32_t segments_done;
    uint32_t segments;
    uint32_t sides;
    int32_t turn_sign;
    int64_t corner_mdeg;
    int64_t intended_final_mdeg;
    segment_t current;
} move_t;

/* kind: a MoveKind (GP_MOVE_KIND_STRAIGHT, _TURN or _POLYGON). */
void move_init(move_t *m, uint8_t kind, uint16_t request_id, uint8_t command_id,
               uint32_t start_ms, uint32_t start_period, fw_pid_t *pid,
               const move_settings_t *settings, int32_t speed_mm_s, int32_t distance_mm,
               int32_t angle_mdeg, uint32_t sides, uint32_t side_mm, bool closure,
               bool clockwise);
void move_request_stop(move_t *m);
/* One servo period: wheel commands in um/s in out[0] (left), out[1] (right). */
void move_step(move_t *m, int64_t psi_mdeg, int64_t s_um, bool at_rest, int64_t out[2]);
int64_t move_progress_permille(const move_t *m, int64_t psi_mdeg, int64_t s_um);

#endif /* GYROBOT_MOVES_H */
