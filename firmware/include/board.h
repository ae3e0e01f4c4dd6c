/* The hardware boundary (in the manner of ArduPilot's AP_HAL): everything the portable core in
 * firmware/core asks of a board, and nothing more. Two implementations:
 *   board/lpc2294/  the real chip: UART1 to the motor controller, SPI0 to the ADS1256, Timer0
 *                   for the 100 us tick, UART0 to the host;
 *   board/host/     software in the loop: the emulator's plant behind the same calls.
 *
 * Direction of calls. The board owns time and I/O: it collects the 100 ADC samples of each
 * servo period, the encoder counts and the motor controller's measured speeds, and calls
 * fw_period() once per 10 ms (see core/fw.h); it hands received host bytes to fw_rx() and
 * drains fw_take_tx() into its UART. The core calls back into the board only through the
 * operations below, with the board's own context pointer, so a host build can run several
 * devices in one process.
 *
 * This header is the contract between firmware/core and the boards: extend it by adding
 * operations at the end; never change an existing signature.
 */
#ifndef GYROBOT_BOARD_H
#define GYROBOT_BOARD_H

#include <stdbool.h>
#include <stdint.h>

/* What the emulator knows and no real board can (SPEC section 14): SIM_TRUTH's fields, in the
 * wire units of protocol/messages.py. */
typedef struct board_sim_truth {
    int32_t x_um;
    int32_t y_um;
    int32_t theta_mdeg;
    int32_t yaw_rate_mdeg_s;
    int32_t gyro_bias_mdeg_s;
    int16_t left_mm_s;
    int16_t right_mm_s;
} board_sim_truth_t;

typedef struct board_ops {
    void *ctx; /* passed back to every operation */
    /* Wheel surface speeds in mm/s for the motor controller (its serial link, UART1). Called
     * only when a setpoint changes. */
    void (*motor_command)(void *ctx, int16_t left_mm_s, int16_t right_mm_s);
    /* Emergency cut: the controller's setpoints become zero at once, without a ramp. */
    void (*motor_cut)(void *ctx);
    /* A move (kind = MoveKind) or calibration (MoveKind.CALIBRATION) was accepted: the
     * emulator restarts its process noise here (determinism); a real board does nothing. */
    void (*on_epoch)(void *ctx, uint8_t move_kind);
    /* The odom frame was redefined (pose reset, successful calibration). */
    void (*on_pose_reset)(void *ctx);
    /* Fill *out for a SIM_TRUTH at device time time_ms and return true; a real board has no
     * truth: NULL operation or false, and then no SIM_TRUTH capability. */
    bool (*sim_truth)(void *ctx, uint32_t time_ms, board_sim_truth_t *out);
} board_ops_t;

#endif /* GYROBOT_BOARD_H */
