/* The portable core of the gyrobot firmware: its public API, for the boards.
 *
 * One source for the LPC2294 (board/lpc2294) and for software in the loop (board/host); the
 * Python model in firmware_emulator/firmware/ is the executable reference it is proven against
 * bit for bit (tests/differential). C99, freestanding, no heap, no floats.
 *
 * A board allocates the state statically (`static fw_t fw;`), calls fw_init() once, and then:
 *   - every 10 ms, fw_period() with what it measured during the period that just ended
 *     (NULL the first time, when nothing has been measured yet);
 *   - whenever the host UART delivered bytes, fw_rx() (they are parsed at the next period);
 *   - when its RX FIFO lost bytes, fw_note_uart_overruns();
 *   - from its UART TX interrupt (or poll), fw_take_tx() into the transmit FIFO.
 * The core calls back only through board_ops_t (include/board.h), from inside fw_period().
 * Nothing here may be called from two contexts at once: a board that feeds fw_rx() from an
 * interrupt buffers the bytes itself and hands them over from the main loop.
 *
 * This header is a contract with the boards: it is only ever added to.
 */
#ifndef GYROBOT_FW_H
#define GYROBOT_FW_H

#include <stdbool.h>
#include <stdint.h>

#include "board.h"

/* what the board measured during the period that ended */
typedef struct fw_sense {
    int32_t adc_sum;                  /* sum of the period's 100 ADS1256 codes (100*2^23 < 2^31) */
    int32_t enc_left, enc_right;      /* cumulative encoder counters (wrap modulo 2^32) */
    int16_t meas_left_mm_s, meas_right_mm_s; /* the motor controller's reported speeds */
    int32_t temp_code;                /* the gyro's TEMP pin on the ADS1256's 2nd input (24 bit) */
} fw_sense_t;

typedef struct fw_config {
    uint32_t serial_number;           /* DEVICE_INFO.serial_number */
    uint32_t capabilities;            /* DEVICE_INFO.capabilities (Capability bits) */
    const char *board_name;           /* DEVICE_INFO.board, at most 16 bytes used */
    uint16_t tx_buffer_bytes;         /* software TX buffer, 64 .. FW_TX_BUFFER_MAX */
} fw_config_t;

#ifndef FW_STATE_PROVIDED /* defined by the LPC2294 board's test core, which has its own */
#include "fw_state.h" /* struct fw: the state, so a board can allocate it statically */
#endif

typedef struct fw fw_t;

/* Boot: state, parameters at their defaults, the BOOT event queued. */
void fw_init(fw_t *fw, const fw_config_t *cfg, const board_ops_t *board);
/* Before the first fw_period() only: a parameter's boot value (a board's stored settings, the
 * emulator's overrides). False if the id is unknown, read-only or the value out of range. */
bool fw_boot_param(fw_t *fw, uint8_t param_id, int32_t raw);
/* Before the first fw_period() only: speak an older minor version of the protocol (its
 * layouts, schema hash and rules; SPEC section 5), as compatibility tests need. The default is
 * the table's own minor version. False if the minor version is not one the table can speak. */
bool fw_set_protocol_minor(fw_t *fw, uint8_t minor);
/* One 10 ms servo period; sense = the period that just ended, NULL the first time. */
void fw_period(fw_t *fw, const fw_sense_t *sense);
/* Host bytes from the UART (copied; parsed at the next period). Bytes beyond the core's
 * receive buffer (FW_RX_BUFFER bytes per period) are counted as UART overruns. */
void fw_rx(fw_t *fw, const uint8_t *data, uint32_t n);
void fw_note_uart_overruns(fw_t *fw, uint32_t n);
/* Up to max bytes for the host UART; returns how many were written to out. */
uint32_t fw_take_tx(fw_t *fw, uint8_t *out, uint32_t max);
uint32_t fw_tx_pending(const fw_t *fw);
/* Latest HEARTBEAT.echo_time_ms from the host (lockstep pacing); false before any. */
bool fw_host_echo(const fw_t *fw, uint32_t *echo_ms);

/* Read-only views for boards and the emulator (MoveState, StatusFlags, ms since boot). */
uint8_t fw_state(const fw_t *fw);
uint8_t fw_flags(const fw_t *fw);
uint32_t fw_time_ms(const fw_t *fw);
/* sizeof(fw_t), for hosts that allocate the state themselves (ctypes). */
uint32_t fw_sizeof(void);

#endif /* GYROBOT_FW_H */
