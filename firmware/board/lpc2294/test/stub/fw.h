/* A stand-in for firmware/core/fw.h with the same calls, for the board's own test image: the
 * emulator's tests of the chip model (UART, SPI/ADC, timer, motor link, build id) run the
 * real board code around this small core. */
#ifndef FW_STUB_H
#define FW_STUB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "board.h"

typedef struct fw_config {
    uint32_t serial_number;
    uint32_t capabilities;
    const char *board_name;
    uint16_t tx_buffer_bytes;
} fw_config_t;

typedef struct fw_sense {
    int32_t adc_sum;
    int32_t enc_left, enc_right;
    int16_t meas_left_mm_s, meas_right_mm_s;
    int32_t temp_code;
} fw_sense_t;

typedef struct fw {
    const board_ops_t *ops;
    fw_config_t cfg;
    uint32_t period;
    uint8_t rx[64];
    size_t rx_len;
    uint8_t tx[512];
    size_t tx_head;
    size_t tx_len;
    uint32_t overruns;
    uint32_t boot_params;
} fw_t;

void fw_init(fw_t *fw, const fw_config_t *cfg, const board_ops_t *board);
bool fw_boot_param(fw_t *fw, uint8_t param_id, int32_t raw);
bool fw_set_protocol_minor(fw_t *fw, uint8_t minor);
void fw_period(fw_t *fw, const fw_sense_t *sense);
void fw_rx(fw_t *fw, const uint8_t *data, uint32_t n);
void fw_note_uart_overruns(fw_t *fw, uint32_t n);
uint32_t fw_take_tx(fw_t *fw, uint8_t *out, uint32_t max);
uint32_t fw_tx_pending(const fw_t *fw);
uint8_t fw_state(const fw_t *fw);

#endif
