/* What this board assumes about its hardware, in one place (see firmware/README.md).
 *
 * Clock: a 12 MHz crystal on XTAL1/XTAL2 (ASSUMPTION: the usual LPC2294 board crystal; the
 * paper does not say). PLL M = 5, P = 2: CCLK = 60 MHz, FCCO = 240 MHz (inside 156-320 MHz).
 * VPBDIV = 1: PCLK = CCLK = 60 MHz, so the peripherals count in CPU cycles.
 *
 * Pins (port 0):
 *   P0.0 TxD0, P0.1 RxD0     UART0 to the host, 115200 8N1
 *   P0.4 SCK0, P0.5 MISO0, P0.6 MOSI0   SPI0 to the ADS1256
 *   P0.7  GPIO out: ADS1256 /CS (SSEL0 is not used: in master mode it must not be driven low)
 *   P0.8 TxD1, P0.9 RxD1     UART1 to the motor controller, 19200 8N1
 *   P0.10 GPIO out: emergency cut to the motor controller's brake input, active-high pulse
 *   P0.16 GPIO in:  ADS1256 /DRDY (polled; EINT0 is not used, see ads1256.c)
 */
#ifndef BOARD_CONFIG_H
#define BOARD_CONFIG_H

#include <stdint.h>

#define BOARD_XTAL_HZ   12000000u
#define BOARD_CCLK_HZ   60000000u
#define BOARD_PCLK_HZ   60000000u

#define PLL_MSEL        (5u - 1u)   /* M = 5 */
#define PLL_PSEL        1u          /* P = 2 */

#ifndef HOST_BAUD /* a test image overrides it to prove that a wrong baud garbles the line */
#define HOST_BAUD       115200u
#endif
#define MOTOR_BAUD      19200u
#define TICK_HZ         10000u      /* 100 us: one gyro sample */
#define SAMPLES_PER_PERIOD 100u     /* 10 ms servo period */

/* UART divisor rounded to nearest: 60 MHz / (16 * 115200) = 32.55 -> 33 (113636 baud, -1.4 %,
 * inside the +-5 % an 8N1 receiver tolerates); 19200 -> 195 (19231 baud, +0.2 %). */
#define UART_DIVISOR(baud) ((BOARD_PCLK_HZ + 8u * (baud)) / (16u * (baud)))

/* DEVICE_INFO capabilities of the real board: GYRO | ENCODERS | POLYGON_CLOSURE (protocol/
 * enums.py Capability); SIM_TRUTH, FAULT_INJECTION and LOCKSTEP only under an emulator, which
 * says so in its boot block (emu.h). */
#define BOARD_CAPABILITIES   (0x01u | 0x02u | 0x04u)
#define BOARD_TX_BUFFER_BYTES 1024u

#define PIN_ADS_CS      7u
#define PIN_MOTOR_CUT   10u
#define PIN_ADS_DRDY    16u

#endif /* BOARD_CONFIG_H */
