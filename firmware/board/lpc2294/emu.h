/* The emulator's side door, used only when the emulator says it is there.
 *
 * Before reset the LPC2294 emulator (firmware_emulator/arm) writes a boot block into
 * board_emu_boot (a .noinit RAM section the start-up code leaves alone): capabilities,
 * TX buffer size and parameter overrides, sealed with a CRC-32. A real board finds RAM
 * garbage there (a false match is a 1 in 2^64 event) and runs with its own defaults and no
 * simulation hooks. When the block is valid, the board uses the emulator-only "sim port" at
 * EMU_PORT_BASE, a VPB slot that is reserved on the chip, for the board_ops the emulator
 * needs: the move epochs, pose resets, the ground truth for SIM_TRUTH and the core's state
 * after each period. */
#ifndef LPC2294_EMU_H
#define LPC2294_EMU_H

#include <stdbool.h>
#include <stdint.h>

#define EMU_MAGIC         0x31554D45u /* "EMU1" */
#define EMU_MAX_PARAMS    24u
#define EMU_PORT_BASE     0xE01F0000u
#define EMU_PORT_EPOCH    0x00u /* write: a move or calibration of this MoveKind started */
#define EMU_PORT_POSE     0x04u /* write: the odom frame was redefined */
#define EMU_PORT_TRUTH    0x08u /* write time_ms: the emulator fills board_emu_truth */
#define EMU_PORT_STATE    0x0Cu /* write after each fw_period: the core's MoveState (the
                                 * emulator's slow plant states rest while it is idle) */

typedef struct emu_boot {
    uint32_t magic;
    uint32_t capabilities;
    uint32_t tx_buffer_bytes;
    uint32_t n_params;
    uint32_t param_id[EMU_MAX_PARAMS];
    int32_t param_raw[EMU_MAX_PARAMS];
    uint32_t protocol_minor;           /* the minor version to speak (fw_set_protocol_minor) */
    uint32_t crc;                      /* CRC-32 of every word above */
} emu_boot_t;

typedef struct emu_truth {
    uint32_t valid;
    int32_t x_um, y_um, theta_mdeg, yaw_rate_mdeg_s, gyro_bias_mdeg_s;
    int32_t left_mm_s, right_mm_s;
} emu_truth_t;

extern emu_boot_t board_emu_boot;
extern volatile emu_truth_t board_emu_truth;

uint32_t crc32_update(uint32_t crc, const volatile uint8_t *p, uint32_t n);
/* True when the emulator left a valid boot block. */
bool emu_present(void);

#endif /* LPC2294_EMU_H */
