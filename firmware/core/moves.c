/* Segments and moves (see moves.h); mirrors segments.py and moves.py line by line. */
#include "moves.h"

#include "fixedpoint.h"
#include "generated/gp_messages.h"

#define SETTLE_TIMEOUT_PERIODS 300
#define REST_TIMEOUT_PERIODS 300
#define SLOWED_FRACTION 5
#define FULL_TURN_MDEG 360000

/* MoveKind / MoveState / ResultCode values from the generated codec (protocol/enums.py) */
#define KIND_STRAIGHT GP_MOVE_KIND_STRAIGHT
#define KIND_TURN GP_MOVE_KIND_TURN
#define KIND_POLYGON GP_MOVE_KIND_POLYGON
#define STATE_STRAIGHT GP_MOVE_STATE_STRAIGHT
#define STATE_TURN GP_MOVE_STATE_TURN
#define STATE_POLYGON GP_MOVE_STATE_POLYGON
#define RESULT_COMPLETED GP_RESULT_COMPLETED
#define RESULT_ABORTED_STOP GP_RESULT_ABORTED_STOP
#define RESULT_FAILED GP_RESULT_FAILED

/* ---- segments ------------------------------------------------------------------------------ */

static void seg_common(segment_t *s, int32_t max_accel_mm_s2)
{
    s->accel_um_s2 = max_accel_mm_s2 * 1000;
    s->accel_step = max_accel_mm_s2 * 10;
    s->v_um_s = 0;
    s->done = s->failed = s->stopping = false;
    s->error_mdeg = 0;
    s->rest_wait = 0;
}

static void wait_rest(segment_t *s, bool at_rest, int64_t out[2])
{
    s->rest_wait += 1;
    if (at_rest || s->rest_wait > REST_TIMEOUT_PERIODS)
        s->done = true;
    out[0] = out[1] = 0;
}

static int64_t profile(const segment_t *s, int64_t target_um_s, int64_t remaining_um)
{
    int64_t v = s->v_um_s;
    if (s->stopping) {
        int64_t r = v - s->accel_step;
        return r < 0 ? 0 : r;
    }
    /* v >= 0: / is floor; in 32 bits when it fits (a 64-bit division costs the ARM7 ~300
     * instructions on the way to the wheel command) */
    int64_t ahead = remaining_um - (v <= (int64_t)UINT32_MAX ? (int64_t)((uint32_t)v / 100u)
                                                            : v / 100);
    int64_t v_allow = ahead > 0
        ? (int64_t)fx_isqrt64((uint64_t)(2 * (int64_t)s->accel_um_s2 * ahead)) : 0;
    int64_t r = target_um_s;
    if (v + s->accel_step < r)
        r = v + s->accel_step;
    if (v_allow < r)
        r = v_allow;
    return r;
}

static void straight_init(segment_t *s, fw_pid_t *pid, int32_t max_accel, int64_t distance_um,
                          int64_t speed_um_s, int64_t ref_mdeg, int64_t s0_um)
{
    seg_common(s, max_accel);
    s->kind = SEG_STRAIGHT;
    s->distance_um = fx_abs64(distance_um);
    s->direction = distance_um < 0 ? -1 : 1;
    s->speed_um_s = speed_um_s;
    s->ref_mdeg = ref_mdeg;
    s->s0_um = s0_um;
    s->settling = false;
    pid_reset(pid); /* eq. 12 */
}

static int64_t travelled_um(const segment_t *s, int64_t s_um)
{
    return s->direction * (s_um - s->s0_um);
}

static int64_t straight_progress(const segment_t *s, int64_t s_um)
{
    if (s->distance_um == 0)
        return 1000;
    /* a negative quotient is clamped to 0 whether floored or truncated */
    int64_t p = fx_floor_div(travelled_um(s, s_um) * 1000, s->distance_um);
    return fx_clamp(p, 0, 1000);
}

static void straight_step(segment_t *s, fw_pid_t *pid, int64_t psi, int64_t s_um, bool at_rest,
                          int64_t out[2])
{
    if (!s->settling) {
        int64_t remaining = s->distance_um - travelled_um(s, s_um);
        int64_t v = profile(s, s->speed_um_s, remaining);
        if (v <= 0 || remaining <= 0)
            s->settling = true; /* at the goal (or stopped): wheels to zero, wait for rest */
        else
            s->v_um_s = v;
    }
    if (s->settling) {
        s->v_um_s = 0;
        s->error_mdeg = s->ref_mdeg - psi;
        wait_rest(s, at_rest, out);
        return;
    }
    int64_t e = s->ref_mdeg - psi; /* eq. 13 */
    s->error_mdeg = e;
    int64_t du = pid_step(pid, e);
    int64_t v = s->direction * s->v_um_s;
    out[0] = v - du; /* eq. 8 */
    out[1] = v + du;
}

static void turn_init(segment_t *s, fw_pid_t *pid, const move_settings_t *st, int64_t start_mdeg,
                      int64_t target_mdeg, int64_t speed_um_s)
{
    seg_common(s, st->max_accel_mm_s2);
    s->kind = SEG_TURN;
    s->start_mdeg = start_mdeg;
    s->target_mdeg = target_mdeg;
    s->direction = target_mdeg < start_mdeg ? -1 : 1;
    s->speed_um_s = speed_um_s;
    s->tolerance_mdeg = st->turn_tolerance_mdeg;
    s->lead_ms = st->turn_lead_ms;
    s->ref_udeg = start_mdeg * 1000;
    s->settle_periods = -1;
    s->halting = false;
    for (int i = 0; i < SEG_SLOWED_PERIODS; i++)
        s->history[i] = start_mdeg;
    s->k = 0;
    pid_reset(pid); /* eq. 12 */
}

static int64_t turn_progress(const segment_t *s, int64_t psi)
{
    int64_t span = fx_abs64(s->target_mdeg - s->start_mdeg);
    if (span == 0)
        return 1000;
    int64_t p = fx_floor_div(s->direction * (psi - s->start_mdeg) * 1000, span);
    return fx_clamp(p, 0, 1000);
}

static void turn_halt(segment_t *s, int64_t psi, int64_t out[2])
{
    s->halting = true;
    s->error_mdeg = s->target_mdeg - psi;
    out[0] = out[1] = 0;
}

static void turn_step(segment_t *s, fw_pid_t *pid, const geometry_t *geo, int64_t psi,
                      bool at_rest, int64_t out[2])
{
    if (s->halting) {
        s->error_mdeg = s->target_mdeg - psi;
        wait_rest(s, at_rest, out);
        return;
    }
    s->k += 1;
    uint32_t slot = s->k % SEG_SLOWED_PERIODS;
    int64_t psi_before = s->history[slot];
    s->history[slot] = psi;
    int64_t ff = 0;
    if (s->settle_periods < 0) {
        int64_t target_udeg = s->target_mdeg * 1000;
        int64_t remaining_udeg = s->direction * (target_udeg - s->ref_udeg);
        int64_t v = profile(s, s->speed_um_s, geometry_turn_arc_um(geo, remaining_udeg));
        int64_t dref = geometry_turn_step_udeg(geo, v);
        if (v <= 0 || dref >= remaining_udeg) {
            s->ref_udeg = target_udeg; /* the reference has arrived */
            s->v_um_s = 0;
            if (s->stopping) {
                turn_halt(s, psi, out);
                return;
            }
            s->settle_periods = 0;
        } else {
            int64_t dv = v - s->v_um_s;
            s->v_um_s = v;
            s->ref_udeg += s->direction * dref;
            /* feed-forward du = omega b / 2 = v, led by the motor's lag (v + tau dv/dt) */
            ff = s->direction * (v + fx_div_round(dv * s->lead_ms, PID_SERVO_PERIOD_MS));
        }
    } else {
        s->settle_periods += 1;
    }
    int64_t e = fx_floor_div(s->ref_udeg + 500, 1000) - psi; /* eq. 13, moving reference */
    s->error_mdeg = e;
    if (s->settle_periods >= 0) {
        int64_t tol = s->tolerance_mdeg;
        bool slowed = SLOWED_FRACTION * fx_abs64(psi - psi_before) <= tol;
        if (fx_abs64(s->target_mdeg - psi) <= tol && slowed) {
            turn_halt(s, psi, out);
            return;
        }
        if (s->settle_periods > SETTLE_TIMEOUT_PERIODS) {
            s->failed = true;
            turn_halt(s, psi, out);
            return;
        }
    }
    int64_t du = ff + pid_step(pid, e);
    out[0] = -du; /* eq. 8 with v = 0 */
    out[1] = du;
}

static void seg_step(segment_t *s, move_t *m, int64_t psi, int64_t s_um, bool at_rest,
                     int64_t out[2])
{
    if (s->kind == SEG_STRAIGHT)
        straight_step(s, m->pid, psi, s_um, at_rest, out);
    else
        turn_step(s, m->pid, &m->settings.geometry, psi, at_rest, out);
}

/* ---- moves --------------------------------------------------------------------------------- */

static int64_t ideal_heading(const move_t *m, int64_t i)
{
    int64_t n = m->sides;
    return m->turn_sign * ((2 * i * FULL_TURN_MDEG + n) / (2 * n)); /* non-negative: / is floor */
}

static void make_segment(move_t *m, uint32_t index, int64_t psi, int64_t s_um)
{
    segment_t *s = &m->current;
    const move_settings_t *st = &m->settings;
    if (m->kind == KIND_STRAIGHT) {
        straight_init(s, m->pid, st->max_accel_mm_s2, m->target_mm * 1000, m->speed_um_s, 0,
                      s_um);
        return;
    }
    if (m->kind == KIND_TURN) {
        turn_init(s, m->pid, st, psi, m->turn_mdeg, m->speed_um_s);
        return;
    }
    uint32_t side = index / 2;
    if (index % 2 == 0) {
        int64_t ref = m->closure ? ideal_heading(m, side) : psi;
        straight_init(s, m->pid, st->max_accel_mm_s2, m->side_mm * 1000, m->speed_um_s, ref,
                      s_um);
        return;
    }
    /* closure: aim at the ideal heading (turn 360/n - dtheta_i, eq. 17); plain: 360/n on */
    int64_t target = m->closure ? ideal_heading(m, side + 1) : psi + m->corner_mdeg;
    turn_init(s, m->pid, st, psi, target, m->speed_um_s);
}

void move_init(move_t *m, uint8_t kind, uint16_t request_id, uint8_t command_id,
               uint32_t start_ms, uint32_t start_period, fw_pid_t *pid,
               const move_settings_t *settings, int32_t speed_mm_s, int32_t distance_mm,
               int32_t angle_mdeg, uint32_t sides, uint32_t side_mm, bool closure,
               bool clockwise)
{
    m->kind = kind;
    m->request_id = request_id;
    m->command_id = command_id;
    m->start_ms = start_ms;
    m->start_period = start_period;
    m->pid = pid;
    m->settings = *settings;
    m->speed_um_s = (int64_t)speed_mm_s * 1000;
    m->target_mm = distance_mm;
    m->turn_mdeg = angle_mdeg;
    m->side_mm = side_mm;
    m->closure = closure;
    m->stop_requested = false;
    m->has_result = false;
    m->result = 0;
    m->index = 0;
    m->segments_done = 0;
    if (kind == KIND_POLYGON) {
        m->state = STATE_POLYGON;
        m->segments = 2 * sides;
        m->sides = sides;
        m->turn_sign = clockwise ? -1 : 1;
        m->corner_mdeg = ideal_heading(m, 1);
        m->intended_final_mdeg = ideal_heading(m, sides);
    } else if (kind == KIND_TURN) {
        m->state = STATE_TURN;
        m->segments = 1;
        m->sides = 0;
        m->turn_sign = 1;
        m->corner_mdeg = 0;
        m->intended_final_mdeg = angle_mdeg;
    } else {
        m->state = STATE_STRAIGHT;
        m->segments = 1;
        m->sides = 0;
        m->turn_sign = 1;
        m->corner_mdeg = 0;
        m->intended_final_mdeg = 0;
    }
    make_segment(m, 0, 0, 0);
}

void move_request_stop(move_t *m)
{
    m->stop_requested = true;
    m->current.stopping = true;
}

void move_step(move_t *m, int64_t psi, int64_t s_um, bool at_rest, int64_t out[2])
{
    segment_t *seg = &m->current;
    seg_step(seg, m, psi, s_um, at_rest, out);
    if (!seg->done)
        return;
    if (seg->failed) {
        m->has_result = true;
        m->result = RESULT_FAILED;
        return;
    }
    if (m->stop_requested) {
        m->has_result = true;
        m->result = RESULT_ABORTED_STOP;
        return;
    }
    m->segments_done += 1;
    m->index += 1;
    if (m->index >= m->segments) {
        m->has_result = true;
        m->result = RESULT_COMPLETED;
        return;
    }
    make_segment(m, m->index, psi, s_um);
    seg_step(&m->current, m, psi, s_um, at_rest, out);
}

int64_t move_progress_permille(const move_t *m, int64_t psi, int64_t s_um)
{
    const segment_t *s = &m->current;
    int64_t seg = s->kind == SEG_STRAIGHT ? straight_progress(s, s_um) : turn_progress(s, psi);
    int64_t p = ((int64_t)m->index * 1000 + seg) / m->segments;
    return p > 1000 ? 1000 : p;
}
