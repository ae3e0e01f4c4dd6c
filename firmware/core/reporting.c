/* Periodic reporting (SPEC section 10; model: reporting.py): TELEMETRY, SIM_TRUTH, HEARTBEAT,
 * DEVICE_STATUS, MOVE_PROGRESS, IN_PROGRESS ACKs, the PARAM_VALUEs of a running PARAM_LIST
 * and the rate-limited EVENTs. */
#include "fw_string.h"

#include "fw_internal.h"

static void send_telemetry(fw_t *fw, uint8_t state, uint8_t flags)
{
    const pose_t *pose = &fw->pose;
    gp_telemetry_t m;
    memset(&m, 0, sizeof m);
    m.time_ms = fw->time_ms;
    m.yaw_mdeg = fx_sat32(gyro_acc_to_mdeg(fw->gyro.acc));
    m.yaw_rate_mdeg_s = fw->gyro.rate_mdeg_s;
    m.cmd_left_mm_s = fw->cmd_left;
    m.cmd_right_mm_s = fw->cmd_right;
    m.meas_left_mm_s = fw->meas_left;
    m.meas_right_mm_s = fw->meas_right;
    m.pid_error_mdeg = fw->has_move ? fx_sat32(fw->move.current.error_mdeg) : 0;
    m.pid_output_um_s = fw->pid_active ? fw->pid.du_um_s : 0;
    m.x_mm = fx_sat32(fx_div_round(pose->x_um, 1000));
    m.y_mm = fx_sat32(fx_div_round(pose->y_um, 1000));
    m.theta_mdeg = fx_sat32(pose->theta_mdeg);
    m.state = state;
    m.flags = flags;
    FW_SEND(fw, telemetry, TELEMETRY, &m);
}

static void send_sim_truth(fw_t *fw)
{
    board_sim_truth_t t;
    if (fw->board.sim_truth == NULL || !fw->board.sim_truth(fw->board.ctx, fw->time_ms, &t))
        return;
    gp_sim_truth_t m;
    memset(&m, 0, sizeof m);
    m.time_ms = fw->time_ms;
    m.x_um = t.x_um;
    m.y_um = t.y_um;
    m.theta_mdeg = t.theta_mdeg;
    m.yaw_rate_mdeg_s = t.yaw_rate_mdeg_s;
    m.gyro_bias_mdeg_s = t.gyro_bias_mdeg_s;
    m.left_mm_s = t.left_mm_s;
    m.right_mm_s = t.right_mm_s;
    FW_SEND(fw, sim_truth, SIM_TRUTH, &m);
}

static void send_heartbeat(fw_t *fw, uint8_t state, uint8_t flags)
{
    gp_heartbeat_t m;
    memset(&m, 0, sizeof m);
    m.time_ms = fw->time_ms;
    m.echo_time_ms = fw->host_time_ms;
    m.state = state;
    m.flags = flags;
    FW_SEND(fw, heartbeat, HEARTBEAT, &m);
}

static void send_status(fw_t *fw, uint8_t state, uint8_t flags)
{
    fw->last_status_period = fw->period_index;
    fw->has_status_sig = true;
    fw->status_state = state;
    fw->status_flags = flags;
    const gp_decoder_stats_t st = fw->decoder.stats;
    const fw_link_t *ln = &fw->link;
    gp_device_status_t m;
    memset(&m, 0, sizeof m);
    m.time_ms = fw->time_ms;
    m.state = state;
    m.flags = flags;
    m.frames_rx = ln->frames_rx;
    /* the frames sent before this one: those started and the control frames it queues behind
     * (it goes ahead of the queued bulk frames), so that frames_tx and sequence numbers agree */
    m.frames_tx = fw->tx.started + fw->tx.controls;
    m.bytes_rx = st.bytes;
    m.bytes_tx = ln->bytes_tx;
    m.crc_errors = st.crc_errors;
    m.framing_errors = st.framing_errors;
    m.length_errors = st.length_errors;
    m.unknown_ids = st.unknown_ids;
    m.version_errors = st.version_errors;
    m.seq_gaps = ln->seq_gaps;
    m.uart_overruns = ln->uart_overruns;
    m.tx_overflows = ln->tx_overflows;
    m.duplicates = ln->duplicates;
    m.failsafe_events = (uint16_t)(fw->failsafe_events > 0xFFFFu ? 0xFFFFu : fw->failsafe_events);
    m.gyro_null_counts = gyro_null_counts(&fw->gyro);
    FW_SEND(fw, device_status, DEVICE_STATUS, &m);
}

static void send_progress(fw_t *fw, uint16_t request_id, uint8_t kind, uint8_t segment,
                          uint8_t segments, uint16_t permille, int32_t distance_mm,
                          int32_t angle_mdeg)
{
    gp_move_progress_t m;
    memset(&m, 0, sizeof m);
    m.request_id = request_id;
    m.kind = kind;
    m.segment = segment;
    m.segments = segments;
    m.progress_permille = permille;
    m.distance_mm = distance_mm;
    m.angle_mdeg = angle_mdeg;
    FW_SEND(fw, move_progress, MOVE_PROGRESS, &m);
}

void fw_send_param_value(fw_t *fw, uint16_t request_id, int index)
{
    gp_param_value_t m;
    memset(&m, 0, sizeof m);
    m.request_id = request_id;
    m.param_id = gp_params[index].id;
    m.index = (uint8_t)index;
    m.count = GP_PARAM_COUNT;
    m.type = gp_params[index].type;
    m.scale_exp = gp_params[index].scale_exp;
    m.read_only = gp_params[index].read_only ? 1 : 0;
    m.value = fw_param_read(fw, index);
    m.min = gp_params[index].min;
    m.max = gp_params[index].max;
    fw_text(m.name, sizeof m.name, gp_params[index].name);
    fw_text(m.unit, sizeof m.unit, gp_params[index].unit);
    FW_SEND(fw, param_value, PARAM_VALUE, &m);
}

/* Up to two PARAM_VALUEs per period for the oldest PARAM_LIST, each (1.1) while the TX buffer
 * holds at most FW_PARAM_PACE_BYTES, then its final ACK (SPEC section 13). */
static void send_param_values(fw_t *fw)
{
    uint8_t slot = fw->job_first;
    uint16_t request_id = fw->job_request[slot];
    int index = fw->job_index[slot];
    for (int i = 0; i < FW_PARAM_VALUES_PER_PERIOD; i++) {
        if (index >= (int)GP_PARAM_COUNT || (fw->v11 && fw->tx.used > FW_PARAM_PACE_BYTES))
            break;
        fw_send_param_value(fw, request_id, index);
        index++;
    }
    fw->job_index[slot] = (uint8_t)index;
    if (index >= (int)GP_PARAM_COUNT) {
        fw->job_first = (uint8_t)((fw->job_first + 1) % FW_PARAM_JOBS);
        fw->job_count--;
        fw_ack_completed(fw, request_id, GP_MSG_PARAM_LIST);
    }
}

static bool may_event(fw_t *fw, uint16_t code, int32_t value, const char *text)
{
    if (fw->event_seen[code] && fw->period_index - fw->event_period[code] < FW_EVENT_MIN_PERIODS)
        return false;
    if (!fw_event(fw, code, GP_SEVERITY_WARNING, value, text))
        return false;
    fw->event_seen[code] = true;
    fw->event_period[code] = fw->period_index;
    return true;
}

/* Overrun, overflow and saturation EVENTs, at most one of each kind a second; an event the
 * full TX buffer dropped is retried the next period. */
static void rate_limited_events(fw_t *fw)
{
    fw_link_t *ln = &fw->link;
    if (ln->uart_overruns != fw->reported_overruns
        && may_event(fw, GP_EVENT_UART_OVERRUN, fx_sat32(ln->uart_overruns),
                     "UART RX FIFO overrun: bytes lost"))
        fw->reported_overruns = ln->uart_overruns;
    if (ln->tx_overflows != fw->reported_overflows
        && may_event(fw, GP_EVENT_TX_OVERFLOW, fx_sat32(ln->tx_overflows),
                     "TX buffer full: frames dropped"))
        fw->reported_overflows = ln->tx_overflows;
    if (fw->gyro_saturated)
        may_event(fw, GP_EVENT_GYRO_SATURATED, fw->gyro.rate_mdeg_s, "gyro output at a rail");
}

void fw_report(fw_t *fw)
{
    uint32_t k = fw->period_index;
    uint8_t state = fw_state(fw);
    uint8_t flags = fw_flags(fw);
    uint32_t tk = fw->telemetry_k;
    if (tk != 0 && k % tk == 0) {
        send_telemetry(fw, state, flags);
        if (k % (2 * tk) == 0)
            send_sim_truth(fw);
    }
    if (k % FW_HEARTBEAT_PERIODS == 0)
        send_heartbeat(fw, state, flags);
    int64_t since = (int64_t)k - fw->last_status_period;
    bool changed = !fw->has_status_sig || state != fw->status_state || flags != fw->status_flags;
    if (since >= FW_STATUS_PERIODS || (changed && since >= FW_STATUS_MIN_PERIODS))
        send_status(fw, state, flags);
    if (fw->has_move) {
        const move_t *mv = &fw->move;
        uint32_t age = k - mv->start_period;
        if (age != 0 && age % FW_PROGRESS_PERIODS == 0)
            send_progress(fw, mv->request_id, mv->kind, (uint8_t)mv->index,
                          (uint8_t)mv->segments,
                          (uint16_t)move_progress_permille(mv, fw->psi_rel, fw->s_rel),
                          fx_sat32(fx_div_round(fw->s_rel, 1000)), fx_sat32(fw->psi_rel));
        if (age != 0 && age % FW_IN_PROGRESS_PERIODS == 0)
            fw_ack(fw, mv->request_id, mv->command_id, GP_RESULT_IN_PROGRESS,
                   (uint8_t)(move_progress_permille(mv, fw->psi_rel, fw->s_rel) / 10),
                   FW_NO_FIELD, 0);
    }
    if (fw->has_cal) {
        uint32_t age = k - fw->cal.start_period;
        uint32_t pct = gyro_cal_progress_percent(&fw->cal.sums);
        if (age != 0 && age % FW_PROGRESS_PERIODS == 0)
            send_progress(fw, fw->cal.request_id, GP_MOVE_KIND_CALIBRATION, 0, 1,
                          (uint16_t)(pct * 10), 0, 0);
        if (age != 0 && age % FW_IN_PROGRESS_PERIODS == 0)
            fw_ack(fw, fw->cal.request_id, fw->cal.command_id, GP_RESULT_IN_PROGRESS,
                   (uint8_t)pct, FW_NO_FIELD, 0);
    }
    if (fw->job_count != 0)
        send_param_values(fw);
    rate_limited_events(fw);
}
