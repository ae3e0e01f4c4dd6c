/* The test core (see stub/fw.h). Each period it reports one record on the host line:
 *     'P' period(u32) adc_sum(i32) enc_left(i32) enc_right(i32) speed_left(i16)
 *     speed_right(i16) overruns(u32) temp_code(i32)                          (31 bytes)
 * and it obeys single-byte commands received in the previous period:
 *     'M' left(i16) right(i16)  motor command      'C'  motor cut
 *     'I'  answer 'I' serial(u32) capabilities(u32) boot_params(u32) board(8 bytes)
 *     'T'  answer 'T' + the board's SIM truth (7 x i32) or 'T' + 0xFF if none   'E' x  echo x
 *     'R' n  recurse n levels deep (stack test)    'H'  hang in a loop (hang test)
 */
#include "mini_string.h"

#include "fw.h"

void fw_init(fw_t *fw, const fw_config_t *cfg, const board_ops_t *board)
{
    memset(fw, 0, sizeof *fw);
    fw->cfg = *cfg;
    fw->ops = board;
}

bool fw_boot_param(fw_t *fw, uint8_t param_id, int32_t raw)
{
    (void)param_id;
    (void)raw;
    fw->boot_params++;
    return true;
}

static void put(fw_t *fw, const void *p, size_t n)
{
    const uint8_t *b = p;
    for (size_t i = 0; i < n && fw->tx_len < sizeof fw->tx; ++i) {
        fw->tx[(fw->tx_head + fw->tx_len++) % sizeof fw->tx] = b[i];
    }
}

static uint32_t depth_sink;

static __attribute__((noinline)) uint32_t recurse(uint32_t n)
{
    volatile uint32_t frame[8];
    frame[0] = n;
    if (n == 0u) {
        return frame[0];
    }
    return recurse(n - 1u) + frame[0];
}

static int16_t le16(const uint8_t *b)
{
    return (int16_t)((uint16_t)b[0] | (uint16_t)((uint16_t)b[1] << 8));
}

static void handle(fw_t *fw)
{
    size_t i = 0;
    while (i < fw->rx_len) {
        uint8_t c = fw->rx[i];
        size_t left = fw->rx_len - i;
        if (c == 'M' && left >= 5u) {
            fw->ops->motor_command(fw->ops->ctx, le16(&fw->rx[i + 1]), le16(&fw->rx[i + 3]));
            i += 5;
        } else if (c == 'C') {
            fw->ops->motor_cut(fw->ops->ctx);
            i += 1;
        } else if (c == 'I') {
            char name[8] = {0};
            for (size_t k = 0; k < sizeof name && fw->cfg.board_name[k] != '\0'; ++k) {
                name[k] = fw->cfg.board_name[k];
            }
            put(fw, "I", 1);
            put(fw, &fw->cfg.serial_number, 4);
            put(fw, &fw->cfg.capabilities, 4);
            put(fw, &fw->boot_params, 4);
            put(fw, name, sizeof name);
            i += 1;
        } else if (c == 'T') {
            board_sim_truth_t t;
            if (fw->ops->sim_truth != NULL && fw->ops->sim_truth(fw->ops->ctx, 0, &t)) {
                put(fw, "T", 1);
                put(fw, &t, sizeof t);
            } else {
                put(fw, "T\xff", 2);
            }
            i += 1;
        } else if (c == 'E' && left >= 2u) {
            put(fw, &fw->rx[i + 1], 1);
            i += 2;
        } else if (c == 'R' && left >= 2u) {
            depth_sink += recurse((uint32_t)fw->rx[i + 1] * 16u);
            i += 2;
        } else if (c == 'H') {
            for (;;) {
            }
        } else if (left < 5u && (c == 'M' || c == 'E' || c == 'R')) {
            break; /* the rest of the command comes next period */
        } else {
            i += 1;
        }
    }
    memmove(fw->rx, &fw->rx[i], fw->rx_len - i);
    fw->rx_len -= i;
}

bool fw_set_protocol_minor(fw_t *fw, uint8_t minor)
{
    (void)fw;
    return minor <= 1u;
}

void fw_period(fw_t *fw, const fw_sense_t *sense)
{
    handle(fw);
    fw_sense_t s = {0};
    if (sense != NULL) {
        s = *sense;
    }
    put(fw, "P", 1);
    put(fw, &fw->period, 4);
    put(fw, &s.adc_sum, 4);
    put(fw, &s.enc_left, 4);
    put(fw, &s.enc_right, 4);
    put(fw, &s.meas_left_mm_s, 2);
    put(fw, &s.meas_right_mm_s, 2);
    put(fw, &fw->overruns, 4);
    put(fw, &s.temp_code, 4);
    fw->period++;
}

void fw_rx(fw_t *fw, const uint8_t *data, uint32_t n)
{
    for (uint32_t i = 0; i < n && fw->rx_len < sizeof fw->rx; ++i) {
        fw->rx[fw->rx_len++] = data[i];
    }
}

void fw_note_uart_overruns(fw_t *fw, uint32_t n)
{
    fw->overruns += n;
}

uint32_t fw_take_tx(fw_t *fw, uint8_t *out, uint32_t max)
{
    uint32_t n = 0;
    while (n < max && fw->tx_len > 0u) {
        out[n++] = fw->tx[fw->tx_head];
        fw->tx_head = (fw->tx_head + 1u) % sizeof fw->tx;
        fw->tx_len--;
    }
    return n;
}

uint32_t fw_tx_pending(const fw_t *fw)
{
    return (uint32_t)fw->tx_len;
}

uint8_t fw_state(const fw_t *fw)
{
    (void)fw;
    return 0u; /* idle: the stub never moves */
}
