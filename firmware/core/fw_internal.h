/* Declarations shared by the core's own files (not for boards). */
#ifndef GYROBOT_FW_INTERNAL_H
#define GYROBOT_FW_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "fixedpoint.h"
#include "fw.h"

#define FW_VERSION_MAJOR 1
#define FW_VERSION_MINOR 0
#define FW_VERSION_PATCH 0
#define FW_FIRMWARE_NAME "gyrobot-fw"
#define FW_SERVO_PERIOD_US 10000
#define FW_REST_PERIODS 5 /* encoders unchanged this long (and zero speeds): at rest */
#define FW_NO_FIELD 255
#define FW_MAX_WIRE GP_MAX_WIRE

/* reporting schedule, in servo periods (model: reporting.py) */
#define FW_HEARTBEAT_PERIODS 10
#define FW_STATUS_PERIODS 100
#define FW_STATUS_MIN_PERIODS 10
#define FW_PROGRESS_PERIODS 10
#define FW_IN_PROGRESS_PERIODS 100
#define FW_PARAM_VALUES_PER_PERIOD 2
#define FW_PARAM_PACE_BYTES 256 /* 1.1: PARAM_VALUEs only while at most this much waits to go */
#define FW_EVENT_MIN_PERIODS 100


/* encode a message struct and queue its frame: FW_SEND(fw, ack, ACK, &msg) */
#define FW_SEND(fw, name, NAME, m) \
    fw_send_payload((fw), GP_MSG_##NAME, fw_out_area(fw), \
                    (uint32_t)gp_encode_##name((m), fw_out_area(fw)), 0)

/* C99 has no _Static_assert: a negative array size fails the build instead */
#define FW_STATIC_ASSERT(cond, name) typedef char fw_static_assert_##name[(cond) ? 1 : -1]

/* parameters by their index in the generated table: fw_param(fw, GP_PARAM_IDX_KP) */
#define fw_param(fw, idx) ((fw)->params[(idx)])

/* params.c */
int fw_param_index_of_id(uint8_t param_id);
void fw_params_defaults(fw_t *fw);
/* store a checked raw value; returns the value in force (telemetry_rate is rounded) */
int32_t fw_param_store(fw_t *fw, int index, int32_t raw);
int32_t fw_param_read(const fw_t *fw, int index);
uint32_t fw_telemetry_divisor(int32_t rate_hz);
/* kp, ti, td, dead_zone, max_du: what configure_pid() reads */
static inline bool fw_param_feeds_pid(int index)
{
    switch (index) {
    case GP_PARAM_IDX_KP:
    case GP_PARAM_IDX_TI:
    case GP_PARAM_IDX_TD:
    case GP_PARAM_IDX_DEAD_ZONE:
    case GP_PARAM_IDX_MAX_DU:
        return true;
    default:
        return false;
    }
}
/* may change while a move runs (SPEC section 8, check 5) */
bool fw_param_live_tunable(int index);

/* fw.c */
void fw_apply_param(fw_t *fw, int index);
bool fw_at_rest(const fw_t *fw);
bool fw_moving(const fw_t *fw);
void fw_latch_estop(fw_t *fw);
void fw_begin_move(fw_t *fw);
void fw_begin_calibration(fw_t *fw);
void fw_finish_move(fw_t *fw, uint8_t code);
void fw_finish_calibration(fw_t *fw, uint8_t code);
void fw_reset_pose(fw_t *fw);
void fw_ack(fw_t *fw, uint16_t request_id, uint8_t command_id, uint8_t result, uint8_t progress,
            uint8_t field, int32_t detail);
/* ACK COMPLETED, progress 100: a command done (at once, or a PARAM_LIST's last value) */
void fw_ack_completed(fw_t *fw, uint16_t request_id, uint8_t command_id);
void fw_resend_from_memory(fw_t *fw, const dedup_entry_t *e);
bool fw_event(fw_t *fw, uint16_t code, uint8_t severity, int32_t value, const char *text);
uint8_t *fw_out_area(fw_t *fw);
bool fw_send_payload(fw_t *fw, uint8_t msg_id, const uint8_t *payload, uint32_t n,
                     uint8_t flags);
void fw_text(char *dst, size_t size, const char *src);

/* commands.c */
void fw_handle_command(fw_t *fw, uint8_t msg_id, const uint8_t *payload, uint32_t n);

/* reporting.c */
void fw_report(fw_t *fw);
void fw_send_param_value(fw_t *fw, uint16_t request_id, int index);

#endif /* GYROBOT_FW_INTERNAL_H */
