/* Command handling (SPEC section 8; model: commands.py): duplicate suppression, the ordered
 * checks, the handlers.
 *
 * Checks, in order: (1) a remembered (request_id, command_id) is answered from memory; (2) each
 * field against its declared range (cmd_checks.c, generated from the message table), then the
 * speeds against min_speed / max_speed; (3) DENIED_ESTOP and (4) DENIED_FAILSAFE for commands
 * that would move the robot; (5) REJECTED_BUSY; (6) NOT_CALIBRATED; (7) UNSUPPORTED.
 */
#include "fw_string.h"

#include "fw_internal.h"

static bool is_move(uint8_t id)
{
    return id == GP_MSG_CMD_STRAIGHT || id == GP_MSG_CMD_TURN || id == GP_MSG_CMD_POLYGON;
}

static bool is_motion(uint8_t id)
{
    return is_move(id) || id == GP_MSG_CMD_CALIBRATE || id == GP_MSG_CMD_RESET_POSE;
}

/* The index of a move's speed_mm_s field, from the generated field descriptors. */
static int speed_index(uint8_t msg_id)
{
    const gp_msg_desc_t *d = gp_msg_desc(msg_id);
    for (int i = 0; d != NULL && i < d->field_count; i++)
        if (fw_streq(d->fields[i].name, "speed_mm_s"))
            return i;
    return -1;
}

static int32_t speed_of(uint8_t id, const gp_message_t *m)
{
    return id == GP_MSG_CMD_STRAIGHT ? m->cmd_straight.speed_mm_s
         : id == GP_MSG_CMD_TURN ? m->cmd_turn.speed_mm_s : m->cmd_polygon.speed_mm_s;
}

typedef struct refusal {
    uint8_t code, field;
    int32_t detail;
} refusal_t;

/* false: the command may run; else *r says why not */
static bool check(fw_t *fw, uint8_t id, const gp_message_t *m, refusal_t *r)
{
    r->field = FW_NO_FIELD;
    r->detail = 0;
    int64_t limit = 0;
    int bad = gp_validate(id, m, &limit);
    if (bad >= 0) {
        r->code = GP_RESULT_INVALID_ARGUMENT;
        r->field = (uint8_t)bad;
        r->detail = (int32_t)limit;
        return true;
    }
    if (is_move(id)) {
        int32_t speed = speed_of(id, m);
        int32_t lo = fw_param(fw, GP_PARAM_IDX_MIN_SPEED), hi = fw_param(fw, GP_PARAM_IDX_MAX_SPEED);
        if (speed < lo || speed > hi) {
            r->code = GP_RESULT_INVALID_ARGUMENT;
            r->field = (uint8_t)speed_index(id);
            r->detail = speed < lo ? lo : hi;
            return true;
        }
    }
    if (!is_motion(id))
        return false;
    r->code = 0;
    if (fw->estop)
        r->code = GP_RESULT_DENIED_ESTOP;
    else if (fw->failsafe)
        r->code = GP_RESULT_DENIED_FAILSAFE;
    else if (fw_moving(fw)
             || ((id == GP_MSG_CMD_CALIBRATE || id == GP_MSG_CMD_RESET_POSE) && !fw_at_rest(fw)))
        r->code = GP_RESULT_REJECTED_BUSY;
    else if (is_move(id) && fw_param(fw, GP_PARAM_IDX_GYRO_ENABLED) && !fw->gyro.calibrated)
        r->code = GP_RESULT_NOT_CALIBRATED;
    else if (id == GP_MSG_CMD_CALIBRATE && !(fw->capabilities & GP_CAP_GYRO))
        r->code = GP_RESULT_UNSUPPORTED;
    else if (id == GP_MSG_CMD_POLYGON && m->cmd_polygon.closure
             && !(fw->capabilities & GP_CAP_POLYGON_CLOSURE))
        r->code = GP_RESULT_UNSUPPORTED;
    else
        return false;
    return true;
}

/* ---- moves and calibration ----------------------------------------------------------------- */

static void start_move(fw_t *fw, uint8_t kind, uint16_t request_id, uint8_t command_id,
                       int32_t speed, int32_t distance, int32_t angle, uint32_t sides,
                       uint32_t side_mm, bool closure, bool clockwise)
{
    move_settings_t st;
    st.geometry = fw->geometry;
    st.max_accel_mm_s2 = fw_param(fw, GP_PARAM_IDX_MAX_ACCEL);
    st.turn_tolerance_mdeg = fw_param(fw, GP_PARAM_IDX_TURN_TOLERANCE);
    st.turn_lead_ms = fw_param(fw, GP_PARAM_IDX_TURN_LEAD);
    move_init(&fw->move, kind, request_id, command_id, fw->time_ms, fw->period_index, &fw->pid,
              &st, speed, distance, angle, sides, side_mm, closure, clockwise);
    fw_ack(fw, request_id, command_id, GP_RESULT_ACCEPTED, 0, FW_NO_FIELD, 0);
    fw_begin_move(fw);
}

/* ---- parameters ---------------------------------------------------------------------------- */

static void int_text(char *out, int32_t v)
{
    char tmp[12];
    int n = 0;
    uint32_t u = v < 0 ? 0u - (uint32_t)v : (uint32_t)v;
    do {
        tmp[n++] = (char)('0' + u % 10u);
        u /= 10u;
    } while (u != 0);
    if (v < 0)
        *out++ = '-';
    while (n > 0)
        *out++ = tmp[--n];
    *out = '\0';
}

static void announce_param(fw_t *fw, int index)
{
    char text[41];
    const char *name = gp_params[index].name;
    size_t n = fw_strlen(name);
    int32_t value = fw->params[index];
    memcpy(text, name, n);
    text[n++] = '=';
    int_text(&text[n], value); /* at most 16 + 1 + 11 bytes: within EVENT's 40 */
    fw_event(fw, GP_EVENT_PARAM_CHANGED, GP_SEVERITY_INFO, value, text);
}

/* Store and apply a value; returns whether the value in force changed. */
static bool apply_param(fw_t *fw, int index, int32_t raw, bool announce)
{
    int32_t old = fw->params[index];
    int32_t now = fw_param_store(fw, index, raw);
    if (now == old)
        return false;
    fw_apply_param(fw, index);
    if (announce)
        announce_param(fw, index);
    return true;
}

static void param_set(fw_t *fw, const gp_param_set_t *m)
{
    uint8_t code = GP_RESULT_COMPLETED;
    int32_t detail = 0;
    int i = fw_param_index_of_id(m->param_id);
    if (i < 0) {
        code = GP_RESULT_UNKNOWN_PARAM;
    } else if (gp_params[i].read_only) {
        code = GP_RESULT_READ_ONLY;
    } else if (m->value < gp_params[i].min) {
        code = GP_RESULT_INVALID_ARGUMENT;
        detail = gp_params[i].min;
    } else if (m->value > gp_params[i].max) {
        code = GP_RESULT_INVALID_ARGUMENT;
        detail = gp_params[i].max;
    } else if (fw_moving(fw) && !fw_param_live_tunable(i)) {
        code = GP_RESULT_REJECTED_BUSY;
    }
    if (code != GP_RESULT_COMPLETED) {
        uint8_t field = code == GP_RESULT_INVALID_ARGUMENT ? 2 : FW_NO_FIELD;
        fw_ack(fw, m->request_id, GP_MSG_PARAM_SET, code, 0, field, detail);
        return;
    }
    bool changed = apply_param(fw, i, m->value, false);
    fw_send_param_value(fw, m->request_id, i);
    fw_ack_completed(fw, m->request_id, GP_MSG_PARAM_SET);
    if (changed)
        announce_param(fw, i);
}

static void param_list(fw_t *fw, uint16_t request_id)
{
    if (fw->job_count >= FW_PARAM_JOBS) { /* bounded memory: the model refuses the same way */
        fw_ack(fw, request_id, GP_MSG_PARAM_LIST, GP_RESULT_REJECTED_BUSY, 0, FW_NO_FIELD, 0);
        return;
    }
    if (fw->v11) /* a long command: ACCEPTED now, COMPLETED after the last PARAM_VALUE */
        fw_ack(fw, request_id, GP_MSG_PARAM_LIST, GP_RESULT_ACCEPTED, 0, FW_NO_FIELD, 0);
    uint8_t slot = (uint8_t)((fw->job_first + fw->job_count) % FW_PARAM_JOBS);
    fw->job_request[slot] = request_id;
    fw->job_index[slot] = 0;
    fw->job_count++; /* ACK COMPLETED after the last PARAM_VALUE (reporting.c) */
}

/* ---- dispatch ------------------------------------------------------------------------------ */

static void run(fw_t *fw, uint8_t id, uint16_t request_id, const gp_message_t *u)
{
    switch (id) {
    case GP_MSG_CMD_STRAIGHT: {
        const gp_cmd_straight_t m = u->cmd_straight;
        start_move(fw, GP_MOVE_KIND_STRAIGHT, m.request_id, id, m.speed_mm_s, m.distance_mm, 0,
                   0, 0, false, false);
        break;
    }
    case GP_MSG_CMD_TURN: {
        const gp_cmd_turn_t m = u->cmd_turn;
        start_move(fw, GP_MOVE_KIND_TURN, m.request_id, id, m.speed_mm_s, 0, m.angle_mdeg, 0, 0,
                   false, false);
        break;
    }
    case GP_MSG_CMD_POLYGON: {
        const gp_cmd_polygon_t m = u->cmd_polygon;
        start_move(fw, GP_MOVE_KIND_POLYGON, m.request_id, id, m.speed_mm_s, 0, 0, m.sides,
                   m.side_mm, m.closure != 0, m.clockwise != 0);
        break;
    }
    case GP_MSG_CMD_CALIBRATE: {
        const gp_cmd_calibrate_t m = u->cmd_calibrate;
        fw->cal.request_id = m.request_id;
        fw->cal.command_id = id;
        fw->cal.start_ms = fw->time_ms;
        fw->cal.start_period = fw->period_index;
        gyro_cal_init(&fw->cal.sums, m.duration_ms / 10u);
        fw_ack(fw, m.request_id, id, GP_RESULT_ACCEPTED, 0, FW_NO_FIELD, 0);
        fw_begin_calibration(fw);
        break;
    }
    case GP_MSG_CMD_STOP:
        fw_ack_completed(fw, request_id, id);
        if (fw->has_move)
            move_request_stop(&fw->move); /* ends ABORTED_STOP once at rest */
        if (fw->has_cal)
            fw_finish_calibration(fw, GP_RESULT_ABORTED_STOP); /* at rest already */
        break;
    case GP_MSG_CMD_ESTOP:
        fw_latch_estop(fw);
        fw_ack_completed(fw, request_id, id);
        break;
    case GP_MSG_CMD_CLEAR_ESTOP:
        if (fw->estop) {
            fw->estop = false;
            fw_event(fw, GP_EVENT_ESTOP_CLEARED, GP_SEVERITY_INFO, 0, "emergency stop released");
        }
        fw_ack_completed(fw, request_id, id);
        break;
    case GP_MSG_CMD_RESET_POSE:
        fw_reset_pose(fw);
        fw_ack_completed(fw, request_id, id);
        break;
    case GP_MSG_CMD_SET_TELEMETRY_RATE: {
        const gp_cmd_set_telemetry_rate_t m = u->cmd_set_telemetry_rate;
        apply_param(fw, GP_PARAM_IDX_TELEMETRY_RATE, m.rate_hz, true);
        fw_ack_completed(fw, m.request_id, id);
        break;
    }
    case GP_MSG_PARAM_LIST:
        param_list(fw, request_id);
        break;
    case GP_MSG_PARAM_GET: {
        const gp_param_get_t m = u->param_get;
        int i = fw_param_index_of_id(m.param_id);
        if (i < 0) {
            fw_ack(fw, m.request_id, id, GP_RESULT_UNKNOWN_PARAM, 0, FW_NO_FIELD, 0);
            break;
        }
        fw_send_param_value(fw, m.request_id, i);
        fw_ack_completed(fw, m.request_id, id);
        break;
    }
    case GP_MSG_PARAM_SET: {
        const gp_param_set_t m = u->param_set;
        param_set(fw, &m);
        break;
    }
    default:
        break;
    }
}

void fw_handle_command(fw_t *fw, uint8_t msg_id, const uint8_t *payload, uint32_t n)
{
    if (!gp_msg_is_command(msg_id))
        return;
    gp_message_t m;
    /* missing trailing bytes read as zero, extra ones are ignored (SPEC section 4 step 9) */
    gp_decode_payload(msg_id, payload, n, &m);
    uint16_t request_id = m.cmd_stop.request_id; /* every command starts with request_id */
    const dedup_entry_t *e = dedup_find(&fw->dedup, request_id, msg_id);
    if (e != NULL) {
        fw->link.duplicates++;
        if (e->has_ack) /* none yet: a (1.0) PARAM_LIST still sending its values */
            fw_resend_from_memory(fw, e); /* a finished move's result first, then its ACK */
        return;
    }
    dedup_remember(&fw->dedup, request_id, msg_id);
    refusal_t r;
    if (check(fw, msg_id, &m, &r)) {
        fw_ack(fw, request_id, msg_id, r.code, 0, r.field, r.detail);
        return;
    }
    run(fw, msg_id, request_id, &m);
}
