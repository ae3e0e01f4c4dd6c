/* The servo period and the link: the C port of firmware_emulator/firmware/core.py.
 *
 * Per servo period (fw_period), in this order, as the model: sense (the period that just
 * ended: gyro sum, yaw, encoders, odometry), receive (every host frame that arrived since the
 * last period), failsafe, control (the running move or calibration, eq. 8 wheel commands),
 * report (reporting.c). Command handling is in commands.c.
 */
#include "fw.h"

#include "fw_string.h"

#include "fw_internal.h"
#include "versions.h"

/* the host frames the core keeps whole (see FW_RX_PAYLOAD_MAX) */
FW_STATIC_ASSERT(GP_HELLO_SIZE <= FW_RX_PAYLOAD_MAX && GP_HEARTBEAT_SIZE <= FW_RX_PAYLOAD_MAX,
                 rx_payload_fits);

/* ---- parameters ---------------------------------------------------------------------------- */

static void make_geometry(fw_t *fw)
{
    geometry_init(&fw->geometry, fw_param(fw, GP_PARAM_IDX_WHEEL_DIAMETER), fw_param(fw, GP_PARAM_IDX_WHEELBASE),
                  fw_param(fw, GP_PARAM_IDX_ENCODER_CPR));
}

static void configure_pid(fw_t *fw)
{
    pid_configure(&fw->pid, fw_param(fw, GP_PARAM_IDX_KP), fw_param(fw, GP_PARAM_IDX_TI), fw_param(fw, GP_PARAM_IDX_TD),
                  fw_param(fw, GP_PARAM_IDX_DEAD_ZONE), fw_param(fw, GP_PARAM_IDX_MAX_DU));
}

void fw_apply_param(fw_t *fw, int index)
{
    if (fw_param_feeds_pid(index)) {
        configure_pid(fw);
        return;
    }
    switch (index) {
    case GP_PARAM_IDX_WHEEL_DIAMETER:
    case GP_PARAM_IDX_WHEELBASE:
    case GP_PARAM_IDX_ENCODER_CPR:
        make_geometry(fw);
        fw->odometry.s_um = odometry_path_um(&fw->odometry, &fw->geometry);
        break;
    case GP_PARAM_IDX_TELEMETRY_RATE:
        fw->telemetry_k = fw_telemetry_divisor(fw_param(fw, GP_PARAM_IDX_TELEMETRY_RATE));
        break;
    case GP_PARAM_IDX_GYRO_SCALE:
        gyro_set_scale_ppm(&fw->gyro, fw_param(fw, GP_PARAM_IDX_GYRO_SCALE));
        break;
    case GP_PARAM_IDX_GYRO_TC:
        fw->gyro.tc_udps_k = fw_param(fw, GP_PARAM_IDX_GYRO_TC);
        break;
    default:
        break;
    }
}

/* ---- boot ---------------------------------------------------------------------------------- */

void fw_init(fw_t *fw, const fw_config_t *cfg, const board_ops_t *board)
{
    memset(fw, 0, sizeof *fw);
    fw->board = *board;
    fw->protocol_minor = GP_PROTOCOL_MINOR;
    fw->v11 = GP_PROTOCOL_MINOR >= 1;
    fw->serial_number = cfg->serial_number;
    fw->capabilities = cfg->capabilities;
    if (cfg->board_name != NULL) {
        size_t n = fw_strlen(cfg->board_name);
        memcpy(fw->board_name, cfg->board_name, n > 16 ? 16 : n);
    }
    fw_params_defaults(fw);
    gyro_init(&fw->gyro);
    gyro_set_scale_ppm(&fw->gyro, fw_param(fw, GP_PARAM_IDX_GYRO_SCALE));
    fw->gyro.tc_udps_k = fw_param(fw, GP_PARAM_IDX_GYRO_TC);
    make_geometry(fw);
    odometry_init(&fw->odometry);
    pose_reset(&fw->pose);
    pose_reset(&fw->move_pose);
    fw->still_periods = FW_REST_PERIODS; /* the robot boots at rest */
    pid_init(&fw->pid);
    configure_pid(fw);
    fw->failsafe = true; /* at boot until the first HELLO or HEARTBEAT (SPEC section 7) */
    gp_decoder_init(&fw->decoder);
    fw->link.last_seq = -1;
    dedup_clear(&fw->dedup);
    txq_init(&fw->tx, cfg->tx_buffer_bytes);
    fw->telemetry_k = fw_telemetry_divisor(fw_param(fw, GP_PARAM_IDX_TELEMETRY_RATE));
    fw->last_status_period = -FW_STATUS_PERIODS;
    fw_event(fw, GP_EVENT_BOOT, GP_SEVERITY_INFO, 0, "boot");
}

bool fw_boot_param(fw_t *fw, uint8_t param_id, int32_t raw)
{
    int i = fw_param_index_of_id(param_id);
    if (i < 0)
        return false;
    const gp_param_def_t *d = &gp_params[i];
    if (d->read_only || raw < d->min || raw > d->max)
        return false;
    fw_param_store(fw, i, raw);
    make_geometry(fw);
    fw->odometry.s_um = odometry_path_um(&fw->odometry, &fw->geometry);
    configure_pid(fw);
    fw->telemetry_k = fw_telemetry_divisor(fw_param(fw, GP_PARAM_IDX_TELEMETRY_RATE));
    gyro_set_scale_ppm(&fw->gyro, fw_param(fw, GP_PARAM_IDX_GYRO_SCALE));
    fw->gyro.tc_udps_k = fw_param(fw, GP_PARAM_IDX_GYRO_TC);
    return true;
}

bool fw_set_protocol_minor(fw_t *fw, uint8_t minor)
{
    if (minor >= FW_PROTOCOL_MINORS)
        return false;
    fw->protocol_minor = minor;
    fw->v11 = minor >= 1;
    return true;
}

uint32_t fw_sizeof(void)
{
    return (uint32_t)sizeof(fw_t);
}

/* ---- inputs -------------------------------------------------------------------------------- */

void fw_rx(fw_t *fw, const uint8_t *data, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++) {
        gp_frame_t f;
        gp_outcome_t out = gp_decoder_feed(&fw->decoder, data[i], &f);
        uint8_t kind;
        if (out == GP_FRAME)
            kind = FW_RX_FRAME;
        else if (out == GP_ERR_VERSION && f.msg_id == GP_MSG_HELLO)
            kind = FW_RX_FOREIGN_HELLO;
        else if (out == GP_ERR_UNKNOWN_ID && fw->v11)
            kind = FW_RX_UNKNOWN_ID; /* sent by a newer minor version, not lost */
        else
            continue; /* other errors are counted by the decoder's stats */
        if (fw->rx_count >= FW_RX_FRAMES) {
            fw->link.uart_overruns += 1; /* more frames in one period than the core holds */
            continue;
        }
        fw_rx_frame_t *q = &fw->rx[fw->rx_count++];
        q->kind = kind;
        q->msg_id = f.msg_id;
        q->seq = f.seq;
        q->flags = f.flags;
        uint32_t len = f.length < FW_RX_PAYLOAD_MAX ? f.length : FW_RX_PAYLOAD_MAX;
        if (kind == FW_RX_FRAME) {
            /* what a receiver of our minor version decodes: the fields it knows */
            uint32_t known = fw_size_at(f.msg_id, fw->protocol_minor);
            if (len > known)
                len = known;
        } else if (kind == FW_RX_UNKNOWN_ID) {
            len = 0;
        }
        q->n = (uint8_t)len;
        memcpy(q->payload, f.payload, len);
    }
}

void fw_note_uart_overruns(fw_t *fw, uint32_t n)
{
    fw->link.uart_overruns += n;
}

uint32_t fw_take_tx(fw_t *fw, uint8_t *out, uint32_t max)
{
    uint32_t n = txq_take(&fw->tx, out, max);
    fw->link.bytes_tx += n;
    return n;
}

uint32_t fw_tx_pending(const fw_t *fw)
{
    return fw->tx.used;
}

bool fw_host_echo(const fw_t *fw, uint32_t *echo_ms)
{
    if (fw->has_host_echo && echo_ms != NULL)
        *echo_ms = fw->host_echo_time_ms;
    return fw->has_host_echo;
}

uint32_t fw_time_ms(const fw_t *fw)
{
    return fw->time_ms;
}

/* ---- sense --------------------------------------------------------------------------------- */

static bool use_gyro(const fw_t *fw)
{
    return fw_param(fw, GP_PARAM_IDX_GYRO_ENABLED) != 0;
}

static void sense(fw_t *fw, const fw_sense_t *s)
{
    int32_t total = s->adc_sum;
    gyro_integrate(&fw->gyro, total, s->temp_code);
    if (fw->has_cal)
        gyro_cal_add(&fw->cal.sums, total, s->temp_code);
    fw->gyro_saturated = !(GYRO_SAMPLES_PER_PERIOD * GYRO_SAT_LOW_CODE < total
                           && total < GYRO_SAMPLES_PER_PERIOD * GYRO_SAT_HIGH_CODE);
    odometry_t *odo = &fw->odometry;
    int64_t ds = odometry_update(odo, &fw->geometry, s->enc_left, s->enc_right);
    fw->meas_left = s->meas_left_mm_s;
    fw->meas_right = s->meas_right_mm_s;
    if (odo->moved)
        fw->still_periods = 0;
    else if (fw->still_periods < UINT32_MAX)
        fw->still_periods++;
    bool g = use_gyro(fw);
    /* the poses are integrated after the wheel command (settle_poses): control does not
     * read them, and their sine and products are a third of a moving period's work */
    fw->pose_ds = ds;
    fw->pose_theta = g ? gyro_acc_to_mdeg(fw->gyro.acc) : odometry_heading_mdeg(odo, &fw->geometry);
    fw->pose_pending = true;
    fw->move_pose_pending = fw->has_move;
    if (fw->has_move) {
        /* move-relative heading from the raw accumulators: exact whatever came before */
        if (g) {
            fw->psi_rel = gyro_acc_to_mdeg(fw->gyro.acc - fw->move_acc0);
        } else {
            int64_t diff = odo->counts_right - odo->counts_left - fw->move_enc0;
            fw->psi_rel = fx_mul_rshift_round(diff, fw->geometry.enc_mdeg_per_count_q32, 32);
        }
        fw->s_rel = odo->s_um - fw->move_s0;
        fw->move_pose_theta = fw->psi_rel;
    }
}

/* The pose steps sense() left pending, done before anything reads or resets a pose (a move's
 * start or end, a pose reset) and after the wheel command: the same poses as at once. */
static void settle_poses(fw_t *fw)
{
    if (fw->pose_pending) {
        fw->pose_pending = false;
        pose_advance(&fw->pose, fw->pose_ds, fw->pose_theta);
    }
    if (fw->move_pose_pending) {
        fw->move_pose_pending = false;
        pose_advance(&fw->move_pose, fw->pose_ds, fw->move_pose_theta);
    }
}

bool fw_at_rest(const fw_t *fw)
{
    return fw->cmd_left == 0 && fw->cmd_right == 0 && fw->meas_left == 0
           && fw->meas_right == 0 && fw->still_periods >= FW_REST_PERIODS;
}

/* ---- receive ------------------------------------------------------------------------------- */

static void send_device_info(fw_t *fw)
{
    gp_device_info_t m;
    memset(&m, 0, sizeof m);
    m.proto_major = GP_PROTOCOL_MAJOR;
    m.proto_minor = fw->protocol_minor;
    m.schema_hash = fw_schema_hash_at[fw->protocol_minor];
    m.capabilities = fw->capabilities;
    m.fw_major = FW_VERSION_MAJOR;
    m.fw_minor = FW_VERSION_MINOR;
    m.fw_patch = FW_VERSION_PATCH;
    m.servo_period_us = FW_SERVO_PERIOD_US;
    m.serial_number = fw->serial_number;
    fw_text(m.firmware_name, sizeof m.firmware_name, FW_FIRMWARE_NAME);
    fw_text(m.board, sizeof m.board, fw->board_name);
    FW_SEND(fw, device_info, DEVICE_INFO, &m);
}

static void clear_failsafe(fw_t *fw)
{
    if (fw->failsafe) {
        fw->failsafe = false;
        fw_event(fw, GP_EVENT_FAILSAFE_CLEARED, GP_SEVERITY_INFO, (int32_t)fw->failsafe_events,
                 "host link back");
    }
}

/* Append one character (n bytes) to text if it still fits EVENT.text's 40 bytes. */
static bool put_char(char *text, size_t *len, const uint8_t *c, size_t n)
{
    if (*len + n > 40)
        return false;
    for (size_t i = 0; i < n; i++)
        text[(*len)++] = (char)c[i];
    return true;
}

/* Continuation bytes allowed after a UTF-8 lead byte: [lo, hi] for the first, 80..BF after;
 * returns how many follow the lead (0: not a lead byte). */
static size_t utf8_lead(uint8_t b, uint8_t *lo, uint8_t *hi)
{
    *lo = 0x80;
    *hi = 0xBF;
    if (b >= 0xC2 && b <= 0xDF)
        return 1;
    if (b >= 0xE0 && b <= 0xEF) {
        if (b == 0xE0)
            *lo = 0xA0;
        else if (b == 0xED)
            *hi = 0x9F; /* no surrogates */
        return 2;
    }
    if (b >= 0xF0 && b <= 0xF4) {
        if (b == 0xF0)
            *lo = 0x90;
        else if (b == 0xF4)
            *hi = 0x8F;
        return 3;
    }
    return 0;
}

/* "HELLO from <host_name>": the name decoded as the model's codec does (UTF-8, each maximal
 * ill-formed subsequence replaced by U+FFFD, as CPython's "replace" handler), the whole cut at
 * a character boundary to EVENT.text's 40 bytes. */
static void hello_text(char *text, const char *name, size_t size)
{
    static const uint8_t repl[3] = {0xEF, 0xBF, 0xBD};
    const uint8_t *p = (const uint8_t *)name;
    size_t n = 0, len = sizeof "HELLO from " - 1;
    memcpy(text, "HELLO from ", len);
    while (n < size && p[n] != 0)
        n++;
    size_t i = 0;
    while (i < n) {
        uint8_t lo, hi;
        size_t need = p[i] < 0x80 ? 0 : utf8_lead(p[i], &lo, &hi);
        if (p[i] < 0x80) {
            if (!put_char(text, &len, &p[i], 1))
                break;
            i++;
            continue;
        }
        size_t got = 0;
        while (got < need && i + 1 + got < n) {
            uint8_t c = p[i + 1 + got];
            if (c < (got == 0 ? lo : 0x80) || c > (got == 0 ? hi : 0xBF))
                break;
            got++;
        }
        if (need != 0 && got == need) {
            if (!put_char(text, &len, &p[i], need + 1))
                break;
            i += need + 1;
        } else {
            if (!put_char(text, &len, repl, 3))
                break;
            i += need == 0 ? 1 : got + 1;
        }
    }
    text[len] = '\0';
}

static void on_hello(fw_t *fw, const gp_hello_t *m)
{
    char text[41];
    hello_text(text, m->host_name, sizeof m->host_name);
    dedup_clear(&fw->dedup);
    send_device_info(fw);
    clear_failsafe(fw);
    fw_event(fw, GP_EVENT_HANDSHAKE, GP_SEVERITY_INFO, m->proto_major, text);
}

static void link_host_seq(fw_link_t *ln, uint8_t seq, bool new_session)
{
    int16_t last = ln->last_seq;
    ln->last_seq = seq;
    if (last < 0 || new_session)
        return;
    uint32_t gap = (uint32_t)(seq - last - 1) & 0xFFu;
    if (gap != 0xFFu) /* 255: the frame repeated the last one, a repeat and not a gap */
        ln->seq_gaps += gap;
}

static void host_frame(fw_t *fw, const fw_rx_frame_t *f)
{
    bool is_hello = f->msg_id == GP_MSG_HELLO;
    fw->link.frames_rx++;
    link_host_seq(&fw->link, f->seq, is_hello);
    fw->last_rx_ms = fw->time_ms;
    if (is_hello) {
        gp_hello_t m;
        gp_decode_hello(&m, f->payload, f->n);
        on_hello(fw, &m);
    } else if (f->msg_id == GP_MSG_HEARTBEAT) {
        gp_heartbeat_t m;
        gp_decode_heartbeat(&m, f->payload, f->n);
        fw->host_time_ms = m.time_ms;
        fw->host_echo_time_ms = m.echo_time_ms;
        fw->has_host_echo = true;
        clear_failsafe(fw);
    } else {
        fw_handle_command(fw, f->msg_id, f->payload, f->n);
        /* anything else a host should not send (device->host messages) is ignored */
    }
}

static void receive(fw_t *fw)
{
    for (uint8_t i = 0; i < fw->rx_count; i++) {
        const fw_rx_frame_t *f = &fw->rx[i];
        if (f->kind == FW_RX_FOREIGN_HELLO)
            send_device_info(fw); /* another major version: answered, no session of ours */
        else if (f->kind == FW_RX_UNKNOWN_ID)
            link_host_seq(&fw->link, f->seq, false); /* a newer minor version's message */
        else
            host_frame(fw, f);
    }
    fw->rx_count = 0;
}

/* ---- safety -------------------------------------------------------------------------------- */

static void command(fw_t *fw, int16_t left, int16_t right)
{
    /* A frame repeating the setpoints in force changes nothing in the controller: skipped. */
    if (left == fw->cmd_left && right == fw->cmd_right)
        return;
    fw->cmd_left = left;
    fw->cmd_right = right;
    if (fw->board.motor_command != NULL)
        fw->board.motor_command(fw->board.ctx, left, right);
}

static void abort_all(fw_t *fw, uint8_t code)
{
    if (fw->has_move)
        fw_finish_move(fw, code);
    if (fw->has_cal)
        fw_finish_calibration(fw, code);
}

static void enter_failsafe(fw_t *fw)
{
    fw->failsafe = true;
    fw->failsafe_events++;
    command(fw, 0, 0); /* at once, before anything else */
    abort_all(fw, GP_RESULT_ABORTED_FAILSAFE);
    fw_event(fw, GP_EVENT_FAILSAFE_ENTERED, GP_SEVERITY_WARNING, (int32_t)fw->failsafe_events,
             "no valid host frame: motors stopped");
}

void fw_latch_estop(fw_t *fw)
{
    if (fw->board.motor_cut != NULL)
        fw->board.motor_cut(fw->board.ctx);
    fw->cmd_left = fw->cmd_right = 0; /* what the controller's setpoints are now */
    if (!fw->estop) {
        fw->estop = true;
        abort_all(fw, GP_RESULT_ABORTED_ESTOP);
        fw_event(fw, GP_EVENT_ESTOP_LATCHED, GP_SEVERITY_WARNING, 0, "emergency stop latched");
    }
}

/* ---- moves and calibration ----------------------------------------------------------------- */

void fw_begin_move(fw_t *fw)
{
    fw->has_move = true;
    fw->residue_left = fw->residue_right = 0;
    fw->move_acc0 = fw->gyro.acc;
    fw->move_enc0 = fw->odometry.counts_right - fw->odometry.counts_left;
    fw->move_s0 = fw->odometry.s_um;
    fw->psi_rel = 0;
    fw->s_rel = 0;
    settle_poses(fw);
    pose_reset(&fw->move_pose);
    if (fw->board.on_epoch != NULL)
        fw->board.on_epoch(fw->board.ctx, fw->move.kind);
}

void fw_begin_calibration(fw_t *fw)
{
    fw->has_cal = true;
    if (fw->board.on_epoch != NULL)
        fw->board.on_epoch(fw->board.ctx, GP_MOVE_KIND_CALIBRATION);
}

void fw_finish_move(fw_t *fw, uint8_t code)
{
    if (!fw->has_move)
        return;
    fw->has_move = false;
    settle_poses(fw);
    const move_t *mv = &fw->move;
    const pose_t *mp = &fw->move_pose;
    int64_t psi = fw->psi_rel;
    gp_move_result_t m;
    memset(&m, 0, sizeof m);
    m.request_id = mv->request_id;
    m.kind = mv->kind;
    m.result = code;
    m.duration_ms = fw->time_ms - mv->start_ms;
    m.distance_mm = fx_sat32(fx_div_round(fw->s_rel, 1000));
    m.yaw_mdeg = fx_sat32(psi);
    m.heading_error_mdeg = fx_sat32(psi - mv->intended_final_mdeg);
    m.x_mm = fx_sat32(fx_div_round(mp->x_um, 1000));
    m.y_mm = fx_sat32(fx_div_round(mp->y_um, 1000));
    m.theta_mdeg = fx_sat32(mp->theta_mdeg);
    m.segments_done = (uint8_t)(mv->segments_done > 255 ? 255 : mv->segments_done);
    FW_SEND(fw, move_result, MOVE_RESULT, &m);
    if (fw->v11) /* re-sent with the final ACK to a retransmission (SPEC section 8) */
        dedup_attach(&fw->dedup, &m, mv->command_id);
    uint8_t progress = code == GP_RESULT_COMPLETED
        ? 100 : (uint8_t)(move_progress_permille(mv, psi, fw->s_rel) / 10);
    fw_ack(fw, mv->request_id, mv->command_id, code, progress, FW_NO_FIELD, 0);
}

void fw_finish_calibration(fw_t *fw, uint8_t code)
{
    if (!fw->has_cal)
        return;
    fw->has_cal = false;
    uint8_t progress = code == GP_RESULT_COMPLETED
        ? 100 : (uint8_t)gyro_cal_progress_percent(&fw->cal.sums);
    fw_ack(fw, fw->cal.request_id, fw->cal.command_id, code, progress, FW_NO_FIELD, 0);
}

void fw_reset_pose(fw_t *fw)
{
    settle_poses(fw);
    fw->gyro.acc = 0;
    odometry_reset(&fw->odometry);
    pose_reset(&fw->pose);
    if (fw->board.on_pose_reset != NULL)
        fw->board.on_pose_reset(fw->board.ctx);
}

static void complete_calibration(fw_t *fw)
{
    const gyro_cal_t *sums = &fw->cal.sums;
    if (gyro_cal_moved(sums)) {
        fw_event(fw, GP_EVENT_CALIBRATION_FAILED, GP_SEVERITY_WARNING,
                 fx_sat32(gyro_cal_std_mdeg_s(sums)), "robot moved during calibration");
        fw_finish_calibration(fw, GP_RESULT_FAILED);
        return;
    }
    fw->gyro.null_q8 = gyro_cal_null_q8(sums);
    fw->gyro.temp_cal = gyro_cal_temp_mean(sums);
    fw->gyro.calibrated = true;
    fw_reset_pose(fw);
    fw_event(fw, GP_EVENT_CALIBRATED, GP_SEVERITY_INFO, gyro_null_counts(&fw->gyro),
             "gyro null measured");
    fw_finish_calibration(fw, GP_RESULT_COMPLETED);
}

/* ---- control ------------------------------------------------------------------------------- */

static void control(fw_t *fw)
{
    int16_t left = 0, right = 0;
    fw->pid_active = false;
    if (fw->has_move) {
        int64_t um[2];
        move_step(&fw->move, fw->psi_rel, fw->s_rel, fw_at_rest(fw), um);
        /* The motor controller takes whole mm/s. Error-feedback rounding carries each
         * period's residue into the next, so the mean command is exact to the um/s. */
        if (um[0] != 0 || um[1] != 0) {
            int64_t l_um = um[0] + fw->residue_left;
            int64_t r_um = um[1] + fw->residue_right;
            left = fx_sat16(fx_div_round(l_um, 1000));
            right = fx_sat16(fx_div_round(r_um, 1000));
            fw->residue_left = l_um - 1000 * (int64_t)left;
            fw->residue_right = r_um - 1000 * (int64_t)right;
        } else { /* a stop is a stop: no residue dither around zero */
            fw->residue_left = fw->residue_right = 0;
        }
        fw->pid_active = left != 0 || right != 0;
        if (fw->move.has_result)
            fw_finish_move(fw, fw->move.result);
    } else if (fw->has_cal && gyro_cal_done(&fw->cal.sums)) {
        complete_calibration(fw);
    }
    if (!fw->estop)
        command(fw, left, right);
}

/* ---- the servo period ---------------------------------------------------------------------- */

/* The wheel command first, the link's work after it: the frames sent while the commands are
 * handled (ACKs, events) are held as payloads and queued once the command is out, in the order
 * they were sent, so the bytes on the line are the model's while the actuation latency on the
 * chip is that of the control work alone (firmware/README.md, "Interrupts"). The encoding
 * itself (CRC, COBS: about 1,400 instructions a frame on the ARM7) happens in fw_take_tx, as
 * each frame starts on the wire. */
static bool queue_frame(fw_t *fw, uint8_t msg_id, const uint8_t *payload, uint32_t n,
                         uint8_t flags);

static void release_tx(fw_t *fw)
{
    uint32_t at = 0;
    fw->tx_hold = false;
    while (at < fw->held_used) {
        const uint8_t *rec = &fw->held[at];
        (void)queue_frame(fw, rec[0], &rec[3], rec[2], rec[1]);
        at += 3u + rec[2];
    }
    fw->held_used = 0;
}

void fw_period(fw_t *fw, const fw_sense_t *s)
{
    fw->time_ms = fw->period_index * 10u;
    if (s != NULL)
        sense(fw, s);
    fw->tx_hold = true;
    receive(fw);
    if (!fw->failsafe
        && (uint32_t)(fw->time_ms - fw->last_rx_ms) >= (uint32_t)fw_param(fw, GP_PARAM_IDX_FAILSAFE_TIMEOUT))
        enter_failsafe(fw);
    control(fw);
    settle_poses(fw);
    release_tx(fw);
    fw_report(fw);
    fw->period_index++;
}

/* ---- state --------------------------------------------------------------------------------- */

bool fw_moving(const fw_t *fw)
{
    return fw->has_move || fw->has_cal;
}

uint8_t fw_state(const fw_t *fw)
{
    if (fw->estop)
        return GP_MOVE_STATE_ESTOP;
    if (fw->failsafe)
        return GP_MOVE_STATE_FAILSAFE;
    if (fw->has_cal)
        return GP_MOVE_STATE_CALIBRATING;
    if (fw->has_move)
        return fw->move.stop_requested ? GP_MOVE_STATE_STOPPING : fw->move.state;
    return GP_MOVE_STATE_IDLE;
}

uint8_t fw_flags(const fw_t *fw)
{
    uint8_t f = use_gyro(fw) ? GP_STATUS_GYRO_ENABLED : 0;
    if (fw->gyro.calibrated)
        f |= GP_STATUS_CALIBRATED;
    if (fw->failsafe)
        f |= GP_STATUS_FAILSAFE;
    if (fw->estop)
        f |= GP_STATUS_ESTOP;
    if (fw->pid_active && fw->pid.in_dead_zone)
        f |= GP_STATUS_IN_DEAD_ZONE;
    if (fw->cmd_left != 0 || fw->cmd_right != 0)
        f |= GP_STATUS_MOVING;
    return f;
}

/* ---- output -------------------------------------------------------------------------------- */

void fw_ack(fw_t *fw, uint16_t request_id, uint8_t command_id, uint8_t result, uint8_t progress,
            uint8_t field, int32_t detail)
{
    gp_ack_t m;
    memset(&m, 0, sizeof m);
    m.request_id = request_id;
    m.command_id = command_id;
    m.result = result;
    m.progress = progress;
    m.field = field;
    m.detail = detail;
    m.time_ms = fw->time_ms; /* 1.1: the period that handled it (SPEC section 8's deadline) */
    FW_SEND(fw, ack, ACK, &m);
    dedup_ack_t a = {request_id, command_id, result, progress, field, detail, fw->time_ms};
    dedup_update(&fw->dedup, &a);
}

void fw_ack_completed(fw_t *fw, uint16_t request_id, uint8_t command_id)
{
    fw_ack(fw, request_id, command_id, GP_RESULT_COMPLETED, 100, FW_NO_FIELD, 0);
}

/* An answer re-sent from the duplicate memory (SPEC section 8): 1.1 flags it RETRANSMIT and
 * re-stamps an ACK with this period's device time; 1.0 sends it as it was. */
void fw_resend_from_memory(fw_t *fw, const dedup_entry_t *e)
{
    uint8_t flags = fw->v11 ? GP_FLAG_RETRANSMIT : 0;
    if (e->has_result) {
        uint32_t n = (uint32_t)gp_encode_move_result(&e->result, fw->scratch);
        fw_send_payload(fw, GP_MSG_MOVE_RESULT, fw->scratch, n, flags);
    }
    const dedup_ack_t *a = &e->ack;
    gp_ack_t m;
    memset(&m, 0, sizeof m);
    m.request_id = a->request_id;
    m.command_id = a->command_id;
    m.result = a->result;
    m.progress = a->progress;
    m.field = a->field;
    m.detail = a->detail;
    m.time_ms = fw->v11 ? fw->time_ms : a->time_ms;
    uint32_t n = (uint32_t)gp_encode_ack(&m, fw->scratch);
    fw_send_payload(fw, GP_MSG_ACK, fw->scratch, n, flags);
}

void fw_text(char *dst, size_t size, const char *src)
{
    size_t n = fw_strlen(src);
    memset(dst, 0, size);
    memcpy(dst, src, n < size ? n : size);
}

bool fw_event(fw_t *fw, uint16_t code, uint8_t severity, int32_t value, const char *text)
{
    gp_event_t m;
    memset(&m, 0, sizeof m);
    m.time_ms = fw->time_ms;
    m.severity = severity;
    m.code = code;
    m.value = value;
    fw_text(m.text, sizeof m.text, text);
    return FW_SEND(fw, event, EVENT, &m);
}

/* Where FW_SEND encodes a payload: straight into the held records while the frames are held
 * (no copy), else the scratch buffer. */
uint8_t *fw_out_area(fw_t *fw)
{
    if (fw->tx_hold && FW_HELD_BYTES - fw->held_used >= 3u + GP_MAX_MSG_SIZE)
        return &fw->held[fw->held_used + 3u];
    return fw->scratch;
}

/* While held, a frame's fate (queued or overflowed) is not known yet: true is returned, and
 * no caller before the wheel command looks at it (reporting's, after it, does). */
bool fw_send_payload(fw_t *fw, uint8_t msg_id, const uint8_t *payload, uint32_t n,
                     uint8_t flags)
{
    if (fw->tx_hold) {
        if (3u + n > FW_HELD_BYTES - fw->held_used) {
            release_tx(fw); /* full: queue what is held, in order, and hold on after it */
            fw->tx_hold = true;
        }
        if (3u + n <= FW_HELD_BYTES - fw->held_used) {
            uint8_t *rec = &fw->held[fw->held_used];
            rec[0] = msg_id;
            rec[1] = flags;
            rec[2] = (uint8_t)n;
            if (payload != &rec[3])
                memcpy(&rec[3], payload, n);
            fw->held_used = (uint16_t)(fw->held_used + 3u + n);
            return true;
        }
    }
    return queue_frame(fw, msg_id, payload, n, flags);
}

static bool queue_frame(fw_t *fw, uint8_t msg_id, const uint8_t *payload, uint32_t n,
                         uint8_t flags)
{
    bool bulk = msg_id == GP_MSG_TELEMETRY || msg_id == GP_MSG_SIM_TRUTH;
    uint32_t known = fw_size_at(msg_id, fw->protocol_minor);
    if (n > known)
        n = known; /* an older minor version sends the prefix of fields it knows */
    if (gp_msg_sim_only(msg_id))
        flags |= GP_FLAG_SIM;
    if (!txq_fits(&fw->tx, n + TXQ_WIRE_OVERHEAD, bulk)) {
        fw->link.tx_overflows++;
        return false;
    }
    /* the sequence number, the CRC and COBS come when the frame starts on the wire */
    fw->link.tx_overflows += txq_push(&fw->tx, msg_id, flags, payload, n, bulk);
    return true;
}
