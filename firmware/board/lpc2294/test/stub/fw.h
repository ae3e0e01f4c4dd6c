/* The board's own test core (fw_stub.c) behind the real calls of firmware/core/fw.h, with a
 * small state of its own: the emulator's tests of the chip model (UART, SPI/ADC, timer, motor
 * link, build id) run the real board code around this small core. */
#ifndef FW_STUB_H
#define FW_STUB_H

#include <stddef.h>

#define FW_STATE_PROVIDED /* the calls of the real core's header, around the state below */
#include "../../../../core/fw.h"

struct fw {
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
};

#endif
