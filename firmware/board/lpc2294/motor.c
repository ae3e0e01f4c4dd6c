/* The motor controller on UART1, 19200 8N1 (ASSUMPTION: the paper names no controller; the
 * plant model's link is 8-byte frames at 19200 baud, firmware_emulator/hardware/motor.py).
 *
 * Board -> controller, 8 bytes, a setpoint pair:
 *     0xA5  0x01  left(int16 LE, mm/s)  right(int16 LE, mm/s)  seq  sum
 * Controller -> board, 15 bytes, every 10 ms:
 *     0x5A  0x81  enc_left(int32 LE)  enc_right(int32 LE)  speed_left(int16 LE, mm/s)
 *     speed_right(int16 LE, mm/s)  sum
 * sum makes the bytes of the frame add up to 0 modulo 256. The status frame fits the
 * 16-byte RX FIFO whole. Encoder counts are cumulative, forward positive on both wheels.
 *
 * The emergency cut is not a frame (a frame queued behind another would take up to 8 ms):
 * a pulse on P0.10, the controller's brake input, zeroes both setpoints at once. */
#include "board_config.h"
#include "drivers.h"
#include "lpc2294.h"

#define CMD_SYNC    0xA5u
#define CMD_SET     0x01u
#define ST_SYNC     0x5Au
#define ST_STATUS   0x81u
#define ST_LEN      15u

static uint8_t seq;
static uint8_t rx[ST_LEN];
static uint8_t rx_len;

static uint8_t checksum(const uint8_t *b, size_t n)
{
    uint8_t s = 0;
    for (size_t i = 0; i < n; ++i) {
        s = (uint8_t)(s + b[i]);
    }
    return (uint8_t)(0u - s);
}

void motor_init(void)
{
    uart_init(UART1_BASE, MOTOR_BAUD);
    seq = 0;
    rx_len = 0;
}

void motor_set(int16_t left_mm_s, int16_t right_mm_s)
{
    uint16_t l = (uint16_t)left_mm_s;
    uint16_t r = (uint16_t)right_mm_s;
    uint8_t f[8] = {CMD_SYNC, CMD_SET, (uint8_t)l, (uint8_t)(l >> 8), (uint8_t)r,
                    (uint8_t)(r >> 8), seq++, 0};
    f[7] = checksum(f, 7);
    /* Setpoints change at most once per 10 ms period; a frame takes 4.2 ms, so the 16-byte
     * TX FIFO always has room for it (two frames at most are in flight). */
    uart_write(UART1_BASE, f, sizeof f);
}

void motor_cut(void)
{
    IO0SET = 1u << PIN_MOTOR_CUT;
    IO0CLR = 1u << PIN_MOTOR_CUT;
}

static int32_t le32(const uint8_t *b)
{
    return (int32_t)((uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16)
                     | ((uint32_t)b[3] << 24));
}

static int16_t le16(const uint8_t *b)
{
    return (int16_t)((uint16_t)b[0] | (uint16_t)((uint16_t)b[1] << 8));
}

void motor_poll(motor_status_t *st)
{
    uint8_t buf[16];
    uint32_t overruns = 0;
    size_t n = uart_read(UART1_BASE, buf, sizeof buf, &overruns);
    for (size_t i = 0; i < n; ++i) {
        uint8_t b = buf[i];
        if (rx_len == 0u && b != ST_SYNC) {
            continue; /* hunt for the start of a frame */
        }
        rx[rx_len++] = b;
        if (rx_len == 2u && b != ST_STATUS) {
            rx_len = 0;
            st->bad_frames++;
            continue;
        }
        if (rx_len == ST_LEN) {
            rx_len = 0;
            if (checksum(rx, ST_LEN - 1u) != rx[ST_LEN - 1u]) {
                st->bad_frames++;
                continue;
            }
            st->enc_left = le32(&rx[2]);
            st->enc_right = le32(&rx[6]);
            st->speed_left_mm_s = le16(&rx[10]);
            st->speed_right_mm_s = le16(&rx[12]);
            st->frames++;
        }
    }
    if (overruns != 0u) {
        st->bad_frames += overruns;
    }
}
