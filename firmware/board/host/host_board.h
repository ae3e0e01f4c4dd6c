/* The software-in-the-loop board: the portable core behind a flat, ctypes-friendly API that
 * the Python emulator (firmware_emulator/native.py) drives with its plant.
 *
 * The caller allocates host_sizeof() bytes (8-byte aligned) per device and passes the
 * pointer to every call; the core itself never allocates. Board operations are forwarded to
 * the caller's C callbacks, synchronously and in the order the core makes them (that order is
 * part of what the differential tests compare: a move's epoch before its first wheel command,
 * a pose reset before the SIM_TRUTH of the same period).
 */
#ifndef GYROBOT_HOST_BOARD_H
#define GYROBOT_HOST_BOARD_H

#include <stdint.h>

#include "board.h"
#include "fw.h"

typedef void (*host_motor_fn)(int16_t left_mm_s, int16_t right_mm_s);
typedef void (*host_event_fn)(void);
typedef void (*host_epoch_fn)(uint8_t move_kind);
/* returns 1 and fills *out, or 0: no SIM_TRUTH this time */
typedef int (*host_truth_fn)(uint32_t time_ms, board_sim_truth_t *out);

typedef struct host_board {
    fw_t fw;
    host_motor_fn motor;
    host_event_fn cut;
    host_epoch_fn epoch;
    host_event_fn pose_reset;
    host_truth_fn truth;
} host_board_t;

uint32_t host_sizeof(void);
/* tx_buffer_bytes above host_tx_buffer_max() is refused: returns 0 (1 on success). Any
 * callback may be NULL. board_name: at most 16 bytes are used. */
int host_init(host_board_t *h, uint32_t serial_number, uint32_t capabilities,
              const char *board_name, uint32_t tx_buffer_bytes, host_motor_fn motor,
              host_event_fn cut, host_epoch_fn epoch, host_event_fn pose_reset,
              host_truth_fn truth);
uint32_t host_tx_buffer_max(void);
int host_boot_param(host_board_t *h, uint8_t param_id, int32_t raw);
/* before the first period: speak an older minor version (1 on success) */
int host_set_protocol_minor(host_board_t *h, uint8_t minor);
/* One servo period; has_sense 0 the first time (nothing measured yet). */
void host_period(host_board_t *h, int has_sense, int32_t adc_sum, int32_t enc_left,
                 int32_t enc_right, int16_t meas_left, int16_t meas_right, int32_t temp_code);
void host_rx(host_board_t *h, const uint8_t *data, uint32_t n);
void host_note_uart_overruns(host_board_t *h, uint32_t n);
uint32_t host_take_tx(host_board_t *h, uint8_t *out, uint32_t max);
uint32_t host_tx_pending(const host_board_t *h);
/* 1 and *echo_ms, or 0 before the host's first HEARTBEAT */
int host_echo(const host_board_t *h, uint32_t *echo_ms);
uint32_t host_time_ms(const host_board_t *h);
uint32_t host_state(const host_board_t *h);
uint32_t host_flags(const host_board_t *h);
/* the raw value in force of the parameter at table index (derived ones included) */
int32_t host_param_read(const host_board_t *h, uint32_t index);
uint32_t host_failsafe_events(const host_board_t *h);

#endif /* GYROBOT_HOST_BOARD_H */
