/* The firmware's whole state (struct fw), included by fw.h so that a board can allocate it
 * statically. Boards must treat it as opaque: its members change with the core. */
#ifndef GYROBOT_FW_STATE_H
#define GYROBOT_FW_STATE_H

#include <stdbool.h>
#include <stdint.h>

#include "board.h"
#include "dedup.h"
#include "generated/gp_params.h"
#include "gp_frame.h"
#include "gyro.h"
#include "moves.h"
#include "odometry.h"
#include "pid.h"
#include "txqueue.h"

#ifndef FW_RX_FRAMES
#define FW_RX_FRAMES 32 /* host frames held for the next period (13 fit 10 ms at 115200) */
#endif
#define FW_PARAM_JOBS 16  /* PARAM_LISTs waiting or sending at once */
/* Host frames are kept up to this many payload bytes: the largest message a host sends
 * (HELLO, 22 bytes) fits; longer payloads of host->device messages are cut by decoding anyway
 * and device->host messages from a host are only counted. Checked in fw.c. */
#define FW_RX_PAYLOAD_MAX 24
#define FW_EVENT_CODES 16 /* EventCode values are below this */
/* Payloads held while the period's work runs up to the wheel command (fw.c, hold_tx): the
 * answers of a period's commands, a few frames; more are encoded early, in order. */
#define FW_HELD_BYTES 320

enum fw_rx_kind {
    FW_RX_FRAME = 0,      /* a valid frame */
    FW_RX_FOREIGN_HELLO,  /* a HELLO in another major version (answered, opens no session) */
    FW_RX_UNKNOWN_ID      /* 1.1: a CRC-valid frame of an unknown id: its seq counts as seen */
};

typedef struct fw_rx_frame {
    uint8_t kind;        /* enum fw_rx_kind */
    uint8_t msg_id, seq, flags, n;
    uint8_t payload[FW_RX_PAYLOAD_MAX]; /* truncated to what this version decodes */
} fw_rx_frame_t;

typedef struct fw_cal_job {
    uint16_t request_id;
    uint8_t command_id;
    uint32_t start_ms, start_period;
    gyro_cal_t sums;
} fw_cal_job_t;

typedef struct fw_link {
    uint32_t frames_rx, bytes_tx, seq_gaps, uart_overruns, tx_overflows, duplicates;
    int16_t last_seq; /* -1: none yet */
} fw_link_t;

struct fw {
    board_ops_t board;
    uint8_t protocol_minor; /* the minor version spoken: GP_PROTOCOL_MINOR, or older (SPEC 5) */
    bool v11;               /* protocol_minor >= 1 */
    uint32_t serial_number, capabilities;
    char board_name[17];
    /* clock: periods since boot (497 days to wrap); time_ms wraps like the wire's u32 */
    uint32_t period_index, time_ms;
    /* parameters, raw, in table order */
    int32_t params[GP_PARAM_COUNT];
    /* estimation */
    gyro_t gyro;
    geometry_t geometry;
    odometry_t odometry;
    pose_t pose, move_pose;
    int16_t meas_left, meas_right;
    uint32_t still_periods;
    bool gyro_saturated;
    /* control */
    fw_pid_t pid;
    bool has_move, has_cal;
    move_t move;
    fw_cal_job_t cal;
    int16_t cmd_left, cmd_right;
    int64_t residue_left, residue_right; /* um/s carried by the error-feedback rounding */
    bool pid_active;
    int64_t move_acc0, move_enc0, move_s0, psi_rel, s_rel;
    bool pose_pending, move_pose_pending; /* the period's pose steps, done after the command */
    int64_t pose_ds, pose_theta, move_pose_theta;
    /* safety */
    bool estop, failsafe;
    uint32_t failsafe_events, last_rx_ms;
    /* link */
    gp_decoder_t decoder;
    fw_link_t link;
    dedup_t dedup;
    uint32_t host_time_ms;
    bool has_host_echo;
    uint32_t host_echo_time_ms;
    uint8_t rx_count;
    fw_rx_frame_t rx[FW_RX_FRAMES];
    txqueue_t tx;
    uint8_t scratch[GP_MAX_MSG_SIZE]; /* one payload being encoded */
    bool tx_hold;      /* frames are held, not encoded, until the wheel command is out */
    uint16_t held_used;
    uint8_t held[FW_HELD_BYTES]; /* (msg_id, flags, n, payload[n]) records, in send order */
    /* reporting */
    uint32_t telemetry_k;
    uint8_t job_first, job_count;
    uint16_t job_request[FW_PARAM_JOBS];
    uint8_t job_index[FW_PARAM_JOBS];
    int64_t last_status_period;
    bool has_status_sig;
    uint8_t status_state, status_flags;
    bool event_seen[FW_EVENT_CODES];
    uint32_t event_period[FW_EVENT_CODES];
    uint32_t reported_overflows, reported_overruns;
};

#endif /* GYROBOT_FW_STATE_H */
